"""Distance-certified edge checks (conservative advancement) on the project's checker.

The bound: a point of a robot object ``g`` moves, when joint ``i`` (one of ``g``'s joints,
base side) turns by ``dq_i``, by at most ``R[g, i] |dq_i|`` (:func:`object_radii`: the distance
of the next joint's origin to axis ``i``, plus the joint-to-joint offsets further out to
``g``'s joint, plus the distance of ``g``'s bounding box corners from that joint; valid at every
configuration). So along a straight joint-space edge ``qa + t dq`` the distance of a checked pair
shrinks, per unit of ``t``, by at most

* ``sum_i R[a, i] |dq_i|`` over ``a``'s joints, for robot object ``a`` against an obstacle;
* ``sum_i R[o, i] |dq_i|`` over the joints of one object ``o`` of the pair and not of the
  other, for a self pair: seen from either object the other moves through those joints only.

These are the pair's ``rates`` (:func:`pair_weights` ``@ |dq|``). With ``d`` a lower bound on the pair's
distance at ``t`` and ``floor`` = clearance + :data:`kr16kin.cell.broadphase.EPS`, the pair stays
further than the clearance for the next ``(d - floor) / rate`` of ``t``: an interval certified
free for that pair, and for the configuration when taken over every pair.

:class:`CertifiedEdges` marches along an edge by these intervals: ``d`` from the sphere tables
of the prefilter (:mod:`kr16kin.plan.certify_kernel`, compiled), and where those cannot
certify a pair, from coal's distance on the real shapes (:meth:`kr16kin.cell.collision.Checker.pair_distances`).
A step is never shorter than the fixed resolution (``resolution`` [m] of point motion, as in
:mod:`kr16kin.plan.validity`), so every stretch between two checked configurations is either
certified free or short enough for the fixed-resolution guarantee; a configuration whose pair
distance is not above ``floor`` gets the exact collision verdict (:meth:`Checker.any`).

Each free edge's certificates (the start ``t`` and length ``h`` of every certified interval) are
kept, so that the dense re-check of the final path (:meth:`kr16kin.plan.validity.EdgeChecker.path_hits`)
checks only the dense configurations that no certificate covers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..cell.selfcollision import robot_geometry

if TYPE_CHECKING:
    from ..cell.collision import Checker
    from ..chain.model import Arm

__all__ = ["object_radii", "pair_weights", "CertifiedEdges"]

_SAFETY = 1 + 1e-9  # rates and radii scaled up by this (rounding)
_MAX_KEPT = 20000  # edges whose certificates are kept
_WARM: list[bool] = []  # the march was called once in this process
_PROBE = np.array([0.5, 0.25, 0.75, 1.0])  # probed first by the prefilter alone


def _corners(obj: object) -> NDArray[np.float64]:
    """The 8 corners of a geometry object's local bounding box, in its parent joint's frame."""
    g = obj.geometry  # type: ignore[attr-defined]
    g.computeLocalAABB()
    lo, hi = np.asarray(g.aabb_local.min_), np.asarray(g.aabb_local.max_)
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    P = obj.placement  # type: ignore[attr-defined]
    return c @ np.asarray(P.rotation).T + np.asarray(P.translation)


def object_radii(robot: Arm) -> NDArray[np.float64]:
    """``(n_objects, dof)`` [m]: a bound on the distance of robot collision object ``g`` to joint ``i``'s axis.

    Valid at every configuration (module docstring); 0 where joint ``i`` does not carry ``g``
    (and for the fixed base's objects). Objects in :func:`kr16kin.cell.selfcollision.robot_geometry`'s order.

    Raises:
        CollisionGeometryError: the robot has no collision geometry.
    """

    rg = robot_geometry(robot)
    m = robot.model
    parents = list(m.parents)
    offset = [float(np.linalg.norm(m.jointPlacements[j].translation)) for j in range(m.njoints)]
    objs = list(rg.model.geometryObjects)
    out = np.zeros((len(objs), robot.dof))
    for gi, obj in enumerate(objs):
        jg = int(obj.parentJoint)
        if jg == 0:
            continue
        pts = _corners(obj)
        extent = float(np.linalg.norm(pts, axis=1).max())
        chain = [jg]  # jg and its ancestors, child first
        while parents[chain[-1]] != 0:
            chain.append(parents[chain[-1]])
        for i, jid in enumerate(robot.joint_ids):
            if jid not in chain:
                continue
            axis = np.asarray(robot.joint_axes[i], dtype=float)
            if jid == jg:
                out[gi, i] = float(np.linalg.norm(pts - np.outer(pts @ axis, axis), axis=1).max())
                continue
            k = chain.index(jid)
            c = chain[k - 1]  # the child of jid towards jg
            t = np.asarray(m.jointPlacements[c].translation, dtype=float)
            further = sum(offset[j] for j in chain[:k - 1])  # the offsets of the joints after c, down to jg
            out[gi, i] = float(np.linalg.norm(t - (t @ axis) * axis)) + further + extent
    return out * _SAFETY


def _carried(robot: Arm) -> NDArray[np.bool_]:
    """``(n_objects, dof)``: whether joint ``i`` carries robot collision object ``g``."""

    parents = list(robot.model.parents)
    objs = list(robot_geometry(robot).model.geometryObjects)
    out = np.zeros((len(objs), robot.dof), dtype=bool)
    for gi, obj in enumerate(objs):
        j = int(obj.parentJoint)
        while j != 0:
            if j in robot.joint_ids:
                out[gi, robot.joint_ids.index(j)] = True
            j = parents[j]
    return out


def pair_weights(robot: Arm, checker: Checker) -> NDArray[np.float64]:
    """``(K, dof)`` [m/rad] per pair of ``checker.prefilter.pairs``: ``rate = weights @ |dq|`` (module docstring)."""
    R = object_radii(robot)
    pairs = checker.prefilter.pairs
    n = R.shape[0]
    carried = _carried(robot)
    W = np.zeros((len(pairs), robot.dof))
    for k, (a, b) in enumerate(pairs):
        if b >= n:
            W[k] = R[a]
        else:
            only_a, only_b = carried[a] & ~carried[b], carried[b] & ~carried[a]
            W[k] = np.where(only_a, R[a], 0.0) + np.where(only_b, R[b], 0.0)
    return W


class CertifiedEdges:
    """Certified checks of straight edges (module docstring) for one checker.

    Attributes:
        samples: configurations visited by the march; coal_pairs: pairs coal measured; exact: exact verdicts asked;
            probed: edges refused by the probes alone.
    """

    def __init__(self, checker: Checker, weights: NDArray[np.float64], radii: NDArray[np.float64],
                 resolution: float) -> None:
        self.checker = checker
        self.weights = weights  # pair_weights(robot, checker)
        self.radii = radii
        self.resolution = float(resolution)
        pf = checker.prefilter
        self._tables = (pf.W, pf.joint, pf.out_off, pf.out_c, pf.out_r, pf.bound_c, pf.bound_r, pf.obs_kind,
                        pf.obs_dims, pf.obs_T, pf.ob_off, pf.ob_c, pf.ob_r, pf.ob_bc, pf.ob_br, pf.pairs, pf.P)
        self.floor = float(pf.hi)
        self._lb = np.empty(len(pf.pairs))
        self._X = np.empty((len(pf.joint), 4, 4))
        self.kept: dict[tuple[bytes, bytes], NDArray[np.float64]] = {}
        self.samples = self.coal_pairs = self.exact = self.probed = 0
        if not _WARM:  # compile (or load) the march now, not inside a caller's time limit
            from .certify_kernel import march

            # called directly: through edge_free a probe that certainly collides would return before it
            q = np.zeros(len(radii))
            n_pairs = len(pf.pairs)
            march(q, q + 1e-9, 0.0, 1.0, np.ones(n_pairs), self.floor, np.full(n_pairs, -1.0), *self._tables,
                  self._lb, self._X, np.empty((4, 2)), 0)
            _WARM.append(True)

    def edge_free(self, qa: NDArray[np.float64], qb: NDArray[np.float64]) -> bool:
        """Whether every configuration of ``qa -> qb`` is free, ``qb`` included (``qa`` assumed free)."""
        from .certify_kernel import march

        qa = np.ascontiguousarray(qa, dtype=float)
        dq = np.ascontiguousarray(qb - qa, dtype=float)
        adq = np.abs(dq)
        total = float(self.radii @ adq)  # the fixed-resolution bound over the whole edge [m]
        if total == 0.0:
            return True  # no point of the robot moves: qb's geometry is qa's
        res_t = self.resolution / total
        if (self.checker.prefilter.classify(qa + _PROBE[:, None] * dq) == 1).any():
            self.probed += 1
            return False  # a probe certainly collides (the prefilter's inner spheres): no march needed
        rates = np.ascontiguousarray(self.weights @ adq * _SAFETY + 1e-300)
        lb, X, floor = self._lb, self._X, self.floor
        until = np.full(len(rates), -1.0)  # per pair: certified free up to this t
        cert = np.empty((int(np.ceil(1.0 / res_t)) + 3, 2))
        nc, t = 0, 0.0
        pd, any_hit = self.checker.pair_distances, self.checker.any
        while True:
            t, n, nc = march(qa, dq, t, res_t, rates, floor, until, *self._tables, lb, X, cert, nc)
            self.samples += n
            if t > 1.0:
                break
            unsure = np.flatnonzero(lb <= floor)
            self.coal_pairs += len(unsure)
            close = False
            for k, d in zip(unsure.tolist(), pd(X, unsure).tolist()):
                if d > floor:
                    until[k] = t + (d - floor) / rates[k]
                else:
                    until[k] = t
                    close = True
            if close:
                self.exact += 1
                if t > 0.0 and any_hit(qa + t * dq):
                    return False
            h = float(until.min()) - t
            cert[nc, 0], cert[nc, 1] = t, h
            nc += 1
            if t + h >= 1.0:
                break
            t = min(1.0, t + max(h, res_t))
        if len(self.kept) >= _MAX_KEPT:
            self.kept.clear()
        self.kept[(qa.tobytes(), np.asarray(qb, dtype=float).tobytes())] = cert[:nc].copy()
        return True
