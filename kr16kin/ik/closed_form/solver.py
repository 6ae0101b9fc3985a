"""The closed-form IK solver (``solver="analytic"``): every branch, every in-limit winding.

:class:`AnalyticSolver` works for any arm whose family :func:`kr16kin.ik.closed_form.detect.detect`
recognises and proves by FK at load (OPW: Brandstötter et al. 2014, the family of the
KR 16-2 and of the paper's Section 4; UR-type arms). Steps of :meth:`~AnalyticSolver.solve`,
all in one compiled call (the family's ``single`` kernel, :mod:`.kernels`):

1. TCP target -> the family's end frame (``pre @ T @ post``: base mapping, tool removed);
2. the 8 raw geometric branches of the family (NaN where one does not exist); on a snapped
   family (a vendor file with rounded constants) each refined by Newton steps on the exact
   model to ``TOL.refine`` (1e-12), a branch that does not converge dropped;
3. with ``limits=True`` (default) every in-limit representative ``q + 2 pi k`` of every
   branch: a joint whose range exceeds 2 pi (A1 at +-185 deg, A4 and A6 at +-350 deg on the
   KR 16-2) can give two; branches with no in-limit representative are dropped;
4. residuals by the robot's own forward kinematics (the chain of Pinocchio joint placements
   and axes, not the family's parameters): a branch that does not reproduce the target
   within ``TOL.position`` / ``TOL.orientation`` is dropped (never returned beside
   ``success``); solutions within ``TOL.duplicate`` of each other (stretched or folded
   elbow, A5 = 0) are returned once;
5. limit flags and branch labels by the rule of :func:`kr16kin.ik.result.label_branches`
   (the same compiled function for every solver).

Python builds the :class:`~kr16kin.ik.result.IKResult` only. Every returned solution
reproduces the target, so ``success`` is "at least one solution"; ``info["dropped"]``
counts the branches steps 2 and 4 dropped, and the message says why when none is left.

Singularities: at A5 = 0 only A4 + A6 is determined, A4 keeps the seed's value (0 without a
seed); with the wrist centre on the A1 axis A1 is free, the seed's A1 (or 0) is used; both are
flagged ``singular``. An unreachable pose gives an empty result whose message says how far
out it is; a pose whose solutions all violate the limits says so.

:meth:`~AnalyticSolver.solve_batch` does the same for ``(N, 4, 4)`` targets in one compiled
loop, keeping the fixed 8 slots (one in-limit representative per slot).
"""

from __future__ import annotations

import sys
import threading
import time
from functools import partial
from operator import itemgetter
from struct import unpack as _unpack
from typing import TYPE_CHECKING, Any, Callable, ClassVar

import numpy as np
from numpy.typing import NDArray

from ...errors import KinematicsError, check_flag
from ...jit import entry_point
from ...parallel import run_claims, run_rows
from ..chain_kernels import chain_fields
from ...poses import as_pose, as_poses
from ..result import (BRANCH_TABLE, IN_INFO, RAW_BRANCHES, VALIDATES_TARGET, BatchIKResult, Deferred, IKResult,
                      Pending, batch_arrays)
from ...tolerances import TOL
from .claims import CHECK_TARGETS, TARGET_FAILED, TARGETS_VALID
from .detect import KIND_CACHE, _sample, detect, kind_key
from .family import Family
from .kernels import INVALID_TARGET, SINGLE_HEAD, SINGLE_ROW0

if TYPE_CHECKING:
    from ...chain.model import Arm

__all__ = ["AnalyticSolver", "BatchIKResult", "batch_arrays", "LIMIT_TOL", "DUPLICATE_TOL"]

#: Under their former names here (the general solver imports them): :data:`TOL` ``.limit`` and ``.duplicate``.
LIMIT_TOL, DUPLICATE_TOL = TOL.limit, TOL.duplicate

_TWO_PI = 2 * np.pi
_H = SINGLE_HEAD
_R0 = SINGLE_ROW0  # the output's first row in the buffer (rows 0-2: the target's copy)
_O = 6 * SINGLE_ROW0  # its first float
_clock = time.perf_counter
_as_pose = as_pose
_new = object.__new__
_alloc, _zeros, _I64 = np.empty, np.zeros, np.int64
_ndarray, _F64, _SHAPE = np.ndarray, np.dtype(np.float64), (4, 4)  # what the single entry takes (any strides)
#: Most solutions the single-pose call's output buffer first holds with ``limits=True`` (with ``limits=False``
#: the 8 branches): a pose with more is solved again into a buffer of the rows asked for, and the solver's
#: buffer grows to hold a quarter more (2% of KR 16-2 poses have more than 32, at most 48; a UR arm's joints
#: turn +-2 pi: hundreds of windings).
_BUFFER_SOLUTIONS = 32

#: (robot kind (:func:`~.detect.kind_key`), family type) whose compiled inverse passed check 9.
_CHECKED: set[tuple[bytes, Any]] = set()
#: (branches, slots) by the bytes of the kernel's slots and label codes (the same few sequences recur).
_LABELS: dict[bytes, tuple[tuple, tuple]] = {}


def _why_none(family: tuple[Callable[[Any, NDArray[np.float64]], str], Any, NDArray[np.float64], NDArray[np.float64],
                             bool], target: NDArray[np.float64], f: NDArray[np.float64]) -> str:
    """Why a pose has no solution left: out of reach (``pre @ target @ post``: the pose in the family frame),
    branches not reproducing the target (or, on a snapped family, not converging), or all outside the limits.
    ``family``: ``(reach_message, params, pre, post, refined)``; ``target``: the buffer's rows 0-2 (the pose solved,
    its first 16 floats); ``f``: the single kernel's buffer (its head)."""
    reach_message, params, pre, post, refined = family
    n_geo, n_bad, bad_pos, bad_ori = f[_R0, :4].tolist()
    if n_geo == 0:  # every far pose comes here
        return reach_message(params, pre @ target.reshape(-1)[:16].reshape(4, 4) @ post)
    if n_bad:
        how = "did not converge under Newton refinement on the exact model" if refined else "do not reproduce the target"
        return (f"{n_bad:.0f} of {n_geo:.0f} geometric solutions {how} (worst residual {bad_pos:.3g} m / "
                f"{bad_ori:.3g} rad, tolerance {TOL.position:g} m / {TOL.orientation:g} rad)"
                + ("; the others lie outside the joint limits" if n_bad < n_geo else ""))
    return f"all {n_geo:.0f} geometric solutions lie outside the joint limits (limits=False gives the raw branches)"


def _labels(f: NDArray[np.float64], K: int) -> tuple[tuple, tuple]:
    """(branches, slots) of the ``K`` solutions in the single kernel's flat buffer ``f``, by the bytes of
    its slots and label codes (the same few sequences recur: kept in :data:`_LABELS`)."""
    o = _O + 8 * K + _H  # after Q (6 K), the head, pos and ori (K each)
    key = f[o:o + 2 * K].tobytes()
    labels = _LABELS.get(key)
    if labels is None:
        if len(_LABELS) > 4096:
            _LABELS.clear()
        codes = _unpack(f"{2 * K}q", key)  # slots, then 64 * status + turn (int64)
        branches = itemgetter(*codes[K:])(BRANCH_TABLE) if K > 1 else tuple(BRANCH_TABLE[c] for c in codes[K:])
        labels = _LABELS[key] = (branches, codes[:K])
    return labels


class _Packed(Pending):
    """The deferred fields of the :class:`~kr16kin.ik.result.IKResult` s of one solver: each result holds
    its solutions as ``K`` rows of the single kernel's output buffer ``F`` (from row :data:`~.kernels.SINGLE_ROW0`:
    :func:`~.kernels.post_single`; ``solutions.base`` is ``F``), and the rest is made from ``F`` on first read:
    ``target`` (the copy the kernel solved, rows 0-2: :func:`~.kernels.take_target`), the residual and
    flag arrays together (views of ``F``), ``branches`` (:func:`_labels`), and ``info`` last (reading
    it makes every field still deferred). One object per solver (``kind``, ``refined``: its family's),
    held by each result's ``info`` field, the other deferred fields holding
    :data:`~kr16kin.ik.result.IN_INFO`: a result costs no placeholder object of its own."""

    __slots__ = ("kind", "refined")

    def __init__(self, kind: str, refined: bool) -> None:
        self.kind, self.refined = kind, refined

    def fill(self, fields: dict[str, Any], name: str) -> Any:
        Q = fields["solutions"]
        f, K = Q.base.ravel(), len(Q)  # a view (the buffer is C-contiguous)
        if name == "target" or name == "info":
            if isinstance(fields["target"], Pending):
                fields["target"] = f[:16].reshape(4, 4)
            if name == "target":
                return fields["target"]
        if name == "branches" or name == "info":
            labels = _labels(f, K) if K else ((), ())
            if isinstance(fields["branches"], Pending):
                fields["branches"] = labels[0]
            if name == "branches":
                return fields["branches"]
        if isinstance(fields["position_residuals"], Pending):  # the arrays, on the first read of any (or of info)
            h = _O + 6 * K + _H
            o = 8 * (h + 4 * K)
            b = f.view(_BOOL)
            fields["position_residuals"] = f[h:h + K]
            fields["orientation_residuals"] = f[h + K:h + 2 * K]
            fields["within_limits"] = b[o:o + K]
            fields["singular"] = b[o + K:o + 2 * K]
        if name == "info":
            v = fields["info"] = {"geometric_branches": int(f.item(_O + 6 * K)), "branch_slots": labels[1],
                                  "family": self.kind, "refined": self.refined, "dropped": int(f.item(_O + 6 * K + 1))}
            return v
        return fields[name]


_BOOL = np.dtype(np.bool_)


class AnalyticSolver:
    """Closed-form IK for the arms :func:`kr16kin.ik.closed_form.detect.detect` accepts.

    Raises:
        KinematicsError: (at construction) the arm fits no closed-form family.
    """

    name: ClassVar[str] = "analytic"
    #: solve(T, limits=False); solve_target (robot.ik's common call)
    capabilities: ClassVar[frozenset[str]] = frozenset({RAW_BRANCHES, VALIDATES_TARGET})

    def __init__(self, robot: Arm) -> None:
        self.robot = robot
        self.family: Family = detect(robot)
        layout, self._single, self._batch = self.family.type.kernels(self.family.refined)
        #: the batch kernel claims its rows (:func:`~kr16kin.parallel.run_claims`): the claims array's length
        self._claims = getattr(sys.modules[self._batch.__module__], "CLAIMS", 0)
        self._kept = _Kept()  # each thread's last small batch's arrays (_fresh_arrays)
        self._c = self._constants(layout)
        self._tool_inv = np.linalg.inv(robot.tool)
        self._free_wrist = self.family.type.free_wrist
        self._free_base = self.family.type.free_base
        self._kind = self.family.kind
        self._refined = self.family.refined
        self._reach_message = self.family.type.reach_message
        self._pre = np.linalg.inv(self.family.T_base_family)
        self._post = self._tool_inv @ np.linalg.inv(self.family.T_family_tip)
        self._why = (self._reach_message, self.family.params, self._pre, self._post, self._refined)  # for _why_none
        # Load (or, the first time on a machine, compile) the kernels now, not inside the first solve.
        T0 = np.zeros((4, 8))[:, ::2]  # a strided 4x4: the entry takes a target of any layout (numba's "A")
        T0[:] = robot.fk(np.zeros(robot.dof))
        cap = 8 * int(np.prod(1 + np.floor((robot.upper - robot.lower + 2 * TOL.limit) / _TWO_PI)))
        #: shapes of the single kernel's buffer (the target, then ``2 K + 1`` rows for K solutions) with limits
        #: False, True
        self._buffer = [(_R0 + 17, 6), (_R0 + 2 * min(cap, _BUFFER_SOLUTIONS) + 1, 6)]
        self._max_rows = _R0 + 2 * cap + 1
        self._entry = entry_point(self._single, (self._c, T0, 0.0, 0.0, True, False, _alloc(self._buffer[1])))
        #: the ``__dict__`` of a solved pose's IKResult (IKResult._unchecked's, in order): copied per pose
        self._template = IKResult._unchecked(None, *(IN_INFO,) * 5, True, "", self.name, 0.0, IN_INFO,
                                             _Packed(self._kind, self._refined)).__dict__
        key = (kind_key(robot), self.family.type)
        if key not in _CHECKED:  # check 9 once per robot kind (the family is detect's, per kind too)
            if len(_CHECKED) >= KIND_CACHE:
                _CHECKED.clear()
            t0 = time.perf_counter()
            self._check_round_trip()
            object.__setattr__(self.family, "check_time_s", self.family.check_time_s + time.perf_counter() - t0)
            _CHECKED.add(key)

    def _check_round_trip(self) -> None:
        """Check 9: on the random configurations of check 8, every pose's generating configuration
        is among the compiled inverse's valid branches (what check 8, on the forward model alone,
        cannot see: constants of the inverse derived wrongly).

        Raises:
            KinematicsError: a configuration is not found (the message gives how far the nearest is).
        """
        Q = _sample(self.robot)[1:]  # not q = 0: singular on many arms (a continuum of solutions there)
        d = np.full(len(Q), np.inf)
        F = _alloc(self._buffer[False])  # the raw branches: 8 at most
        for k, T in enumerate(self.robot.fk_batch(Q)):  # the single-pose kernel: a command of one pose
            K = self._entry(self._c, np.ascontiguousarray(T), 0.0, 0.0, False, False, F)  # compiles no batch kernel
            if K:  # the raw branches that reproduce T: K rows (kernels.post_single)
                S = F[_R0:_R0 + K]
                d[k] = np.abs(np.pi - np.mod(np.pi - (S - Q[k]), _TWO_PI)).max(-1).min()
        if not (d <= 1e-6).all():
            k = int(np.argmax(d))
            raise KinematicsError(
                f"{self.robot.name}: check 9 failed: the {self.family.kind.upper()} closed form does not return the "
                f"configuration {np.round(Q[k], 4).tolist()} its pose was made from (nearest valid branch "
                f"{d[k]:.3g} rad away)")

    def _constants(self, layout) -> NDArray[np.float64]:
        """The kernels' constant vector (``layout``: :data:`.kernels.COMMON` plus the family's fields)."""
        fam, robot = self.family, self.robot
        lo, hi = robot.lower, robot.upper
        tcp_end = fam.T_family_tip @ robot.tool
        tols = TOL.fields()
        if fam.refined:  # the snapped model may miss a pose the exact one reaches: refinement decides
            tols["tol_reach"] = TOL.reach_snapped
        return layout.pack(
            **chain_fields(robot), pre=np.linalg.inv(fam.T_base_family),
            post=np.linalg.inv(robot.tool) @ np.linalg.inv(fam.T_family_tip), tcp_end=tcp_end[:3, 3], lo=lo, hi=hi,
            maxrep=1 + np.floor((hi - lo + 2 * TOL.limit) / _TWO_PI), order=fam.order, refined=float(fam.refined),
            **{k: v for k, v in tols.items() if k != "tol_label_tie"}, **fam.type.kernel_fields(fam.params))

    # ------------------------------------------------------------------ single pose

    def solve(self, target: NDArray[np.float64], *, q_seed: NDArray[np.float64] | None = None,
              limits: bool = True) -> IKResult:
        """Every solution of one validated 4x4 TCP target.

        Args:
            target: the TCP pose in the base frame (validated by ``robot.ik``).
            q_seed: optional; supplies the joints that are free at a singularity (A1 with the
                wrist centre on the A1 axis; A4 at A5 = 0 on OPW arms, A6 on UR arms).
            limits: True: only in-limit solutions, every winding; False: the raw 8 branches.
        """
        t0 = _clock()
        if limits is not True and limits is not False:
            limits = check_flag(limits, "limits")
        if type(target) is _ndarray and target.shape == _SHAPE and target.dtype is _F64:
            single = self._entry  # the kernel's types: its compiled entry, without numba's dispatch
        else:
            single = self._single
        q1, qw = (0.0, 0.0) if q_seed is None else (float(q_seed[self._free_base]), float(q_seed[self._free_wrist]))
        f = _alloc(self._buffer[limits])
        K = single(self._c, target, q1, qw, limits, False, f)  # K solutions: f's first K rows (kernels.post_single)
        if K < 0:  # more than the buffer holds: -K rows asked for
            f = self._grow(-K, limits)
            K = single(self._c, target, q1, qw, limits, False, f)
        if not K:  # the reason is worded on first read of the message (most of an unreachable solve)
            return self._empty(f, t0)
        r = _new(IKResult)
        d = r.__dict__
        d.update(self._template)  # the fields of every solved pose, each deferred field IN_INFO
        d["solutions"], d["time_s"] = f[_R0:_R0 + K], _clock() - t0
        return r

    def solve_target(self, target: Any, limits: bool = True) -> IKResult:
        """:meth:`solve` without a seed of a target as the caller gave it (``robot.ik(T)``,
        :data:`~kr16kin.ik.result.VALIDATES_TARGET`): validated exactly as by :func:`kr16kin.poses.as_pose`,
        whose fast path (a float64 4x4 copied, checked and if need be projected by the compiled check)
        runs in the kernel's call itself (``validate``: one call from Python, which fills a buffer made
        here, the copy included, instead of a copy, three calls and an array handed back); a target that
        fails that check, or of another type or shape, goes through :func:`~kr16kin.poses.as_pose`
        (the same errors, the same projection).

        Raises:
            InputError: a malformed target (:func:`kr16kin.poses.as_pose`) or ``limits`` not a bool.
        """
        if type(target) is _ndarray and target.dtype is _F64 and target.shape == _SHAPE:
            T, check = target, True  # the entry's types (any layout): copied into the buffer and checked by the kernel
        else:
            T, check = _as_pose(target, "target"), False
        t0 = _clock()
        if limits is not True and limits is not False:
            if check:
                _as_pose(target, "target")  # a malformed target is refused first
            limits = check_flag(limits, "limits")
        f = _alloc(self._buffer[limits])
        K = self._entry(self._c, T, 0.0, 0.0, limits, check, f)  # as in solve
        if K < 0:
            f, K = self._again(target, K, limits, f)
        if not K:
            return self._empty(f, t0)
        r = _new(IKResult)
        d = r.__dict__
        d.update(self._template)
        d["solutions"], d["time_s"] = f[_R0:_R0 + K], _clock() - t0
        return r

    def _again(self, target: Any, K: int, limits: bool, f: NDArray[np.float64]) -> tuple[NDArray[np.float64], int]:
        """The single kernel's call again after it returned ``K < 0`` into the buffer ``f``: the target failed
        its check (:data:`~.kernels.INVALID_TARGET`: validated by :func:`~kr16kin.poses.as_pose`, which raises
        or returns the pose to solve) or the solutions need ``-K`` rows (the pose solved again is the one the
        call checked, and projected, in ``f``). Returns ``(buffer, K)``."""
        if K == INVALID_TARGET:
            f = _alloc(self._buffer[limits])
            K = self._entry(self._c, _as_pose(target, "target"), 0.0, 0.0, limits, False, f)
        if K < 0:
            T = f.reshape(-1)[:16].reshape(4, 4)
            f = self._grow(-K, limits)
            K = self._entry(self._c, T, 0.0, 0.0, limits, False, f)
        return f, K

    def _grow(self, rows: int, limits: bool) -> NDArray[np.float64]:
        """A buffer of ``rows`` rows for a pose the solver's buffer was too small for, which grows to hold a
        quarter more solutions (the next poses of the same arm have as many, give or take a few)."""
        if rows > self._buffer[limits][0]:
            self._buffer[limits] = (min(rows + rows // 4 | 1, self._max_rows), 6)
        return _alloc((rows, 6))

    def _empty(self, f: NDArray[np.float64], t0: float) -> IKResult:
        """The result of a pose with no solution left (``f``: the kernel's buffer), its message deferred
        (:class:`~kr16kin.ik.result.Deferred`: of a copy of the pose solved, which ``result.target`` may not
        stay), its target made on first read like a solved pose's."""
        return IKResult._unchecked(f[_R0:_R0], (), IN_INFO, IN_INFO, IN_INFO, IN_INFO, False,
                                   Deferred(partial(_why_none, self._why, f[:_R0].copy(), f)), self.name, _clock() - t0, IN_INFO,
                                   self._template["info"])

    # ------------------------------------------------------------------ batch

    def solve_batch(self, targets: NDArray[np.float64], *, limits: bool = True,
                    out: BatchIKResult | None = None) -> BatchIKResult:
        """All 8 branches of ``(N, 4, 4)`` validated TCP targets, in one compiled loop.

        Args:
            targets: TCP poses in the base frame (validated by ``robot.ik_batch``).
            limits: True: each branch moved to an in-limit representative where one exists;
                False: the raw branches wrapped to (-pi, pi].
            out: a previous result on as many targets, overwritten and returned (a loop over
                batches then writes into memory it already has, instead of fresh pages).

        Raises:
            InputError: ``out`` does not fit (:func:`batch_arrays`).
        """
        return self._solve_batch(targets, limits, out, TARGETS_VALID)  # type: ignore[return-value]

    def solve_targets(self, targets: Any, limits: bool = True) -> BatchIKResult:
        """:meth:`solve_batch` of targets as the caller gave them (``robot.ik_batch(T)``): validated exactly as
        by :func:`kr16kin.poses.as_poses`. A family whose kernel claims its rows checks a C-contiguous
        float64 ``(N, 4, 4)`` array as it solves it, each pose by the compiled check that ``as_poses`` makes
        of an array it takes as given (no call, pass over the poses or Python of its own); a batch with a
        pose that fails it (to be projected onto SO(3), or refused with ``as_poses``' message), and any
        other input, goes through ``as_poses``.

        Raises:
            InputError: malformed targets (:func:`kr16kin.poses.as_poses`) or ``limits`` not a bool.
        """
        if (self._claims and type(targets) is _ndarray and targets.dtype is _F64 and targets.ndim == 3
                and targets.shape[1:] == _SHAPE and targets.flags.c_contiguous):
            result = self._solve_batch(targets, limits, None, CHECK_TARGETS)
            if result is not None:
                return result
        return self._solve_batch(as_poses(targets, "targets", copy=False), limits, None, TARGETS_VALID)  # type: ignore[return-value]

    def _solve_batch(self, targets: NDArray[np.float64], limits: bool, out: BatchIKResult | None,
                     check: int) -> BatchIKResult | None:
        """:meth:`solve_batch`; ``check`` (:data:`~.claims.CHECK_TARGETS`: a family whose kernel claims its
        rows) has the kernel check each target, and then None means one failed."""
        if limits is not True and limits is not False:
            limits = check_flag(limits, "limits")
        N = len(targets)
        targets = np.ascontiguousarray(targets)
        if out is None and 0 < N <= KEEP_MAX:
            Q, valid, inl, sing, pos, ori = arrays = _fresh_arrays(self._kept, N)
        else:
            Q, valid, inl, sing, pos, ori = arrays = batch_arrays(out, N, 8, targets)
        args = (self._c, targets, limits, Q, valid, inl, sing, pos, ori)
        flags = targets.flags
        if out is None and flags.aligned and flags.writeable and targets.dtype is _F64:
            kernel = self._batch_entry or self._load_batch_entry(args)  # the types of the entry: no dispatch
        else:
            kernel = self._batch
        # large batches split over threads (nogil kernels; rows independent: bit-identical to serial)
        if self._claims:  # one kernel call a thread, the rows claimed in it
            claims = _zeros(self._claims, _I64)
            claims[3] = check
            run_claims(kernel, N, args, claims, min_rows=self.family.type.min_rows_per_thread,
                       judged=lambda: claims[3] != TARGET_FAILED)  # a pass given up is not judged
            if claims[3] == TARGET_FAILED:
                return None
        else:
            run_rows(kernel, N, args, _BATCH_ROWS, min_rows=self.family.type.min_rows_per_thread)
        return BatchIKResult._unchecked(arrays) if out is None else out

    _batch_entry: Callable[..., None] | None = None

    def _load_batch_entry(self, args: tuple[Any, ...]) -> Callable[..., None]:
        """The batch kernel's compiled entry (:func:`~kr16kin.jit.entry_point`) for ``args``' types (fresh
        output arrays, aligned writeable C-contiguous float64 targets): numba's type dispatch of its 9
        arguments costs 1.3 us a call, and a split batch makes one call a row range."""
        if self._claims:
            args = (*args, _zeros(self._claims, _I64), 0)  # zeros with no threads: claims no row of an empty batch
        self._batch_entry = entry_point(self._batch, tuple(a[:0] if i in _BATCH_ROWS else a for i, a in enumerate(args)))
        return self._batch_entry


#: Most poses of a batch whose arrays a solver keeps for its thread's next batch (:func:`_fresh_arrays`: at most
#: 280 kB a thread).
KEEP_MAX = 512
_refs = sys.getrefcount


class _Kept(threading.local):
    """A solver's arrays of its thread's last batch of at most :data:`KEEP_MAX` poses: ``(Q, masks, residuals)``."""

    blocks: tuple[NDArray, NDArray, NDArray] | None = None


def _fresh_arrays(kept: _Kept, n: int) -> tuple[NDArray, ...]:
    """:func:`batch_arrays`' six fresh arrays for ``n`` poses, in the memory of the thread's last batch when no
    reference to it is left (the result was dropped: only ``kept`` holds its blocks), else in new blocks then kept.

    After another library has freed many small objects, the first large ``malloc`` merges them (glibc's
    fastbins): 10-15 us, measured after EAIK's batched call of 200 poses, against 1 us of the whole
    200-pose call's Python otherwise. A dropped result's memory is every value overwritten by the kernel,
    as an ``np.empty`` array would be."""
    b = kept.blocks
    if b is None or b[0].shape[0] != n or _refs(b[0]) > 2 or _refs(b[1]) > 2 or _refs(b[2]) > 2:
        b = kept.blocks = (np.empty((n, 8, 6)), np.empty((3, n, 8), np.bool_), np.empty((2, n, 8)))
    masks, res = b[1], b[2]
    return b[0], masks[0], masks[1], masks[2], res[0], res[1]


#: The row-indexed arguments of the batch kernel (targets and the six outputs).
_BATCH_ROWS = (1, 3, 4, 5, 6, 7, 8)
