"""A vectorised sphere prefilter in front of coal for batches of configurations.

For an ``(N, 6)`` batch, :meth:`SpherePrefilter.classify` decides, in numpy over the whole
batch at once, the configurations whose answer does not need coal:

* **certainly colliding**: an *inner* sphere of some robot shape (a sphere contained in
  it) reaches into an obstacle, or into an inner sphere of the other link of a checked
  self pair, deeper than :data:`EPS` beyond the margin;
* **certainly free**: every checked pair is separated by more than ``margin + EPS``
  between the *outer* spheres covering each robot shape (a sphere tree: the shape cut
  along its long axis into near-cubic pieces, each within its circumscribed sphere) and
  the obstacle, or the other link's outer spheres.

The rest go to coal (:class:`kr16kin.collision.Checker`'s broad-phase pool). Because each
inner sphere lies inside its shape and the outer spheres cover it, both verdicts are
exact, not approximations; :data:`EPS` (10 um) keeps them away from coal's own tolerance
(GJK 1e-6). Obstacle distances are exact for boxes, cylinders and spheres (signed
distance of a point in the obstacle's frame, minus the sphere's radius); pairs involving
a mesh, or a robot shape other than a box, cylinder, sphere or capsule, are never decided
here. Joint frames come from the same Rodrigues tables as :meth:`kr16kin.Robot.fk_batch`
(``robot.joint_table.rodrigues``), in Pinocchio's world frame. The kernel (:mod:`kr16kin.broadphase_kernel`,
numba) takes one configuration at a time and stops at its first certain contact; in
numpy over whole batches the same tests cost about 200 us per configuration, ten times
coal's broad phase.

This is the "cheap bounding-sphere prefilter" of the collision benchmark
(``tools/bench_collision.py``): it leaves coal the configurations near a contact.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .collision import Checker

__all__ = ["SpherePrefilter", "EPS"]

#: Safety band [m] of both verdicts, beyond coal's GJK tolerance.
EPS = 1e-5
_MAX_SPHERES = 16


def _spheres(kind: str, dims: tuple[float, ...]) -> tuple[NDArray, NDArray, NDArray, NDArray] | None:
    """Outer and inner spheres of a primitive in its own frame: ``(c_out, r_out, c_in, r_in)``."""
    if kind == "Sphere":
        c = np.zeros((1, 3))
        return c, np.array([dims[0]]), c, np.array([dims[0]])
    if kind == "Box":
        h = np.asarray(dims, dtype=float)
        a = int(np.argmax(h))
        rest = np.delete(h, a)
        cross_out, r_in = float(np.hypot(*rest)), float(rest.min())
    elif kind in ("Cylinder", "Capsule"):
        R, H = dims
        h = np.array([R, R, H])
        a = 2
        cross_out = R
        r_in = min(R, H) if kind == "Cylinder" else R
        if kind == "Capsule":
            h[2] = H + R
    else:
        return None
    k = int(np.clip(np.round(h[a] / max(np.delete(h, a).max(), 1e-9)), 1, _MAX_SPHERES))
    L = 2 * h[a] / k
    c_out = np.zeros((k, 3))
    c_out[:, a] = -h[a] + L * (np.arange(k) + 0.5)
    r_out = np.full(k, np.hypot(L / 2, cross_out))
    span = max(h[a] - r_in, 0.0) if kind != "Capsule" else dims[1]
    m = int(np.clip(np.floor(2 * span / max(r_in, 1e-9)) + 1, 1, _MAX_SPHERES))
    c_in = np.zeros((m, 3))
    c_in[:, a] = np.linspace(-span, span, m) if m > 1 else 0.0
    return c_out, r_out, c_in, np.full(m, r_in)


def _dims(geom: Any) -> tuple[str, tuple[float, ...]]:
    kind = type(geom).__name__
    if kind == "Box":
        return kind, tuple(float(x) for x in geom.halfSide)
    if kind in ("Cylinder", "Capsule"):
        return kind, (float(geom.radius), float(geom.halfLength))
    if kind == "Sphere":
        return kind, (float(geom.radius),)
    return kind, ()


class SpherePrefilter:
    """The sphere sets and pair tables of a :class:`kr16kin.collision.Checker` (see the module docstring)."""

    def __init__(self, checker: Checker) -> None:
        gm = checker.geometry
        n_robot = gm.ngeoms - len(checker.scene)
        joint, ok = [], []
        outs: list[tuple[NDArray, NDArray]] = []
        ins: list[tuple[NDArray, NDArray]] = []
        for o in gm.geometryObjects[:n_robot]:
            kind, dims = _dims(o.geometry)
            s = _spheres(kind, dims)
            joint.append(o.parentJoint)
            ok.append(s is not None)
            if s is None:
                s = (np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), np.zeros(0))
            M = o.placement.homogeneous
            outs.append((s[0] @ M[:3, :3].T + M[:3, 3], s[1]))
            ins.append((s[2] @ M[:3, :3].T + M[:3, 3], s[3]))

        def pack(sets: list[tuple[NDArray, NDArray]]) -> tuple[NDArray, NDArray, NDArray]:
            off = np.concatenate([[0], np.cumsum([len(r) for _, r in sets])]).astype(np.int64)
            return off, np.ascontiguousarray(np.concatenate([c for c, _ in sets]).reshape(-1, 3)), \
                np.concatenate([r for _, r in sets])

        self.joint = np.array(joint, dtype=np.int64)
        self.ok = np.array(ok, dtype=np.bool_)
        self.out_off, self.out_c, self.out_r = pack(outs)
        self.in_off, self.in_c, self.in_r = pack(ins)
        kinds = {"Box": 0, "Cylinder": 1, "Sphere": 2}
        obs = gm.geometryObjects[n_robot:]
        self.obs_kind = np.array([kinds.get(_dims(o.geometry)[0], -1) for o in obs], dtype=np.int64)
        self.obs_dims = np.zeros((len(obs), 3))
        for m, o in enumerate(obs):
            d = _dims(o.geometry)[1]
            self.obs_dims[m, :len(d)] = d
        self.obs_T = np.array([o.placement.inverse().homogeneous for o in obs]).reshape(-1, 4, 4)
        self.pairs = np.array([(cp.first, cp.second) for cp in gm.collisionPairs], dtype=np.int64).reshape(-1, 2)
        table = checker.robot.joint_table
        self.W = np.ascontiguousarray(table.rodrigues)
        self._angles = table.angles if table.has_mimic else None  # mimic rows: every row's angle from q
        self.margin = checker.margin
        self._kernel: Any = None

    def classify(self, Q: NDArray[np.float64]) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """``(hit, free)``, both ``(N,)`` bool: certainly colliding, certainly free (never both)."""
        codes = np.empty(len(Q), dtype=np.int8)
        self.classify_into(np.ascontiguousarray(Q, dtype=float), codes)
        return codes == 1, codes == 0

    def classify_into(self, Q: NDArray[np.float64], codes: NDArray[np.int8]) -> None:
        """The kernel's codes for ``Q`` (C-contiguous float ``(N, 6)``) into ``codes``: 1 hit, 0 free, 2 undecided."""
        if self._angles is not None:
            Q = np.ascontiguousarray(self._angles(Q))
        kernel = self._kernel
        if kernel is None:
            from .broadphase_kernel import classify

            kernel = self._kernel = classify
        kernel(Q, self.W, self.joint, self.ok, self.out_off, self.out_c, self.out_r, self.in_off, self.in_c,
               self.in_r, self.obs_kind, self.obs_dims, self.obs_T, self.pairs, self.margin - EPS, self.margin + EPS,
               codes)
