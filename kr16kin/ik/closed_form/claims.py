"""Rows of a batch claimed by the threads inside one compiled call (:func:`kr16kin.parallel.run_claims`).

Each thread calls the batch kernel once; :func:`claimed_poses` takes row ranges from a shared int64 array by
atomic compare-and-swap (:func:`claim_rows`, guided: ``1 / (2 threads)`` of the rows left, at least
:data:`SMALLEST_CLAIM`) and solves them by :func:`.kernels.batch_poses`, so that each row is solved once, by one
thread, by the same machine code as a serial call (bit-identical results), with no Python call per range.
A family's ``batch`` kernel that calls it declares its claims array's length as ``CLAIMS`` (the solver looks it up).
"""

from __future__ import annotations

from numba.core import cgutils
from numba.core import types as nbt
from numba.extending import intrinsic

from ...jit import njit
from ...poses import _pose_ok as pose_ok  # the check as_poses makes of targets it takes as given
from . import kernels as K

__all__ = ["CHECK_TARGETS", "CLAIMS", "SMALLEST_CLAIM", "TARGETS_VALID", "TARGET_FAILED", "claim_rows", "claimed_poses", "fetch_add"]


def _item_pointer(context, builder, sig, args):
    """The address of ``args[0][args[1]]`` (a 1-d int64 array, an integer index)."""
    aryty = sig.args[0]
    ary = context.make_array(aryty)(context, builder, args[0])
    i = context.cast(builder, args[1], sig.args[1], nbt.intp)
    return cgutils.get_item_pointer(context, builder, aryty, ary, [i], wraparound=False)


def _int64_cell(arr, idx) -> bool:
    return isinstance(arr, nbt.Array) and arr.ndim == 1 and arr.dtype == nbt.int64 and isinstance(idx, nbt.Integer)


@intrinsic
def fetch_add(typingctx, arr, idx, val):
    """``arr[idx] += val`` atomically (sequentially consistent: a full fence on x86); returns the old value
    (``val = 0``: an atomic read)."""
    if not _int64_cell(arr, idx):
        return None
    sig = nbt.int64(arr, idx, nbt.int64)

    def codegen(context, builder, sig, args):
        return builder.atomic_rmw("add", _item_pointer(context, builder, sig, args), args[2], "seq_cst")
    return sig, codegen


@intrinsic
def _compare_swap(typingctx, arr, idx, expected, new):
    """``arr[idx] := new`` if it holds ``expected``, atomically; returns the value it held."""
    if not _int64_cell(arr, idx):
        return None
    sig = nbt.int64(arr, idx, nbt.int64, nbt.int64)

    def codegen(context, builder, sig, args):
        pair = builder.cmpxchg(_item_pointer(context, builder, sig, args), args[2], args[3], "seq_cst", "seq_cst")
        return builder.extract_value(pair, 0)
    return sig, codegen


#: Length of a batch's claims array (:func:`claimed_poses`, :func:`kr16kin.parallel.run_claims`): ``[next row, threads
#: inside the kernel, threads of the batch, targets check]``.
CLAIMS = 4
#: ``claims[3]``: the targets were validated by the caller; each claimed target is to be checked as
#: :func:`kr16kin.poses.as_poses` checks one it takes as given (:func:`kr16kin.poses._pose_ok` without projection);
#: a target failed that check (set by any thread: the caller validates them with numpy and solves again).
TARGETS_VALID, CHECK_TARGETS, TARGET_FAILED = 0, 1, 2
#: Fewest rows a claim takes (about 10 us of a subproblem family's IK: the claim, two atomic operations, and the
#: pose loop's scratch arrays cost about 0.2 us).
SMALLEST_CLAIM = 4


@njit(cache=True, inline="always", error_model="numpy")
def claim_rows(claims, n_rows, smallest):
    """The next rows ``[a, b)`` of a batch shared by ``claims[2]`` threads, claimed atomically: ``1 / (2 threads)``
    of the rows left, at least ``smallest`` (guided self-scheduling); ``a == b == n_rows`` when none is left."""
    share = 2 * max(1, claims[2])
    while True:
        a = fetch_add(claims, 0, 0)
        if a >= n_rows:
            return n_rows, n_rows
        b = min(n_rows, a + max(smallest, (n_rows - a) // share))
        if _compare_swap(claims, 0, a, b) == a:
            return a, b


@njit(cache=True, inline="always", error_model="numpy")
def claimed_poses(raw, check, c, targets, limits, Q, valid, inl, sing, pos, ori, claims, spins):
    """:func:`.kernels.batch_poses` of ``raw`` over the rows of ``targets`` this thread claims from ``claims``
    (:data:`CLAIMS` int64, ``[0, 0, threads, check]`` fresh, shared by every thread of the batch; ``check``
    :data:`CHECK_TARGETS`: each claimed target is checked first, and one that fails sets it to
    :data:`TARGET_FAILED`, after which the threads claim the rows left without solving them); then, with
    ``spins > 0``, waits up to that many reads for the other threads to leave. Returns the rows this thread solved, minus one minus that count when the others had not all left."""
    N = targets.shape[0]
    fetch_add(claims, 1, 1)
    done = 0
    while True:
        a, b = claim_rows(claims, N, SMALLEST_CLAIM)
        if a >= b:
            break
        if claims[3] != TARGETS_VALID:
            for n in range(a, b):
                if not pose_ok(targets[n], False):
                    claims[3] = TARGET_FAILED  # any thread may store it: the same value
            if claims[3] == TARGET_FAILED:  # the batch is solved again after as_poses: the rows are only claimed
                done += b - a
                continue
        K.batch_poses(raw, check, c, targets[a:b], limits, Q[a:b], valid[a:b], inl[a:b], sing[a:b], pos[a:b],
                      ori[a:b])
        done += b - a
    fetch_add(claims, 1, -1)
    for _ in range(spins):
        if fetch_add(claims, 1, 0) == 0:
            return done
    return done if spins <= 0 else -1 - done
