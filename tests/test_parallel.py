"""Threads for the batch kernels (kr16kin.parallel): parallel results equal serial ones bit for bit.

The oracle is the serial call itself (1 thread, the rows in one kernel call): every array
of the parallel call must have the same bytes, NaN payloads included. Thread counts that
do not divide the batch (3, 5) exercise uneven row ranges; the row split is checked to
cover every row exactly once, and the kernels to have run on more than one thread.
"""

from __future__ import annotations

import os
import threading
import time

import numpy as np
import pytest

import kr16kin
from kr16kin.errors import InputError
from kr16kin.parallel import (MIN_ROWS_PER_THREAD, RANGE_FRACTION, _ranges, get_num_threads, map_unordered,
                              run_rows, set_num_threads)

N = 6 * MIN_ROWS_PER_THREAD + 123  # enough rows for 5 threads, not a multiple of any count used


@pytest.fixture()
def threads():
    yield set_num_threads
    set_num_threads(None)


def _bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a).tobytes()


def _targets(robot, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.lower, robot.upper, (N, 6))
    q[:500, 4] = 0.0  # wrist singular
    q[500:1000, 2] = -1.5707963267948966 + 0.05235987755982988  # near the elbow singularity
    T = robot.fk_batch(q)
    T[1000:1200, :3, 3] *= 5.0  # out of reach: NaN branches
    return T


def test_ik_batch_parallel_equals_serial_bit_for_bit(kr16, threads):
    T = _targets(kr16, 1)
    threads(1)
    ref = kr16.ik_batch(T)
    ref_raw = kr16.ik_batch(T, limits=False)
    assert np.isnan(ref.solutions).any() and ref.within_limits.any() and not ref.within_limits.all()
    for n in (2, 3, 5):
        threads(n)
        got = kr16.ik_batch(T)
        for name in ("solutions", "valid", "within_limits", "singular"):
            assert _bits(getattr(got, name)) == _bits(getattr(ref, name)), (n, name)
        assert _bits(kr16.ik_batch(T, limits=False).solutions) == _bits(ref_raw.solutions), n


def test_ur_family_batch_parallel_equals_serial(threads, tmp_path):
    from arms import load_arm

    robot = load_arm("ur5", tmp_path)
    T = _targets(robot, 2)
    threads(1)
    ref = robot.ik_batch(T)
    threads(3)
    got = robot.ik_batch(T)
    for name in ("solutions", "valid", "within_limits"):
        assert _bits(getattr(got, name)) == _bits(getattr(ref, name)), name


def test_fk_batch_parallel_equals_serial_bit_for_bit(kr16, threads):
    q = np.random.default_rng(3).uniform(kr16.lower, kr16.upper, (N, 6))
    threads(1)
    ref = kr16.fk_batch(q)
    for n in (2, 3, 5):
        threads(n)
        assert _bits(kr16.fk_batch(q)) == _bits(ref), n


def test_run_rows_splits_every_row_once_on_several_threads(threads):
    seen = np.zeros(N, int)
    names: set[str] = set()
    together = threading.Barrier(4, timeout=30)  # passes only if the 4 threads each run a range at the same time

    def kernel(rows, out):
        me = threading.current_thread().name
        out[:] += 1
        seen[rows[0]:rows[-1] + 1] += 1
        if me not in names:
            names.add(me)
            together.wait()

    out = np.zeros(N, int)
    run_rows(kernel, N, (np.arange(N), out), (0, 1), threads=4)
    assert (out == 1).all() and (seen == 1).all() and len(names) == 4
    for n_rows, n, smallest in ((10, 3, 1), (N, 5, 512), (7, 7, 2), (200, 2, 8)):
        b = _ranges(n_rows, n, smallest)
        assert b[0][0] == 0 and b[-1][1] == n_rows and all(x[1] == y[0] for x, y in zip(b, b[1:]))
        sizes = [s - a for a, s in b]
        assert sizes == sorted(sizes, reverse=True) and min(sizes[:-1] or [smallest]) >= smallest
        assert sizes[0] == max(smallest, -(-n_rows // (2 * n)))
    # small batches stay on the calling thread
    names.clear()
    together = threading.Barrier(1)
    run_rows(kernel, 100, (np.arange(100), np.zeros(100, int)), (0, 1), threads=4)
    assert names == {threading.current_thread().name}


def test_run_rows_hands_the_ranges_of_a_slow_thread_to_the_others():
    """A thread held up on its first range (as by another process on its core) leaves the other
    ranges to the free thread: the batch does not wait for a fixed share of the slow one.

    The slow thread is whichever takes the first range: on a loaded machine the pool's thread may
    start before the calling one does."""
    n_rows = 8 * MIN_ROWS_PER_THREAD
    taken: dict[str, int] = {}
    slow: list[str] = []
    lock = threading.Lock()
    out = np.zeros(n_rows, int)

    def kernel(rows, out):
        name = threading.current_thread().name
        with lock:
            taken[name] = taken.get(name, 0) + 1
            first = not slow
            if first:
                slow.append(name)
        out[:] += 1
        if first:
            time.sleep(1.0)

    run_rows(kernel, n_rows, (np.arange(n_rows), out), (0, 1), threads=2)
    assert (out == 1).all()
    ranges = _ranges(n_rows, 2, MIN_ROWS_PER_THREAD // RANGE_FRACTION)
    assert len(taken) == 2 and taken[slow[0]] == 1 and sum(taken.values()) == len(ranges) > 2


_CPU: dict[int, float] = {}  # the CPU time of each thread as the kernels of _two_thread_kernel count it


def _two_thread_kernel(per_row_s: float, helper_extra_s: float, names: set[str], wait: bool = True):
    """A kernel of ``per_row_s`` seconds a row (a sleep, counted as the thread's CPU time in :data:`_CPU`: work
    with a core of its own however busy the machine) that adds each thread's name to ``names``; with ``wait``,
    its first call on each of two threads waits until the other thread has taken a range too (so the batch
    really runs on both), the helper's first range ``helper_extra_s`` longer and not counted (a helper
    preempted holding a range)."""
    caller = threading.current_thread()
    took = {True: threading.Event(), False: threading.Event()}

    def kernel(rows, out):
        me = threading.current_thread()
        first = me.name not in names
        names.add(me.name)
        out[:] += 1
        if first and wait:
            took[me is caller].set()
            assert took[me is not caller].wait(30)
        _CPU[me.ident] = _CPU.get(me.ident, 0.0) + per_row_s * len(rows)
        time.sleep(per_row_s * len(rows) + (helper_extra_s if first and me is not caller else 0.0))
    return kernel


def test_small_batches_stay_serial_after_a_split_that_did_not_pay(monkeypatch):
    """The back-off of run_rows: a small batch whose split took longer than the calling thread's time per row
    times the batch keeps the next 1, then 2 small batches on the calling thread; each split that pays halves it.
    Work and delays are sleeps (0.25 ms a row counted as CPU time, a helper held up 0.3 s): decided by a factor
    of 2 or more whatever the machine's load."""
    from kr16kin import parallel

    monkeypatch.setattr(parallel, "_cpu_clock", lambda: _CPU.get(threading.get_ident(), 0.0))
    monkeypatch.setattr(parallel, "_serial_left", 0)
    monkeypatch.setattr(parallel, "_serial_run", 0)
    n_rows = 400  # 100 ms of work: 4 ranges or more on 2 threads of 64 rows at least
    me = threading.current_thread().name

    def batch(helper_extra_s: float) -> set[str]:
        names: set[str] = set()
        out = np.zeros(n_rows, int)
        kernel = _two_thread_kernel(2.5e-4, helper_extra_s, names, wait=parallel._serial_left == 0)
        run_rows(kernel, n_rows, (np.arange(n_rows), out), (0, 1), threads=2, min_rows=64)
        assert (out == 1).all()
        return names

    assert len(batch(0.3)) == 2 and parallel._serial_left == 1  # split (both threads), did not pay
    assert batch(0.3) == {me} and parallel._serial_left == 0  # serial (the calling thread alone)
    assert len(batch(0.3)) == 2 and parallel._serial_left == 2  # split again, did not pay: twice as long
    assert batch(0.3) == {me} and batch(0.3) == {me} and parallel._serial_left == 0
    assert len(batch(0.0)) == 2 and parallel._serial_left == 0 and parallel._serial_run == 1  # paid: halved
    assert len(batch(0.0)) == 2 and parallel._serial_left == 0 and parallel._serial_run == 0
    assert len(batch(0.0)) == 2
    # a large batch (4096 rows a thread) is split whatever the small ones did
    monkeypatch.setattr(parallel, "_serial_left", 64)
    names: set[str] = set()
    out = np.zeros(2 * MIN_ROWS_PER_THREAD, int)
    run_rows(_two_thread_kernel(0.0, 0.0, names), len(out), (np.arange(len(out)), out), (0, 1), threads=2)
    assert len(names) == 2 and (out == 1).all() and parallel._serial_left == 64


def test_an_error_in_a_helper_thread_reaches_the_caller():
    names: set[str] = set()
    inner = _two_thread_kernel(0.0, 0.0, names)

    def kernel(rows, out):
        inner(rows, out)
        if threading.current_thread() is not threading.main_thread():
            raise ValueError(f"bad row {rows[0]}")

    with pytest.raises(ValueError, match="bad row"):
        run_rows(kernel, 2 * MIN_ROWS_PER_THREAD, (np.arange(2 * MIN_ROWS_PER_THREAD), np.zeros(2 * MIN_ROWS_PER_THREAD)),
                 (0, 1), threads=2)
    assert len(names) == 2


def test_no_nested_parallelism_and_unordered_map(threads):
    threads(3)

    def inner(i: int) -> tuple[int, int]:
        return i * i, get_num_threads()

    got = dict(map_unordered(inner, range(20)))
    assert {k: v[0] for k, v in got.items()} == {i: i * i for i in range(20)}
    assert {v[1] for v in got.values()} == {1}  # inside a worker the kernels run serially
    assert get_num_threads() == 3


def test_set_num_threads_validates_and_is_exported(threads, monkeypatch):
    assert kr16kin.set_num_threads is set_num_threads
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(InputError):
            set_num_threads(bad)
    monkeypatch.setenv("KR16KIN_NUM_THREADS", "3")
    threads(None)  # the default (the environment) is read again
    assert get_num_threads() == 3
    monkeypatch.setenv("KR16KIN_NUM_THREADS", "2")
    assert get_num_threads() == 3  # kept once read
    threads(None)
    assert get_num_threads() == 2
    monkeypatch.setenv("KR16KIN_NUM_THREADS", "zero")
    threads(None)
    for _ in range(2):  # a bad value is not kept: every call says so
        with pytest.raises(InputError, match="KR16KIN_NUM_THREADS must be a positive integer, got 'zero'"):
            get_num_threads()
    monkeypatch.delenv("KR16KIN_NUM_THREADS")
    threads(None)
    assert get_num_threads() == len(os.sched_getaffinity(0))


def test_large_batches_are_validated_like_small_ones(kr16, threads):
    """as_poses checks batches of >= 4096 poses with a compiled kernel over threads: same verdicts, same messages."""
    from kr16kin.poses import as_poses

    threads(2)
    T = kr16.fk_batch(np.random.default_rng(4).uniform(kr16.lower, kr16.upper, (N, 6)))
    assert _bits(as_poses(T)) == _bits(T)
    for k, (r, c, v) in {17: (0, 0, 1.1), N - 1: (1, 2, np.nan), 5000: (3, 3, 2.0)}.items():
        bad = T.copy()
        bad[k, r, c] = v
        with pytest.raises(InputError) as big:
            as_poses(bad)
        with pytest.raises(InputError) as small:
            as_poses(bad[k - 10:k + 1] if k >= 10 else bad[:k + 1])
        assert str(big.value).split("(pose")[0].split(":")[0] == str(small.value).split("(pose")[0].split(":")[0]
        if "(pose" in str(big.value):
            assert f"(pose {k})" in str(big.value)
    flipped = T.copy()
    flipped[3000, :3, 0] *= -1  # a reflection: det = -1
    with pytest.raises(InputError, match="pose 3000"):
        kr16.ik_batch(flipped)


def test_a_forked_child_gets_its_own_threads(kr16, threads):
    import multiprocessing as mp

    threads(2)
    q = np.random.default_rng(8).uniform(kr16.lower, kr16.upper, (N, 6))
    ref = kr16.fk_batch(q)  # the parent's pool exists now
    ctx = mp.get_context("fork")
    with ctx.Pool(1) as pool:
        got = pool.apply_async(kr16.fk_batch, (q,)).get(timeout=60)  # without a fresh pool: a hang
    assert _bits(got) == _bits(ref)
