"""The exact sphere prefilter and broad phase in front of coal's narrow phase.

Every robot shape and every obstacle gets, once, sets of spheres in its own frame:

* **outer spheres** that together *contain* the shape. A convex shape (a mesh's hull) is
  cut into up to 24 convex pieces by planes across their longest side; each piece is the
  hull of the vertices on its side and of the points where the edges cross the plane, so
  the sphere bounding those points contains it. A mesh checked exactly (its
  surface) uses its vertices' hull the same way (the surface lies inside). Primitives:
  the old near-cubic pieces of a box, cylinder or capsule in their circumscribed spheres.
* **inner spheres** that lie *inside* a solid shape: centred on a point of the hull, of
  radius its distance to the nearest facet plane. A surface mesh has none (a sphere inside
  it touches no triangle).
* one **bounding sphere** per shape (the broad phase: a pair whose bounding spheres are
  further apart than the clearance is free without looking at its pieces).

Per configuration and checked pair (:mod:`kr16kin.cell.broadphase_kernel`):

* **free** when the outer spheres of one are further than ``clearance + EPS`` from the
  other (its outer spheres, or, for a box, cylinder or sphere obstacle, its exact signed
  distance; a mesh obstacle by its outer spheres);
* **colliding** when an inner sphere of the robot shape reaches within ``clearance - EPS``
  of the obstacle (exact signed distance of a box, cylinder or sphere) or of an inner
  sphere of the other link: then the real shapes do too;
* **undecided** otherwise: coal decides (:class:`kr16kin.cell.collision.Checker`).

Both verdicts are exact, not approximations (containment is by construction, the
distances exact); :data:`EPS` (10 um) keeps them clear of coal's GJK tolerance (1e-6).
Joint frames come from the same Rodrigues tables as :meth:`kr16kin.Robot.fk_batch`
(``robot.joint_table.rodrigues``), in Pinocchio's world frame.
"""

from __future__ import annotations

import heapq
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from ..parallel import run_rows

__all__ = ["SphereSet", "shape_spheres", "Prefilter", "EPS"]


def _kernel() -> Any:
    """:mod:`kr16kin.cell.broadphase_kernel`, imported on first use: importing it loads or compiles its kernels."""
    from . import broadphase_kernel

    return broadphase_kernel

#: Safety band [m] of both verdicts, beyond coal's GJK tolerance.
EPS = 1e-5
_MAX_LEAVES = 24  # outer spheres per mesh

SphereSet = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def _primitive(kind: str, dims: tuple[float, ...]) -> SphereSet:
    if kind == "Sphere":
        c = np.zeros((1, 3))
        return c, np.array([dims[0]]), c, np.array([dims[0]])
    if kind == "Box":
        h = np.asarray(dims, dtype=float)
        a = int(np.argmax(h))
        rest = np.delete(h, a)
        cross_out, r_in = float(np.hypot(*rest)), float(rest.min())
    else:  # Cylinder, Capsule
        R, H = dims
        h = np.array([R, R, H])
        a = 2
        cross_out = R
        r_in = min(R, H) if kind == "Cylinder" else R
        if kind == "Capsule":
            h[2] = H + R
    k = int(np.clip(np.round(h[a] / max(np.delete(h, a).max(), 1e-9)), 1, 16))
    L = 2 * h[a] / k
    c_out = np.zeros((k, 3))
    c_out[:, a] = -h[a] + L * (np.arange(k) + 0.5)
    r_out = np.full(k, np.hypot(L / 2, cross_out) * (1 + 1e-12) + 1e-12)
    span = max(h[a] - r_in, 0.0) if kind != "Capsule" else dims[1]
    m = int(np.clip(np.floor(2 * span / max(r_in, 1e-9)) + 1, 1, 16))
    c_in = np.zeros((m, 3))
    c_in[:, a] = np.linspace(-span, span, m) if m > 1 else 0.0
    return c_out, r_out, c_in, np.full(m, r_in)


def _polytope(V: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Vertices and edges of the convex hull of ``V``."""
    from scipy.spatial import ConvexHull  # here: scipy.spatial takes 0.3 s to import, and a robot needs it only with a scene

    h = ConvexHull(V)
    P = V[h.vertices]
    remap = np.full(len(V), -1, dtype=np.int64)
    remap[h.vertices] = np.arange(len(h.vertices))
    S = remap[h.simplices]
    E = np.unique(np.sort(np.concatenate([S[:, [0, 1]], S[:, [1, 2]], S[:, [0, 2]]]), axis=1), axis=0)
    return P, E


def _cut(P: NDArray[np.float64], E: NDArray[np.int64], axis: int, c: float, keep_below: bool) -> NDArray[np.float64]:
    """The vertices of the polytope (vertices ``P``, edges ``E``) cut by the plane x[axis] = c:
    its vertices on the kept side and the points where its edges cross the plane."""
    t = P[:, axis] - c
    side = t <= 0 if keep_below else t >= 0
    ta, tb = t[E[:, 0]], t[E[:, 1]]
    cross = (ta * tb < 0)
    u = (ta[cross] / (ta[cross] - tb[cross]))[:, None]
    X = P[E[cross, 0]] + u * (P[E[cross, 1]] - P[E[cross, 0]])
    X[:, axis] = c
    return np.concatenate([P[side], X])


def _ball(Q: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    m = 0.5 * (Q.min(axis=0) + Q.max(axis=0))
    return m, float(np.linalg.norm(Q - m, axis=1).max()) * (1 + 1e-9) + 1e-9


def _hull_spheres(V: NDArray[np.float64], solid: bool, leaves: int = _MAX_LEAVES) -> SphereSet:
    """Outer (and, for a solid, inner) spheres of the convex hull of the points ``V``.

    The hull is split, piece by piece (the piece with the largest bounding sphere first), by a
    plane across its longest side; each piece is itself a convex polytope (the hull of its
    vertices and of the points where edges cross the cutting plane), so the spheres bounding
    the pieces contain the hull. Inner spheres: at each piece's vertex centroid (inside the
    hull), of radius its distance to the nearest facet plane of the hull.
    """
    from scipy.spatial import ConvexHull, QhullError  # here: as in _polytope

    eq = ConvexHull(V).equations  # n . x + d <= 0 inside, unit n
    P, E = _polytope(V)
    c, r = _ball(P)
    heap = [(-r, 0, P, E)]
    done: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    tick = 1
    while heap and len(heap) + len(done) < leaves:
        negr, _, P, E = heapq.heappop(heap)
        ext = P.max(axis=0) - P.min(axis=0)
        ax = int(np.argmax(ext))
        mid = float(0.5 * (P[:, ax].min() + P[:, ax].max()))
        parts = []
        for below in (True, False):
            Q = _cut(P, E, ax, mid, below)
            try:
                parts.append(_polytope(Q))
            except (QhullError, ValueError):  # a sliver: keep the piece unsplit
                parts = []
                break
        if not parts:
            done.append((P, E))
            continue
        for Pp, Ep in parts:
            heapq.heappush(heap, (-_ball(Pp)[1], tick, Pp, Ep))
            tick += 1
    pieces = [h[2] for h in heap] + [d[0] for d in done]
    c_out, r_out, c_in, r_in = [], [], [], []
    for Pp in pieces:
        m, rr = _ball(Pp)
        c_out.append(m)
        r_out.append(rr)
        if solid:
            ci = Pp.mean(axis=0)
            depth = float(-(eq[:, :3] @ ci + eq[:, 3]).max())
            if depth > 1e-3:
                c_in.append(ci)
                r_in.append(depth * (1 - 1e-9))
    return (np.array(c_out).reshape(-1, 3), np.array(r_out), np.array(c_in).reshape(-1, 3), np.array(r_in))


def shape_spheres(geom: Any) -> SphereSet:
    """``(c_out, r_out, c_in, r_in)`` of a coal geometry in its own frame (see the module docstring)."""
    kind = type(geom).__name__
    if kind == "Box":
        return _primitive(kind, tuple(float(x) for x in geom.halfSide))
    if kind in ("Cylinder", "Capsule"):
        return _primitive(kind, (float(geom.radius), float(geom.halfLength)))
    if kind == "Sphere":
        return _primitive(kind, (float(geom.radius),))
    if kind in ("Convex", "ConvexBase"):
        return _hull_spheres(np.array(geom.points(), dtype=float).reshape(-1, 3), True)
    if kind.startswith("BVHModel"):
        return _hull_spheres(np.array(geom.vertices(), dtype=float).reshape(-1, 3), False)
    raise TypeError(f"no sphere cover for a coal {kind}")


def _bound(c: NDArray[np.float64], r: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """A sphere containing the spheres ``(c, r)``."""
    m = 0.5 * (np.min(c - r[:, None], axis=0) + np.max(c + r[:, None], axis=0))
    return m, float(np.max(np.linalg.norm(c - m, axis=1) + r)) * (1 + 1e-12) + 1e-12


def _pack(sets: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]]) -> tuple[NDArray, NDArray, NDArray]:
    off = np.concatenate([[0], np.cumsum([len(r) for _, r in sets])]).astype(np.int64)
    c = np.ascontiguousarray(np.concatenate([c for c, _ in sets]).reshape(-1, 3)) if sets else np.zeros((0, 3))
    r = np.concatenate([r for _, r in sets]) if sets else np.zeros(0)
    return off, c, np.asarray(r, dtype=float)


_KINDS = {"Box": 0, "Cylinder": 1, "Sphere": 2}


class Prefilter:
    """The sphere tables of a checker's robot shapes and obstacles, and its pair lists.

    Args:
        robot_geoms: coal geometry of each robot object; ``joints``: its parent joint (0: fixed);
            ``placements``: ``(n, 4, 4)`` its pose in that joint's frame.
        obstacles: coal geometry of each obstacle; ``obstacle_poses``: ``(m, 4, 4)`` in Pinocchio's world.
        pairs: ``(K, 2)`` checked pairs, robot object first; the second index ``>= n`` is obstacle ``j - n``.
        W: the robot's Rodrigues tables; ``clearance`` [m].
    """

    def __init__(self, robot_geoms: Sequence[Any], joints: NDArray[np.int64], placements: NDArray[np.float64],
                 obstacles: Sequence[Any], obstacle_poses: NDArray[np.float64], pairs: NDArray[np.int64],
                 W: NDArray[np.float64], clearance: float, robot_spheres: Sequence[SphereSet] | None = None) -> None:
        outs, ins, bounds = [], [], []
        for k, g in enumerate(robot_geoms):
            s = robot_spheres[k] if robot_spheres is not None else shape_spheres(g)
            M = placements[k]
            co = s[0] @ M[:3, :3].T + M[:3, 3]
            outs.append((co, s[1]))
            ins.append((s[2] @ M[:3, :3].T + M[:3, 3], s[3]))
            bounds.append(_bound(co, s[1]))
        self.joint = np.ascontiguousarray(joints, dtype=np.int64)
        self.out_off, self.out_c, self.out_r = _pack(outs)
        self.in_off, self.in_c, self.in_r = _pack(ins)
        self.bound_c = np.array([b[0] for b in bounds]).reshape(-1, 3)
        self.bound_r = np.array([b[1] for b in bounds])
        m = len(obstacles)
        self.obs_kind = np.full(m, 3, dtype=np.int64)  # 3: by its outer spheres only
        self.obs_dims = np.zeros((m, 3))
        ob_out, ob_b = [], []
        for i, (g, T) in enumerate(zip(obstacles, obstacle_poses)):
            kind = type(g).__name__
            self.obs_kind[i] = _KINDS.get(kind, 3)
            if kind == "Box":
                self.obs_dims[i] = np.asarray(g.halfSide, dtype=float)
            elif kind == "Cylinder":
                self.obs_dims[i, :2] = (float(g.radius), float(g.halfLength))
            elif kind == "Sphere":
                self.obs_dims[i, 0] = float(g.radius)
            s = shape_spheres(g)
            co = s[0] @ T[:3, :3].T + T[:3, 3]
            ob_out.append((co, s[1]))
            ob_b.append(_bound(co, s[1]))
        self.ob_off, self.ob_c, self.ob_r = _pack(ob_out)
        self.ob_bc = np.array([b[0] for b in ob_b]).reshape(-1, 3)
        self.ob_br = np.array([b[1] for b in ob_b])
        self.obs_T = np.ascontiguousarray(np.linalg.inv(np.asarray(obstacle_poses, dtype=float).reshape(-1, 4, 4)))
        self.pairs = np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2)
        self.W = np.ascontiguousarray(W)
        self.P = np.ascontiguousarray(placements, dtype=float).reshape(-1, 4, 4)
        self.lo, self.hi = clearance - EPS, clearance + EPS

    def _args(self) -> tuple[Any, ...]:
        return (self.W, self.joint, self.out_off, self.out_c, self.out_r, self.in_off, self.in_c, self.in_r,
                self.bound_c, self.bound_r, self.obs_kind, self.obs_dims, self.obs_T, self.ob_off, self.ob_c,
                self.ob_r, self.ob_bc, self.ob_br, self.pairs, self.lo, self.hi)

    def classify(self, Q: NDArray[np.float64]) -> NDArray[np.int8]:
        """``(N,)`` codes of ``(N, dof)`` joint angles (every chain joint, Pinocchio's order): 1 colliding, 0 free, 2 undecided."""
        codes = np.empty(len(Q), dtype=np.int8)
        args = (np.ascontiguousarray(Q, dtype=float), *self._args(), codes)
        run_rows(_kernel().classify, len(Q), args, (0, len(args) - 1))  # threads: kr16kin.parallel (rows independent)
        return codes

    def pair_codes(self, q: NDArray[np.float64]) -> tuple[int, NDArray[np.int8], NDArray[np.float64]]:
        """One configuration: overall code, per-pair codes ``(K,)`` and the robot objects' world poses ``(n, 4, 4)``."""
        codes = np.empty(len(self.pairs), dtype=np.int8)
        X = np.empty((len(self.joint), 4, 4))
        code = _kernel().pair_codes(np.ascontiguousarray(q, dtype=float), *self._args(), self.P, codes, X)
        return int(code), codes, X
