"""Compiled (numba) pieces shared by every closed-form family: windings, residuals, labels.

A family's kernels (:mod:`.opw_kernel`, :mod:`.ur_kernel`) compute its 8 raw branches of one
pose (``raw``), then end in the same steps here (:func:`single_pose` and :func:`batch_poses` run
them for a family given its ``raw``, a compiled function argument, and its refinement):

* :func:`post_single` (the single-pose call, ``robot.ik``): for a snapped family every raw
  branch refined by Newton steps on the exact chain (:func:`kr16kin.ik.refine.newton_row`;
  a branch that does not converge is dropped and counted); the first in-limit
  representative of each branch; its residuals by the robot's own forward kinematics (the
  chain of joint tables of :meth:`kr16kin.Robot.fk_batch`, not the family's parameters; all
  branches at once in SIMD lanes, :func:`kr16kin.ik.chain_kernels.residual_lanes`): a
  branch that does not reproduce the target within ``TOL.position``/``TOL.orientation`` is
  dropped and counted; every in-limit winding of the others, coincident solutions once; the
  labels by :func:`label_code`, the one rule :func:`kr16kin.ik.result.label_branches` also
  compiles down to.
* :func:`store_batch` (``robot.ik_batch``): the fixed 8 slots, one in-limit representative
  each; the family then measures each slot's residual (``residuals``) and
  :func:`finish_batch` sets ``valid`` = exists and reproduces the target.

Constants come in one float vector of layout :data:`COMMON` (extended by each family's
layout): the robot's chain and label geometry (:data:`kr16kin.ik.chain_kernels.LABELS`), the family frames, joint
limits, branch order, label geometry and every tolerance (:data:`kr16kin.tolerances.TOL`).
Trigonometry in the residual and refinement loops uses :func:`sincos` (fdlibm's kernel
polynomials, within 2.3e-16 of libm on |x| <= 10, three times faster).
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from ..chain_kernels import LABELS, LANE_WORK, atan2, atan2_lanes, label_code, residual, residual_lanes, sincos, wrap
from ..refine import newton_row
from .subproblems_cs import stack_scratch
from ...poses import _pose_ok as pose_ok  # the single-pose entries' target check
from ...tolerances import TOL

__all__ = ["COMMON", "INVALID_TARGET", "SINGLE_HEAD", "SINGLE_ROW0", "take_target", "atan2", "atan2_lanes", "batch_poses", "batch_scratch", "chain_residuals", "chain_residuals_into", "CHAIN_WORK", "family_frame", "finish_batch",
           "label_code", "mat4", "post_single", "post_into", "POST_WORK", "refine_branches", "refine_needed", "refine_raw", "residual", "sincos", "single_pose", "store_batch",
           "wrap"]

_TWO_PI = 2.0 * math.pi

#: The constants every closed-form kernel reads (families append theirs: ``COMMON.extend``).
#: ``pre``/``post``: family end frame = ``pre @ TCP @ post``; ``lo``/``hi`` joint limits;
#: ``maxrep`` most windings of each joint in its range; ``order`` raw branch of each slot;
#: ``forward``/``phi`` the label geometry (:class:`kr16kin.ik.label_geometry._BranchGeometry`);
#: ``refined`` 1.0 for a snapped family (refine every branch); ``tol_*`` the tolerances.
COMMON = LABELS.extend("closed_form", pre=(4, 4), post=(4, 4), tcp_end=3, lo=6, hi=6, maxrep=6, order=8,
                       refined=(), **{k: () for k in TOL.fields() if k != "tol_label_tie"})
_C = COMMON.at
_ORDER = _C.order.start  # c[_ORDER + i]: slot i's raw branch (a scalar read, no array view in the loops)
_PRE, _POST = _C.pre.start, _C.post.start

#: Length of the head of :func:`post_single`'s float output (after the solutions): geometric branches
#: found, branches dropped (not converged or not reproducing the target), the worst residuals [m, rad] among those.
SINGLE_HEAD = 4

#: What a single-pose entry returns when asked to ``validate`` a target that fails the compiled pose
#: check (:func:`kr16kin.poses._pose_ok`, which projected a nearly orthonormal rotation in place): the
#: caller validates it by :func:`kr16kin.poses.as_pose` (which raises, or accepts it) and calls again.
INVALID_TARGET = -1

#: Solutions of :func:`post_single` whose branch slots its fixed int scratch holds (more: allocated).
_SLOTS = 64

#: Row of a single-pose entry's output buffer (``(rows, 6)``) where :func:`post_single`'s output starts:
#: rows 0-2 hold the copy of the target it solved (its first 16 floats, :func:`take_target`).
SINGLE_ROW0 = 3


@njit(cache=True, inline="always", error_model="numpy")
def take_target(target, out, validate):
    """``(T, ok)``: ``T`` the copy of the 4x4 ``target`` in the first 16 floats of ``out`` (rows 0-2,
    the pose a single-pose entry solves and the result holds); ``ok`` False when ``validate`` and ``T``
    fails the compiled pose check (:func:`kr16kin.poses._pose_ok`, which projects a nearly orthonormal
    rotation in place)."""
    T = out[0:SINGLE_ROW0].reshape(6 * SINGLE_ROW0)[0:16].reshape(4, 4)
    for r in range(4):
        for k in range(4):
            T[r, k] = target[r, k]
    return T, not validate or pose_ok(T, True)


@njit(cache=True, inline="always", error_model="numpy")
def _lowest(x, floor):
    """The representative ``x + 2 pi k`` nearest above ``floor``."""
    if x < floor:
        x += _TWO_PI * math.ceil((floor - x) / _TWO_PI)
    while x < floor:
        x += _TWO_PI
    while x - _TWO_PI >= floor:
        x -= _TWO_PI
    return x


@njit(cache=True, inline="always", error_model="numpy")
def mat4(A, B, out):
    """``out`` := ``A @ B`` for rigid transforms (4x4, last rows ``[0, 0, 0, 1]``): the top three
    rows multiplied out, the last row set."""
    for r in range(3):
        for k in range(3):
            out[r, k] = A[r, 0] * B[0, k] + A[r, 1] * B[1, k] + A[r, 2] * B[2, k]
        out[r, 3] = A[r, 0] * B[0, 3] + A[r, 1] * B[1, 3] + A[r, 2] * B[2, 3] + A[r, 3]
    out[3, 0] = out[3, 1] = out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True, error_model="numpy")
def family_frame(c, target, Tf, tmp):
    """``Tf`` := the family end-frame pose ``pre @ target @ post`` of the TCP pose ``target`` (``pre`` and
    ``post`` read from ``c`` at constant offsets: a reshape view of ``c`` costs about 30 ns)."""
    a, b = _PRE, _POST
    for r in range(3):  # tmp := pre @ target (mat4's arithmetic, term for term)
        for k in range(3):
            tmp[r, k] = c[a + 4 * r] * target[0, k] + c[a + 4 * r + 1] * target[1, k] + c[a + 4 * r + 2] * target[2, k]
        tmp[r, 3] = (c[a + 4 * r] * target[0, 3] + c[a + 4 * r + 1] * target[1, 3] + c[a + 4 * r + 2] * target[2, 3]
                     + c[a + 4 * r + 3])
    for r in range(3):  # Tf := tmp @ post
        for k in range(3):
            Tf[r, k] = tmp[r, 0] * c[b + k] + tmp[r, 1] * c[b + 4 + k] + tmp[r, 2] * c[b + 8 + k]
        Tf[r, 3] = tmp[r, 0] * c[b + 3] + tmp[r, 1] * c[b + 7] + tmp[r, 2] * c[b + 11] + tmp[r, 3]
    Tf[3, 0] = Tf[3, 1] = Tf[3, 2] = tmp[3, 0] = tmp[3, 1] = tmp[3, 2] = 0.0
    Tf[3, 3] = tmp[3, 3] = 1.0


@njit(cache=True, error_model="numpy")
def refine_raw(c, target, R, v):
    """Snapped families: Newton-refine each existing raw branch ``R[i]`` on the exact chain, in
    place, wrapped to (-pi, pi]; ``v[i]`` := False where it did not converge. Returns the
    number dropped and the worst residuals of those ``(n, pos, ori)``."""
    res = np.empty(3)
    n_bad, bad_pos, bad_ori = 0, 0.0, 0.0
    for i in range(8):
        if not v[i]:
            continue
        if newton_row(c, target, R[i], c[_C.tol_refine], int(c[_C.tol_refine_iterations]), res):
            for j in range(6):
                R[i, j] = wrap(R[i, j])
        else:
            v[i] = False
            n_bad += 1
            bad_pos, bad_ori = max(bad_pos, res[0]), max(bad_ori, res[1])
    return n_bad, bad_pos, bad_ori


@njit(cache=True, inline="always", error_model="numpy")
def post_single(c, target, R, v, sg, limits, n_bad, bad_pos, bad_ori, out):
    """Every solution of one TCP ``target`` from raw branches ``R`` (8, 6) (``v`` exists,
    ``sg`` singular; ``n_bad`` branches already dropped by refinement, with their worst
    residuals): see the module docstring. Writes the ``K`` solutions and their fields into the
    ``2 K + 1`` rows ``F`` of ``out`` from row :data:`SINGLE_ROW0` (``out``: ``(rows, 6)``, C-contiguous,
    the caller's array, so that no array is handed back to Python, which costs the call half a
    microsecond) and returns ``K``, or minus the rows needed (``-(SINGLE_ROW0 + 2 K + 1)``, nothing
    written) when ``out`` has fewer. The solutions are the first ``K`` rows of ``F``
    (``out[SINGLE_ROW0:SINGLE_ROW0 + K]``, a view); flat (``f = F.ravel()``, ``12 K + 6`` floats)::

        f = [Q (K*6), n_geo, n_bad, bad_pos, bad_ori, pos (K), ori (K), slot (K), code (K), flags (ceil(K/4)), unused]

    ``slot`` and ``code`` (``64 * status + turn``) are int64 (``f.view(np.int64)``); ``flags`` holds
    ``2 K`` bools (``f.view(np.bool_)`` from byte ``8 (10 K + 4)``): within_limits (K), singular (K).
    """
    return post_into(c, target, R, v, sg, limits, n_bad, bad_pos, bad_ori, out, np.empty(POST_WORK))


#: Size of :func:`post_into`'s work array (floats; its int scratch is a view of its tail).
POST_WORK = 100 + LANE_WORK + 36 + _SLOTS


@njit(cache=True, error_model="numpy")
def post_into(c, target, R, v, sg, limits, n_bad, bad_pos, bad_ori, out, work):
    """:func:`post_single` in the work array ``work`` (:data:`POST_WORK` floats, the caller's: no allocation)."""
    lo, hi = c[_C.lo], c[_C.hi]
    lim_tol, flag_tol, dup_tol = c[_C.tol_limit], c[_C.tol_limit_flag], c[_C.tol_duplicate]
    pos_tol, ori_tol = c[_C.tol_position], c[_C.tol_orientation]
    dedup_all = c[_C.refined] != 0.0  # refined branches may meet without a singular flag
    wf = work[0:100 + LANE_WORK]
    wi = work[100 + LANE_WORK:POST_WORK].view(np.int64)
    base = wf[0:6].reshape(1, 6)
    cand = wf[6:12]
    Qfk = wf[12:60].reshape(8, 6)  # first in-limit representative of each branch, for the residual FK
    lanes = wf[60:60 + LANE_WORK]
    w1 = wf[60 + LANE_WORK:84 + LANE_WORK].reshape(8, 3)
    res = wf[84 + LANE_WORK:100 + LANE_WORK].reshape(8, 2)
    nrep = wi[0:6]
    idx = wi[6:12]
    row = wi[12:20]  # FK row of each slot, -1: none
    nreps = wi[20:36].reshape(8, 2)  # per FK row: its slot, its number of windings
    n_geo = 0
    n_fk = 0
    for i in range(8):  # 1. the first in-limit representative of each existing branch
        row[i] = -1
        o = int(c[_ORDER + i])
        if not v[o]:
            continue
        n_geo += 1
        total = 1
        for j in range(6):
            x = R[o, j]
            if limits:
                x = _lowest(x, lo[j] - lim_tol)
                nrep[j] = 1 + int(math.floor((hi[j] + lim_tol - x) / _TWO_PI)) if x <= hi[j] + lim_tol else 0
                Qfk[n_fk, j] = min(hi[j], max(lo[j], x))
            else:
                nrep[j] = 1
                Qfk[n_fk, j] = x
            total *= nrep[j]
        if total > 0:
            row[i] = n_fk
            nreps[n_fk, 0], nreps[n_fk, 1] = i, total
            n_fk += 1
    cap = 0  # most solutions: every winding of every branch
    for r in range(n_fk):
        cap += nreps[r, 1]
    if SINGLE_ROW0 + 2 * cap + 1 <= out.shape[0]:  # built in place: the solutions are out's rows from SINGLE_ROW0
        Q = out[SINGLE_ROW0:SINGLE_ROW0 + cap]
    else:
        Q = np.empty((cap, 6))
    slot = wi[36:36 + cap] if cap <= _SLOTS else np.empty(cap, np.int64)
    residual_lanes(c, target, Qfk, n_fk, res, w1, True, lanes)  # 2. residuals by the robot's chain
    K = 0
    for r in range(n_fk):
        i = nreps[r, 0]
        if not (res[r, 0] <= pos_tol and res[r, 1] <= ori_tol):  # does not reproduce the target: dropped
            n_bad += 1
            bad_pos, bad_ori = max(bad_pos, res[r, 0]), max(bad_ori, res[r, 1])
            row[i] = -1
            continue
        o = int(c[_ORDER + i])
        for j in range(6):  # 3. every winding (odometer over the joints), coincident solutions once
            base[0, j] = Qfk[r, j]
            idx[j] = 0
            if limits:
                x = _lowest(R[o, j], lo[j] - lim_tol)
                nrep[j] = 1 + int(math.floor((hi[j] + lim_tol - x) / _TWO_PI))
                base[0, j] = x
            else:
                nrep[j] = 1
        for _ in range(nreps[r, 1]):
            for j in range(6):
                x = base[0, j] + _TWO_PI * idx[j]
                cand[j] = min(hi[j], max(lo[j], x)) if limits else x
            dup = False
            if sg[o] or dedup_all:
                for kk in range(K):
                    if slot[kk] == i or not (sg[int(c[_ORDER + slot[kk]])] or dedup_all):
                        continue  # windings of one branch differ by 2 pi; only singular branches meet
                    dmax = 0.0
                    for j in range(6):
                        d = cand[j] - Q[kk, j]
                        if not limits:
                            d = d - _TWO_PI * round(d / _TWO_PI)
                        dmax = max(dmax, abs(d))
                        if dmax >= dup_tol:
                            break
                    if dmax < dup_tol:
                        dup = True
                        break
            if not dup:
                for j in range(6):
                    Q[K, j] = cand[j]
                slot[K] = i
                K += 1
            for j in range(5, -1, -1):  # next winding
                idx[j] += 1
                if idx[j] < nrep[j]:
                    break
                idx[j] = 0
    if SINGLE_ROW0 + 2 * K + 1 > out.shape[0]:
        return -(SINGLE_ROW0 + 2 * K + 1)
    F = out[SINGLE_ROW0:SINGLE_ROW0 + 2 * K + 1]
    f = F.reshape(12 * K + 6)
    fi = f.view(np.int64)
    h = 6 * K + SINGLE_HEAD  # the per-solution fields after Q and the head
    b = f.view(np.bool_)[8 * (h + 4 * K):8 * (h + 4 * K) + 2 * K]
    fw = c[_C.forward]
    phi, tie = c[_C.phi], c[_C.tol_label_tie]
    for kk in range(K):
        i = slot[kk]
        r = row[i]
        q = Q[kk]
        inside = True
        for j in range(6):
            F[kk, j] = q[j]
            if q[j] < lo[j] - flag_tol or q[j] > hi[j] + flag_tol:
                inside = False
        f[h + kk] = res[r, 0]
        f[h + K + kk] = res[r, 1]
        fi[h + 2 * K + kk] = i
        fi[h + 3 * K + kk] = label_code(q, w1[r, 0], w1[r, 1], w1[r, 2], fw[0], fw[1], fw[2], phi, tie)
        b[kk] = inside
        b[K + kk] = sg[int(c[_ORDER + i])]
    f[6 * K], f[6 * K + 1], f[6 * K + 2], f[6 * K + 3] = n_geo, n_bad, bad_pos, bad_ori
    return K


@njit(cache=True, inline="always", error_model="numpy")
def store_batch(c, n, R, v, sg, limits, Q, inl, sing, clipped):
    """Slot ``i`` of pose ``n`` := raw branch ``order[i]`` of ``R`` (8, 6), with ``limits`` its lowest
    in-limit representative where one exists (clipped onto a limit it is within ``TOL.limit``
    of); NaN where it does not exist. ``inl``: it lies in the limits; ``sing``: flagged;
    ``clipped[i]`` (8,): a joint value was clipped (otherwise every value is the raw one plus
    whole turns)."""
    lo, hi, lim_tol = c[_C.lo], c[_C.hi], c[_C.tol_limit]
    for i in range(8):
        o = int(c[_ORDER + i]) & 7  # a branch 0..7: the mask tells the compiler it is non-negative (no wraparound select)
        sing[n, i] = sg[o]
        clipped[i] = False
        if not v[o]:
            inl[n, i] = False
            for j in range(6):
                Q[n, i, j] = np.nan
            continue
        ok = True
        for j in range(6):
            x = R[o, j]
            if limits and not (lo[j] - lim_tol <= x <= hi[j] + lim_tol):
                x = _lowest(x, lo[j] - lim_tol)
            if x > hi[j] + lim_tol or x < lo[j] - lim_tol:
                ok = False
            Q[n, i, j] = x
        inl[n, i] = ok
        if ok and limits:
            for j in range(6):
                x = Q[n, i, j]
                if x > hi[j] or x < lo[j]:
                    Q[n, i, j] = hi[j] if x > hi[j] else lo[j]
                    clipped[i] = True


@njit(cache=True, inline="always", error_model="numpy")
def finish_batch(c, n, res, Q, valid, inl, pos, ori):
    """``valid[n, i]`` := slot ``i`` exists and its residuals ``res[i]`` (m, rad) are within
    tolerance; a slot that exists but is not valid is set to NaN (never returned as a solution)."""
    for i in range(8):
        pos[n, i], ori[n, i] = res[i, 0], res[i, 1]
        exists = Q[n, i, 0] == Q[n, i, 0]
        ok = exists and res[i, 0] <= c[_C.tol_position] and res[i, 1] <= c[_C.tol_orientation]
        valid[n, i] = ok
        if exists and not ok:  # a missing slot is NaN already (store_batch)
            inl[n, i] = False
            for j in range(6):
                Q[n, i, j] = np.nan


@njit(cache=True, error_model="numpy")
def chain_residuals(c, target, Qn, res):
    """``res[i]`` := residuals of slot ``i`` of ``Qn`` (8, 6) by the robot's chain (NaN rows: NaN)."""
    chain_residuals_into(c, target, Qn, res, np.empty(CHAIN_WORK))


#: Size of :func:`chain_residuals_into`'s work array.
CHAIN_WORK = LANE_WORK


@njit(cache=True, inline="always", error_model="numpy")
def chain_residuals_into(c, target, Qn, res, work):
    """:func:`chain_residuals` in the work array ``work`` (:data:`CHAIN_WORK`,): a pose loop allocates it once
    (:func:`kr16kin.ik.chain_kernels.residual_lanes`, the existing slots in SIMD lanes)."""
    residual_lanes(c, target, Qn, 8, res, res, False, work)


@njit(cache=True, inline="always", error_model="numpy")
def single_pose(raw, check, c, target, free_a, free_b, limits, validate, out):
    """A family's single-pose entry: every solution of one TCP ``target`` (4x4, copied into ``out`` first:
    :func:`take_target`) into ``out``, the returns of :func:`post_single`; with ``validate``,
    :data:`INVALID_TARGET` when the copy fails the compiled pose check. ``raw(c, T, free_a, free_b, R, v, sg)``: the family's 8 raw branches of
    the family end-frame pose ``T`` (``free_a``, ``free_b``: its free joint values on a
    singularity); ``check``: whether its closed form checks the branches' chain residuals
    (:func:`refine_branches`). Inlined into the family's compiled entry, whose own disk cache
    then covers it (a compiled function taking a function argument is never served from numba's
    disk cache: its key holds the function's per-process identity)."""
    T0, ok = take_target(target, out, validate)
    if not ok:
        return INVALID_TARGET
    w = np.empty(98 + POST_WORK)  # one allocation: frames, branches, residuals, masks, post_into's work
    T = w[0:16].reshape(4, 4)  # the family end frame
    tmp = w[16:32].reshape(4, 4)
    R = w[32:80].reshape(8, 6)
    flags = w[80:82].view(np.bool_)
    v, sg = flags[0:8], flags[8:16]
    post = w[98:98 + POST_WORK]  # also the refinement check's lanes (it is done before post_into starts)
    family_frame(c, T0, T, tmp)
    raw(c, T, free_a, free_b, R, v, sg)
    n_bad, bad_pos, bad_ori = refine_branches(c, T0, R, v, check, w[82:98].reshape(8, 2), post)
    return post_into(c, T0, R, v, sg, limits, n_bad, bad_pos, bad_ori, out, post)


@njit(cache=True, inline="always", error_model="numpy")
def batch_scratch():
    """Work arrays of a batched entry's pose loop: two 4x4 frames, the raw branches ``R`` (8, 6),
    the residuals (8, 2), and the (8,) masks exists, singular and clipped, on the stack of the kernel this is
    inlined into (no heap allocation; only inlined, so that they live as long as that kernel's call)."""
    w = stack_scratch(99)
    flags = w[96:99].view(np.bool_)
    return (w[0:16].reshape(4, 4), w[16:32].reshape(4, 4), w[32:80].reshape(8, 6), w[80:96].reshape(8, 2),
            flags[0:8], flags[8:16], flags[16:24])


#: Floats of :func:`batch_poses`' scratch besides :func:`batch_scratch` (on the stack too: no heap allocation a claim).
_BATCH_WORK = 16 + CHAIN_WORK


@njit(cache=True, inline="always", error_model="numpy")
def batch_poses(raw, check, c, targets, limits, Q, valid, inl, sing, pos, ori):
    """A family's batched entry: all 8 slots of each of ``targets`` (N, 4, 4) into ``Q`` (N, 8, 6),
    the masks and residuals (N, 8) (:func:`store_batch`, :func:`chain_residuals`,
    :func:`finish_batch`); ``raw`` and ``check`` as for :func:`single_pose`. Where ``check``
    measured every raw branch by the robot's chain (:func:`refine_needed`) and no slot was
    clipped onto a limit, each slot takes its branch's residuals: its joint values are the
    measured ones up to whole turns (the chain's sines and cosines of ``q`` and ``q + 2 pi k``
    agree to rounding), so one chain FK a pose serves both the refinement and the check."""
    T, tmp, R, res, v, sg, clipped = batch_scratch()
    w = stack_scratch(_BATCH_WORK)  # the raw branches' residuals, the chain's lanes
    raw_res, work = w[0:16].reshape(8, 2), w[16:_BATCH_WORK]
    measured = check and c[_C.refined] == 0.0  # refine_needed measures every raw branch
    for n in range(targets.shape[0]):
        family_frame(c, targets[n], T, tmp)
        raw(c, T, 0.0, 0.0, R, v, sg)
        refine_branches(c, targets[n], R, v, check, raw_res, work)
        store_batch(c, n, R, v, sg, limits, Q, inl, sing, clipped)
        if measured and not clipped.any():  # the stored slots are the measured branches up to whole turns
            for i in range(8):
                o = int(c[_ORDER + i]) & 7
                res[i, 0], res[i, 1] = raw_res[o, 0], raw_res[o, 1]
        else:
            chain_residuals_into(c, targets[n], Q[n], res, work)
        finish_batch(c, n, res, Q, valid, inl, pos, ori)


@njit(cache=True, error_model="numpy")
def refine_needed(c, target, R, v, res, work):
    """Newton-refine (:func:`kr16kin.ik.refine.newton_row`) only the existing raw branches
    whose residuals by the robot's chain exceed ``TOL.refine``, wrapped to (-pi, pi]; a branch
    that does not converge is dropped (``v[i]`` False, NaN). ``res`` (8, 2) := the chain
    residuals of the branches as returned (NaN: missing; refined branches measured again after
    their refinement); ``work``: :data:`CHAIN_WORK` floats. Returns the number dropped and the worst
    residuals of those ``(n, pos, ori)``."""
    chain_residuals_into(c, target, R, res, work)
    tol = c[_C.tol_refine]
    n_ref = 0
    for i in range(8):
        n_ref += v[i] and not (res[i, 0] <= tol and res[i, 1] <= tol)
    if n_ref == 0:
        return 0, 0.0, 0.0
    need = np.empty(8, np.bool_)  # rare (an ill-conditioned root)
    for i in range(8):
        need[i] = v[i] and not (res[i, 0] <= tol and res[i, 1] <= tol)
    out = refine_raw(c, target, R, need)
    for i in range(8):
        if v[i] and not (res[i, 0] <= tol and res[i, 1] <= tol) and not need[i]:  # did not converge
            v[i] = False
            for j in range(6):
                R[i, j] = np.nan
    chain_residuals_into(c, target, R, res, work)  # the refined branches measured by the chain too
    return out


@njit(cache=True, inline="always", error_model="numpy")
def refine_branches(c, target, R, v, check, res, work):
    """A family's refinement of its raw branches ``R`` (8, 6): every existing one on a snapped
    model (:func:`refine_raw`); otherwise, where the family's closed form can lose accuracy
    (``check``: a quartic), those whose chain residual exceeds ``TOL.refine``
    (:func:`refine_needed`, which leaves every branch's chain residuals in ``res`` (8, 2); ``work``:
    :data:`CHAIN_WORK` floats); else none. Returns :func:`refine_raw`'s ``(n, pos, ori)``."""
    if c[_C.refined] != 0.0:
        return refine_raw(c, target, R, v)
    if check:
        return refine_needed(c, target, R, v, res, work)
    return 0, 0.0, 0.0
