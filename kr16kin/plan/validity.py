"""State and edge validity for the planner: the project's collision checker, edges checked finely.

A state is valid when :mod:`kr16kin.cell.collision` finds it free (self-collision and the scene,
closer than the clearance counting as a contact). An edge (the straight joint-space segment
from ``qa`` to ``qb``) is valid when every configuration checked along it is free, and the
configurations are spaced so that **no point of the robot's collision geometry moves more
than** ``resolution`` [m] (5 mm by default) between two consecutive checks.

The bound: a point of the geometry carried by joint ``k`` moves, when joint ``i`` (base side
of ``k``) turns by ``dq_i``, by at most ``r_i |dq_i|``, where ``r_i`` bounds its distance to
axis ``i`` over *every* configuration (:func:`reach_radii`): the distance of the next joint's
origin to axis ``i`` (constant in joint ``i``'s frame), plus the lengths of the joint-to-joint
offsets further out, plus the distance of the geometry's local bounding box corners from its
joint's origin (triangle inequality). Along a straight edge the displacement of any point is
therefore at most ``sum_i r_i |qb_i - qa_i|``, and ``n = ceil(sum_i r_i |dq_i| / resolution)``
equal steps keep each under ``resolution``. Between two free checks a point can then reach at
most ``resolution / 2`` into an obstacle; with ``clearance >= resolution / 2`` a checked-free
edge is free.

How the edge is checked: by :class:`kr16kin.plan.certify.CertifiedEdges` (distance-certified
steps, never shorter than ``resolution``: every stretch between two checks is certified free or
within the bound above), except on a robot with mimic joints, where the ``n`` configurations go to
the checker coarse to fine, one batched call per pass: every 64th, then every 16th, every 4th,
then the rest. The dense re-check (:meth:`EdgeChecker.path_hits`) samples every edge at
``resolution`` and sends to the checker the samples that no certified interval of that edge covers.

The checker is reached through :func:`project_checker`, the one place that names the
collision API's keyword.
"""

from __future__ import annotations

import math
import weakref
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..cell.collision import checker
from ..cell.selfcollision import robot_geometry
from .certify import CertifiedEdges, pair_weights

if TYPE_CHECKING:
    from ..cell.collision import Checker
    from ..cell.scene import Scene
    from ..chain.model import Arm

__all__ = ["DEFAULT_RESOLUTION", "EdgeChecker", "project_checker", "reach_radii"]

#: Largest motion [m] of any point of the robot between two checked configurations of an edge.
DEFAULT_RESOLUTION = 0.005
_STRIDES = (64, 16, 4)  # the coarse passes over an edge, before the rest
#: per checker: its robot's reach radii and the pair weights (None: no certified edges), computed once
_DERIVED: weakref.WeakKeyDictionary[Checker, tuple[NDArray[np.float64], NDArray[np.float64] | None]] = \
    weakref.WeakKeyDictionary()


def project_checker(robot: Arm, scene: Scene | None, clearance: float) -> Checker:
    """The project's collision checker for ``robot`` in ``scene`` with ``clearance`` [m]."""
    return checker(robot, scene, clearance)


def reach_radii(robot: Arm) -> NDArray[np.float64]:
    """``(dof,)`` [m] per joint, a bound on the distance of any collision geometry beyond it to its axis.

    Valid at every configuration (see the module docstring); geometry fixed to the base does not count.

    Raises:
        CollisionGeometryError: the robot has no collision geometry.
    """
    rg = robot_geometry(robot)
    m = robot.model
    parents = list(m.parents)
    extent = np.zeros(m.njoints)  # farthest geometry point from each joint's origin, geometry on that joint
    for obj in rg.model.geometryObjects:
        j = int(obj.parentJoint)
        if j == 0:
            continue
        g = obj.geometry
        g.computeLocalAABB()
        lo, hi = np.asarray(g.aabb_local.min_), np.asarray(g.aabb_local.max_)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        P = obj.placement
        pts = corners @ np.asarray(P.rotation).T + np.asarray(P.translation)
        extent[j] = max(extent[j], float(np.linalg.norm(pts, axis=1).max()))
    offset = np.array([float(np.linalg.norm(m.jointPlacements[j].translation)) for j in range(m.njoints)])

    def beyond(j: int) -> float:
        """The farthest geometry point from joint ``j``'s origin, over the subtree of ``j``."""
        best = extent[j]
        for c in range(1, m.njoints):
            if parents[c] == j:
                best = max(best, offset[c] + beyond(c))
        return best

    radii = np.zeros(robot.dof)
    for i, jid in enumerate(robot.joint_ids):
        axis = np.asarray(robot.joint_axes[i], dtype=float)
        best = 0.0
        for obj in rg.model.geometryObjects:  # geometry on joint i itself: its distance to the axis
            if int(obj.parentJoint) == jid:
                g, P = obj.geometry, obj.placement
                lo, hi = np.asarray(g.aabb_local.min_), np.asarray(g.aabb_local.max_)
                corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                                    for z in (lo[2], hi[2])])
                pts = corners @ np.asarray(P.rotation).T + np.asarray(P.translation)
                best = max(best, float(np.linalg.norm(pts - np.outer(pts @ axis, axis), axis=1).max()))
        for c in range(1, m.njoints):
            if parents[c] == jid:
                t = np.asarray(m.jointPlacements[c].translation, dtype=float)
                best = max(best, float(np.linalg.norm(t - (t @ axis) * axis)) + beyond(c))
        radii[i] = best
    return radii


class EdgeChecker:
    """Validity of states and straight joint-space edges for one robot, scene and clearance.

    Attributes:
        checker: the project's :class:`kr16kin.cell.collision.Checker`.
        radii: :func:`reach_radii` [m]; ``resolution``: the largest point motion between checks [m].
        n_states, n_edges: how many states and edges were checked (edges: configurations checked in them
            count in ``n_edge_states``).
    """

    def __init__(self, robot: Arm, scene: Scene | None, clearance: float = 0.0,
                 resolution: float = DEFAULT_RESOLUTION) -> None:
        self.checker = c = project_checker(robot, scene, clearance)
        hit = _DERIVED.get(c)
        if hit is None:
            plain = robot.joint_table.has_mimic or not len(c.prefilter.pairs)  # mimic: the march needs every angle
            hit = _DERIVED[c] = (reach_radii(robot), None if plain else pair_weights(robot, c))
        self.radii = hit[0]
        self.resolution = float(resolution)
        self.n_states = self.n_edges = self.n_edge_states = 0
        self.certified: CertifiedEdges | None = None if hit[1] is None else CertifiedEdges(
            c, hit[1], self.radii, resolution)

    def steps(self, qa: NDArray[np.float64], qb: NDArray[np.float64]) -> int:
        """How many equal steps the edge ``qa -> qb`` needs (>= 1)."""
        return max(1, math.ceil(float(self.radii @ np.abs(qb - qa)) / self.resolution))

    def state_free(self, q: NDArray[np.float64]) -> bool:
        """Whether ``q`` ``(6,)`` is free."""
        self.n_states += 1
        return not self.checker.any(q)

    def edge_free(self, qa: NDArray[np.float64], qb: NDArray[np.float64]) -> bool:
        """Whether the edge ``qa -> qb`` is free at every check, ``qb`` included (``qa`` assumed free).

        Coarse to fine: every 64th configuration first, then every 16th, 4th, and the rest, one batched
        call each, stopping at the first pass that finds a contact.
        """
        self.n_edges += 1
        if self.certified is not None:
            return self.certified.edge_free(qa, qb)
        n = self.steps(qa, qb)
        t = np.arange(1, n + 1, dtype=float) / n
        Q = qa + t[:, None] * (qb - qa)
        self.n_edge_states += n
        todo = np.ones(n, dtype=bool)
        for stride in _STRIDES:
            if n <= 2 * stride:
                continue
            pick = np.zeros(n, dtype=bool)
            pick[stride - 1::stride] = True
            pick[-1] = True
            pick &= todo
            if pick.any():
                if self.checker.batch(np.ascontiguousarray(Q[pick])).any():
                    return False
                todo &= ~pick
        return not bool(self.checker.batch(np.ascontiguousarray(Q[todo])).any())

    def _covered(self, qa: NDArray[np.float64], qb: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Which of the edge's parameters ``t`` lie in an interval certified free when the edge was checked."""
        cover = np.zeros(len(t), dtype=bool)
        kept = self.certified.kept if self.certified is not None else {}
        C = kept.get((qa.tobytes(), qb.tobytes()))
        if C is None:
            C = kept.get((qb.tobytes(), qa.tobytes()))
            if C is None:
                return cover
            C = np.column_stack([1.0 - C[:, 0] - C[:, 1], C[:, 1]])  # the edge checked the other way
        C = C[C[:, 1] > 0]
        if not len(C):
            return cover
        C = C[np.argsort(C[:, 0], kind="stable")]  # disjoint intervals: only the last one starting before t can hold it
        k = np.searchsorted(C[:, 0], t, side="right") - 1
        ok = k >= 0
        cover[ok] = t[ok] <= C[k[ok], 0] + C[k[ok], 1]
        return cover

    def path_hits(self, path: NDArray[np.float64]) -> int:
        """Dense re-check of a whole path ``(N, 6)``: the index of the first edge that collides, or -1.

        Every edge is sampled at :attr:`resolution` (both ends included); a sample is free when it lies
        in an interval certified free when the planner checked that edge (:mod:`kr16kin.plan.certify`),
        else it goes to the checker, all in one batch.
        """
        if len(path) == 0:
            return -1
        path = np.ascontiguousarray(path, dtype=float)
        chunks = [path[:1]]
        owner = [np.array([0])]
        for k in range(len(path) - 1):
            n = self.steps(path[k], path[k + 1])
            t = np.arange(1, n + 1, dtype=float) / n
            t = t[~self._covered(path[k], path[k + 1], t)]
            chunks.append(path[k] + t[:, None] * (path[k + 1] - path[k]))
            owner.append(np.full(len(t), k))
        hit = self.checker.batch(np.ascontiguousarray(np.concatenate(chunks)))
        if not hit.any():
            return -1
        return int(np.concatenate(owner)[int(np.argmax(hit))])

    def first_pair(self, q: NDArray[np.float64]) -> Any:
        """The first colliding pair at ``q`` (robot link first), or None."""
        return self.checker.first(q)
