"""One chunk of a capability map: the IK of every (voxel, orientation) pair, reduced per voxel.

For the chunk's voxel centres ``p_v`` (base frame [m]) that the reach bound does not rule
out (:meth:`kr16kin.reach.grid.Grid.candidates`) and the sampled tool orientations ``R_m``,
the TCP targets ``[[R_m, p_v], [0, 1]]`` go through the robot's batched closed-form IK
(:meth:`kr16kin.robot.Robot.ik_batch`: all 8 branches, each moved to an in-limit
representative where one exists). A solution counts when it lies within the joint limits
(and, with a scene, is collision-free); the compiled reduction
(:func:`kr16kin.reach.kernels.reduce_chunk`) then gives per voxel the number of
orientations reached by each branch and by any branch, and the best manipulability.

Everything here is a pure function of (robot, spec, block): the in-process path and the
Dask workers call the same :func:`compute_block`, which is why their maps are identical.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..cell.collision import in_collision
from ..errors import KinematicsError
from ..ik.closed_form.solver import BatchIKResult, batch_arrays
from ..ik.registry import solve_batch
from .grid import Block, Grid

if TYPE_CHECKING:
    from ..chain.model import Arm

__all__ = ["MapSpec", "BlockResult", "compute_block", "jacobian_tables", "JacobianTables", "targets_for", "BRANCH_NAMES", "POSES_PER_CALL"]

#: Branch ``i`` of :meth:`Robot.ik_batch`'s fixed order, named as :attr:`kr16kin.ik.result.Branch.name`
#: (index = 4 * shoulder back + 2 * elbow down + wrist flip).
BRANCH_NAMES: tuple[str, ...] = tuple(
    f"{'back' if i & 4 else 'front'}/{'down' if i & 2 else 'up'}/{'flip' if i & 1 else 'noflip'}" for i in range(8))


@dataclass(frozen=True)
class MapSpec:
    """What every chunk of one map shares: the grid, the orientations ``(M, 3, 3)``, the options."""

    grid: Grid
    rotations: NDArray[np.float64]
    manipulability: bool = True
    scene: Any = None
    clearance: float = 0.0  # [m] with a scene: closer counts as colliding

    @property
    def n_orientations(self) -> int:
        return len(self.rotations)


@dataclass(frozen=True)
class BlockResult:
    """Per voxel of one chunk ``(bx, by, bz)``: orientations reached per branch ``(..., 8)``, by any, best ``|det J|``."""

    block: Block
    counts: NDArray[np.int32]
    reach: NDArray[np.int32]
    manipulability: NDArray[np.float64]
    n_targets: int

    def totals(self) -> BlockResult:
        """This result without its arrays (once they are in a store): only its pose count travels on."""
        return BlockResult(self.block, np.zeros((0, 8), np.int32), np.zeros(0, np.int32), np.zeros(0), self.n_targets)


class JacobianTables(NamedTuple):
    """Constants of :func:`kr16kin.reach.kernels.det_jacobian` for one chain (that module's doc)."""

    W: NDArray[np.float64]
    b: NDArray[np.float64]
    R1: NDArray[np.float64]
    p2: NDArray[np.float64]
    G: NDArray[np.float64]
    det_s: float


def jacobian_tables(robot: Arm) -> JacobianTables:
    """The chain's Rodrigues table ``W`` ``(6, 3, 10)``, the joint axes in their parent frames ``b``,
    and the constant lines of joints 1 and 2 at ``q1 = 0`` reduced to ``(G, |det S|)``.

    ``A0 + A2`` is a joint placement's rotation ``Rp`` and ``A1 = Rp K`` with ``K`` the
    cross-product matrix of the joint's own axis ``a``; its parent-frame axis is ``Rp a``.
    """
    W = np.ascontiguousarray(robot.joint_table.rodrigues, dtype=float)
    if W.shape != (6, 3, 10):  # a mimic joint adds rows; no closed-form family accepts such a chain
        raise KinematicsError(f"capability maps need 6 independent joints and no mimic joint, got a table of {W.shape}")
    Rp = W[:, :, 0:3] + W[:, :, 6:9]
    K = np.einsum("nji,njk->nik", Rp, W[:, :, 3:6])
    b = np.ascontiguousarray(np.einsum("nij,nj->ni", Rp, np.stack([K[:, 2, 1], K[:, 0, 2], K[:, 1, 0]], -1)))
    p1, z1 = W[0, :, 9], b[0]
    R1 = np.ascontiguousarray(Rp[0])  # after joint 1 at q1 = 0
    p2, z2 = p1 + R1 @ W[1, :, 9], R1 @ b[1]
    C = np.column_stack([np.r_[np.cross(p1, z1), z1], np.r_[np.cross(p2, z2), z2]])
    U, S = np.linalg.qr(C, mode="complete")
    return JacobianTables(W, b, R1, np.ascontiguousarray(p2), np.ascontiguousarray(U.T[2:]), abs(S[0, 0] * S[1, 1]))


#: Poses per IK call inside a chunk: the chunk's voxels go through ``ik_batch`` in groups of about
#: this many poses, each group written into the same arrays (``out=``): the targets, the IK result
#: and the mask, ~11 MB, kept by each thread that computes chunks (:func:`_scratch`) so that the
#: next group, chunk and map reuse them. Fresh arrays per chunk would be ~140 MB of fresh pages for
#: a chunk of 262 144 poses in one call, and ~11 MB per chunk in groups; a Dask worker (which
#: glibc is told to hand freed memory back to the system: ``MALLOC_TRIM_THRESHOLD_``) faults
#: them in again for every chunk.
POSES_PER_CALL = 16384


def targets_for(points: NDArray[np.float64], rotations: NDArray[np.float64],
                out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """``(V M, 4, 4)`` poses, voxel-major: pose ``v M + m`` is rotation ``m`` at point ``v``
    (written into ``out``, ``(V M, 4, 4)`` C-contiguous, when given)."""
    V, M = len(points), len(rotations)
    T = np.empty((V, M, 4, 4)) if out is None else out.reshape(V, M, 4, 4)
    T[:, :, :3, :3] = rotations[None]
    T[:, :, :3, 3] = points[:, None, :]
    T[:, :, 3, :3] = 0.0
    T[:, :, 3, 3] = 1.0
    return T.reshape(V * M, 4, 4)


_local = threading.local()


def _scratch(n: int) -> tuple[NDArray[np.float64], Any, NDArray[np.bool_]]:
    """Buffers for IK groups of up to ``n`` poses: targets ``(n, 4, 4)``, a
    :class:`~kr16kin.ik.closed_form.solver.BatchIKResult` of ``n`` rows and a mask ``(n, 8)``.
    This thread's own (see :data:`POSES_PER_CALL`), unless a group is larger than that: a map of
    more than :data:`POSES_PER_CALL` orientations solves one voxel per group, in arrays of its own."""
    s = getattr(_local, "scratch", None)
    if s is None or len(s[0]) < n:
        T = np.empty((n, 4, 4))
        s = (T, BatchIKResult(*batch_arrays(None, n, 8, T)), np.empty((n, 8), np.bool_))
        if n <= POSES_PER_CALL:
            _local.scratch = s
    return s


def _head(res: Any, n: int) -> Any:
    """The first ``n`` rows of a batch result (views: C-contiguous, writeable, as ``out=`` wants them)."""
    return type(res)(*(getattr(res, f.name)[:n] for f in fields(res)))


def _own_copy(robot: Arm) -> Arm:
    """This thread's copy of ``robot`` (a collision checker keeps Pinocchio/coal scratch data: one per thread)."""
    copies: dict[int, tuple[Arm, Arm]] = _local.__dict__.setdefault("copies", {})
    hit = copies.get(id(robot))
    if hit is None or hit[0] is not robot:
        hit = copies[id(robot)] = (robot, robot.with_tool(robot.tool))
    return hit[1]


def _collision_free(robot: Arm, scene: Any, Q: NDArray[np.float64], ok: NDArray[np.bool_],
                    clearance: float = 0.0) -> NDArray[np.bool_]:
    """``ok`` with the solutions in collision with ``scene`` (or with the arm itself) removed."""
    idx = np.flatnonzero(ok.ravel())
    if len(idx) == 0:
        return ok
    hit = np.asarray(in_collision(_own_copy(robot), Q.reshape(-1, 6)[idx], scene, clearance=clearance), dtype=bool)
    out = ok.copy().ravel()
    out[idx[hit]] = False
    return out.reshape(ok.shape)


def compute_block(robot: Arm, spec: MapSpec, block: Block) -> BlockResult:
    """The map's values on one chunk (module doc); voxels the reach bound rules out get 0 and NaN."""
    from . import kernels  # imported on first use: loads or compiles the map's kernels

    grid = spec.grid
    sx, sy, sz = grid.slices(block)
    shape = (sx.stop - sx.start, sy.stop - sy.start, sz.stop - sz.start)
    V = shape[0] * shape[1] * shape[2]
    counts = np.zeros((V, 8), np.int32)
    reach = np.zeros(V, np.int32)
    manip = np.full(V, np.nan)
    points = grid.centres(block)
    cand = np.flatnonzero(grid.candidates(points))
    n_targets = 0
    if len(cand):
        M = spec.n_orientations
        step = max(1, POSES_PER_CALL // M)  # voxels per IK call
        tables = jacobian_tables(robot)
        c, r, w = np.empty((len(cand), 8), np.int32), np.empty(len(cand), np.int32), np.empty(len(cand))
        T_buf, res_buf, ok_buf = _scratch(min(step, len(cand)) * M)
        for a in range(0, len(cand), step):
            b = min(a + step, len(cand))
            n = (b - a) * M
            T = targets_for(points[cand[a:b]], spec.rotations, T_buf[:n])
            res = solve_batch(robot, T, out=_head(res_buf, n))
            ok = np.logical_and(res.within_limits, res.valid, out=ok_buf[:n])
            if spec.scene is not None:
                ok = _collision_free(robot, spec.scene, res.solutions, ok, spec.clearance)
            kernels.reduce_chunk(res.solutions, ok, M, *tables, spec.manipulability, c[a:b], r[a:b], w[a:b])
            n_targets += n
        counts[cand], reach[cand], manip[cand] = c, r, w
    return BlockResult(block, counts.reshape(*shape, 8), reach.reshape(shape), manip.reshape(shape), n_targets)
