"""Which self-collision pairs may be skipped: the minimum distance of each link pair over the joint box.

A pair of links is exempt from self-collision checks only if

* it is **adjacent**: both links on one rigid body, or on two bodies joined by one joint (the
  joint's own geometry touches by design); or
* its **minimum distance over the whole joint box stays above** ``margin`` (10 mm by default).

The minimum is searched, for each non-adjacent pair, over the joints that move the two links
relative to each other (those on the tree path between their parent joints: joints they share
move them rigidly together and are held at zero). Steps:

1. ``samples`` configurations of those joints (``numpy.random.default_rng(seed)``): every corner
   of the pair's joint box, then uniform draws in which each joint is pinned to its lower or
   upper limit with probability :data:`LIMIT_FRACTION` each (faces and edges of the box are
   sampled, not only its inside).
2. The exact minimum of the pair's distance over the samples, by branch and bound: a sample is
   measured with coal (``coal.distance``, signed: negative when the shapes overlap) only if the
   distance of the links' bounding spheres is below the ``seeds``-th smallest distance measured
   so far; the others cannot be among the closest.
3. From the ``seeds`` closest samples, a local minimisation of the distance bounded by the joint
   limits (``scipy.optimize.minimize``, Nelder-Mead from a 0.02 rad simplex, derivative free).

A pair measured closer than ``margin`` at any sample or minimiser iterate is checked, never
exempt (the search of such a pair stops at its first sample below the margin). The result is a
statement about the shapes given: for meshes the caller passes their convex hulls (what the
collision checks use by default, and never farther than the mesh), so the exemptions hold for
the mesh too. Joints must be one-degree-of-freedom (revolute or prismatic); a joint without
finite limits is searched over [-pi, pi] (a full turn).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from itertools import combinations, product
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import InputError

__all__ = ["LinkShapes", "PairClearance", "link_shapes", "pair_clearances", "MARGIN", "LIMIT_FRACTION"]

#: [m] a non-adjacent pair is exempt only if its minimum distance found stays above this.
MARGIN = 0.010
#: Probability that a sampled joint is pinned to its lower (and, separately, its upper) limit.
LIMIT_FRACTION = 0.05
_CHUNK = 100_000


@dataclass(frozen=True)
class LinkShapes:
    """One link's collision shapes, placed in its parent joint's frame.

    Attributes:
        link: the link's name; ``joint``: its parent joint in the model (0 = the universe).
        shapes: ``(coal geometry, (4, 4) placement in the joint frame)`` for each shape.
    """

    link: str
    joint: int
    shapes: tuple[tuple[Any, NDArray[np.float64]], ...]


@dataclass(frozen=True)
class PairClearance:
    """What the search found for one link pair.

    Attributes:
        link1, link2: the pair (sorted); ``adjacent``: joined by one joint or on one body.
        joints: indices (into q) of the joints that move the pair; ``samples``: configurations drawn.
        sampled_distance: [m] the smallest distance over the samples (before the minimisation).
        min_distance: [m] the smallest distance found (negative: overlap; NaN for adjacent pairs).
            For a pair seen below the margin the search stops there, so this is an upper bound.
        q: ``(nq,)`` where it was found (other joints at zero), or ``None``.
        exempt: adjacent, or ``min_distance > margin``.
    """

    link1: str
    link2: str
    adjacent: bool
    joints: tuple[int, ...]
    samples: int
    sampled_distance: float
    min_distance: float
    q: NDArray[np.float64] | None
    exempt: bool


def _placement(T: NDArray[np.float64]) -> Any:
    return coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def _bounding_sphere(geometry: Any) -> tuple[NDArray[np.float64], float]:
    """Centre (in the shape's frame) and radius of a sphere holding the whole shape."""
    if isinstance(geometry, coal.ConvexBase):
        p = np.asarray(geometry.points())
        c = 0.5 * (p.min(axis=0) + p.max(axis=0))
        return c, float(np.linalg.norm(p - c, axis=1).max()) + geometry.getSweptSphereRadius()
    geometry.computeLocalAABB()
    return np.asarray(geometry.aabb_center, dtype=float), float(geometry.aabb_radius)


def link_shapes(model: pin.Model, geom: pin.GeometryModel) -> list[LinkShapes]:
    """The shapes of a Pinocchio ``GeometryModel`` by link, meshes replaced by their convex hulls.

    Raises:
        InputError: a mesh has fewer than four non-coplanar vertices (no hull).
    """
    by_link: dict[str, list[tuple[Any, NDArray[np.float64]]]] = {}
    joints: dict[str, int] = {}
    for o in geom.geometryObjects:
        link = model.frames[o.parentFrame].name
        g = o.geometry
        if isinstance(g, coal.BVHModelBase):
            try:
                g.buildConvexHull(True, "Qt")
            except Exception as exc:  # noqa: BLE001 - qhull errors come as RuntimeError
                raise InputError(f"the collision mesh {o.meshPath or o.name} of {link} has no convex hull "
                                 f"({exc})") from None
            g = g.convex
        by_link.setdefault(link, []).append((g, o.placement.homogeneous.copy()))
        joints[link] = int(o.parentJoint)
    return [LinkShapes(k, joints[k], tuple(v)) for k, v in by_link.items()]


class _Path:
    """Batched placement of joint ``b``'s frame in joint ``a``'s frame as a function of the pair's joints."""

    def __init__(self, model: pin.Model, a: int, b: int) -> None:
        sa, sb = list(model.supports[a]), list(model.supports[b])
        common = 0
        for x, y in zip(sa, sb):
            if x != y:
                break
            common = x
        self.up = [j for j in reversed(sa) if j not in sb]  # a up to the common ancestor
        self.down = [j for j in sb if j not in sa]  # common ancestor down to b
        self.common = common
        self.joints = sorted(self.up + self.down)
        self._motion = {j: _joint_motion(model, j) for j in self.joints}
        self._place = {j: model.jointPlacements[j].homogeneous.copy() for j in self.joints}
        self.iq = [int(model.joints[j].idx_q) for j in self.joints]

    def transforms(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(n, 4, 4)`` joint b in joint a for ``x (n, k)``, the values of :attr:`joints` in order."""
        n = len(x)
        col = {j: x[:, i] for i, j in enumerate(self.joints)}

        def chain(js: list[int]) -> NDArray[np.float64]:
            T = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
            for j in js:
                T = T @ self._place[j] @ self._motion[j](col[j])
            return T

        Ta = chain(list(reversed(self.up)))  # common -> a
        Tb = chain(self.down)  # common -> b
        return _inverse(Ta) @ Tb


def _inverse(T: NDArray[np.float64]) -> NDArray[np.float64]:
    R = np.swapaxes(T[:, :3, :3], 1, 2)
    out = np.zeros_like(T)
    out[:, :3, :3] = R
    out[:, :3, 3] = -np.einsum("nij,nj->ni", R, T[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out


def _joint_motion(model: pin.Model, j: int) -> Any:
    """The joint's own motion ``q -> (n, 4, 4)`` (revolute or prismatic, read off Pinocchio at q = 1)."""
    jm = model.joints[j]
    if jm.nq != 1 or jm.nv != 1:
        raise InputError(f"joint {model.names[j]} has {jm.nq} position coordinates: the self-collision pair "
                         "search handles one-degree-of-freedom joints (revolute, prismatic)")
    q = pin.neutral(model)
    q[jm.idx_q] = 1.0
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    M = (model.jointPlacements[j].inverse() * data.liMi[j]).homogeneous
    if np.allclose(M[:3, :3], np.eye(3), atol=1e-12):
        axis_t = M[:3, 3].copy()

        def prismatic(v: NDArray[np.float64]) -> NDArray[np.float64]:
            T = np.broadcast_to(np.eye(4), (len(v), 4, 4)).copy()
            T[:, :3, 3] = v[:, None] * axis_t
            return T

        return prismatic
    w = pin.log3(M[:3, :3])
    axis = w / np.linalg.norm(w)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    KK = K @ K

    def revolute(v: NDArray[np.float64]) -> NDArray[np.float64]:
        T = np.broadcast_to(np.eye(4), (len(v), 4, 4)).copy()
        T[:, :3, :3] += np.sin(v)[:, None, None] * K + (1 - np.cos(v))[:, None, None] * KK
        return T

    return revolute


class _Pair:
    """Distances between two links' shapes for a relative placement of their joint frames."""

    def __init__(self, a: LinkShapes, b: LinkShapes) -> None:
        self.a, self.b = a, b
        self.req = coal.DistanceRequest()
        sa = [_bounding_sphere(g) for g, _ in a.shapes]
        sb = [_bounding_sphere(g) for g, _ in b.shapes]
        self.ca = np.array([P[:3, :3] @ c + P[:3, 3] for (c, _), (_, P) in zip(sa, a.shapes)])
        self.ra = np.array([r for _, r in sa])
        self.cb = np.array([P[:3, :3] @ c + P[:3, 3] for (c, _), (_, P) in zip(sb, b.shapes)])
        self.rb = np.array([r for _, r in sb])
        self._pa = [_placement(P) for _, P in a.shapes]

    def lower_bound(self, T: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(n,)`` a lower bound of the distance (bounding spheres) for ``T (n, 4, 4)``."""
        cb = np.einsum("nij,kj->nki", T[:, :3, :3], self.cb) + T[:, None, :3, 3]  # (n, kb, 3)
        d = np.linalg.norm(self.ca[None, :, None, :] - cb[:, None, :, :], axis=-1)  # (n, ka, kb)
        return (d - self.ra[None, :, None] - self.rb[None, None, :]).reshape(len(T), -1).min(axis=1)

    def distance(self, T: NDArray[np.float64]) -> float:
        best = np.inf
        for (ga, _), pa in zip(self.a.shapes, self._pa):
            for gb, Pb in self.b.shapes:
                res = coal.DistanceResult()
                d = coal.distance(ga, pa, gb, _placement(T @ Pb), self.req, res)
                best = min(best, d)
        return float(best)


def _limits(lower: NDArray[np.float64], upper: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    lo, hi = np.array(lower, dtype=float), np.array(upper, dtype=float)
    lo[~np.isfinite(lo)] = -np.pi
    hi[~np.isfinite(hi)] = np.pi
    return lo, hi


def _draw(rng: np.random.Generator, lo: NDArray[np.float64], hi: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    x = rng.uniform(lo, hi, (n, len(lo)))
    u = rng.random((n, len(lo)))
    x = np.where(u < LIMIT_FRACTION, lo, x)
    return np.where(u > 1 - LIMIT_FRACTION, hi, x)


def _simplex(x0: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64],
             step: float = 0.02) -> NDArray[np.float64]:
    """A small start simplex at ``x0`` (``step`` [rad or m] along each joint, inward at a limit): a local search."""
    S = np.tile(x0, (len(x0) + 1, 1))
    for i in range(len(x0)):
        S[i + 1, i] += step if x0[i] + step <= hi[i] else -step
    return np.clip(S, lo, hi)


def _search(pair: _Pair, path: _Path, lo: NDArray[np.float64], hi: NDArray[np.float64], samples: int,
            seeds: int, margin: float, rng: np.random.Generator) -> tuple[float, NDArray[np.float64], float]:
    k = len(lo)
    corners = np.array(list(product(*zip(lo, hi))), dtype=float).reshape(-1, k)[:samples]
    heap: list[tuple[float, int, NDArray[np.float64]]] = []  # the `seeds` closest, as (-d, tiebreak, x)
    count, left = 0, samples
    batch = corners
    while len(batch):
        T = path.transforms(batch)
        lb = pair.lower_bound(T)
        for i in np.argsort(lb, kind="stable"):
            cut = -heap[0][0] if len(heap) >= seeds else np.inf
            if lb[i] >= cut:
                break
            d = pair.distance(T[i])
            count += 1
            item = (-d, count, batch[i].copy())
            if len(heap) < seeds:
                heapq.heappush(heap, item)
            elif d < cut:
                heapq.heapreplace(heap, item)
            if d <= margin:
                return d, batch[i].copy(), d
        left -= len(batch)
        batch = _draw(rng, lo, hi, min(_CHUNK, left)) if left > 0 else np.empty((0, k))
    from scipy.optimize import minimize  # about 0.5 s to import, and only deriving new pairs needs it

    top = max(heap, key=lambda h: (h[0], -h[1]))  # the closest sample (first drawn among equals)
    best_d, best_x = -top[0], top[2]
    sampled = best_d
    bounds = list(zip(lo, hi))
    for _, _, x0 in sorted(heap, key=lambda h: (-h[0], h[1])):
        seen: list[tuple[float, NDArray[np.float64]]] = []

        def f(x: NDArray[np.float64]) -> float:
            d = pair.distance(path.transforms(np.clip(x, lo, hi)[None])[0])
            seen.append((d, np.clip(x, lo, hi)))
            return d

        minimize(f, x0, method="Nelder-Mead", bounds=bounds,
                 options={"initial_simplex": _simplex(x0, lo, hi), "xatol": 1e-5, "fatol": 1e-8, "maxfev": 300})
        d, x = min(seen, key=lambda s: s[0])
        if d < best_d:
            best_d, best_x = d, x
        if best_d <= margin:
            break
    return best_d, best_x, sampled


def pair_clearances(model: pin.Model, links: list[LinkShapes], lower: Any, upper: Any, *, samples: int,
                    seed: int = 0, margin: float = MARGIN, seeds: int = 4) -> list[PairClearance]:
    """The minimum distance of every link pair over the joint box, and whether the pair may be skipped.

    Args:
        model: the robot's Pinocchio model (its kinematics; ``nq`` one-dof joints).
        links: each link's shapes (see :func:`link_shapes`).
        lower, upper: ``(nq,)`` joint limits [rad or m].
        samples: configurations per pair (corners first); ``seed``: of the draws.
        margin: [m] exemption margin; ``seeds``: closest samples the local minimisation starts from.

    Raises:
        InputError: bad ``samples``, ``seeds`` or ``margin``, or a joint that is not one-dof.
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise InputError(f"samples must be a positive integer, got {samples!r}")
    if isinstance(seeds, bool) or not isinstance(seeds, (int, np.integer)) or seeds < 1:
        raise InputError(f"seeds must be a positive integer, got {seeds!r}")
    if not np.isfinite(margin) or margin < 0:
        raise InputError(f"margin must be a finite distance >= 0 [m], got {margin!r}")
    lo_all, hi_all = _limits(lower, upper)
    out = []
    parents = list(model.parents)
    for a, b in combinations(sorted(links, key=lambda s: (s.joint, s.link)), 2):
        ja, jb = a.joint, b.joint
        adjacent = ja == jb or parents[ja] == jb or parents[jb] == ja
        n1, n2 = sorted((a.link, b.link))
        if adjacent:
            out.append(PairClearance(n1, n2, True, (), 0, float("nan"), float("nan"), None, True))
            continue
        path = _Path(model, ja, jb)
        rng = np.random.default_rng([seed, ja, jb])
        lo, hi = lo_all[path.iq], hi_all[path.iq]
        d, x, sampled = _search(_Pair(a, b), path, lo, hi, int(samples), int(seeds), float(margin), rng)
        q = np.zeros(model.nq)
        q[path.iq] = x
        out.append(PairClearance(n1, n2, False, tuple(path.iq), int(samples), sampled, d, q, d > margin))
    return sorted(out, key=lambda p: (p.link1, p.link2))
