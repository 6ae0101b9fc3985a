"""Threads for the compiled batch kernels: how many, and how a batch is split over them.

The batch kernels (batched FK, batched closed-form IK, the capability-map reductions) are
numba functions compiled with ``nogil=True``: while one runs, the Python interpreter lock
is free, so plain threads calling the same kernel on disjoint row ranges of the same
arrays run on separate cores. :func:`run_rows` does that split. Each row (one pose, one
configuration) is computed by exactly the same machine code whichever thread takes it and
however the rows are grouped, so a parallel result is bit-identical to the serial one
(tests/test_parallel.py checks it).

Threads over contiguous row ranges (taken in turn as the threads finish one, so that a core
slowed down by another process does not hold the batch up) rather than numba's ``prange``: no threading layer to
choose (TBB/OpenMP/workqueue) nor to fork safely inside Dask worker processes, no second
compile of every kernel with ``parallel=True``, and the same pool serves the capability
map's chunks (:mod:`kr16kin.reach`). The thread count is process-wide:

* :func:`set_num_threads` ``(n)`` (``None``: back to the default);
* the default is the environment variable ``KR16KIN_NUM_THREADS`` if set, else the number
  of cores this process may run on (``os.sched_getaffinity``), read when first needed and kept
  (as numba and OpenMP read theirs once: a batch call then asks nothing of the environment);
  ``set_num_threads(None)`` reads them again.

Code already running in one of this module's worker threads (a capability-map chunk)
calls the kernels serially: parallelism is never nested.

:func:`run_rows` keeps its helper threads for the process, each asleep on a plain lock until a batch
is posted (no future or condition per call; ``map_unordered`` has its own pool). A batch of
fewer than :data:`MIN_ROWS_PER_THREAD` rows a thread (a subproblem family's 200-pose ``ik_batch``:
about 600 us of work) gains what a split's fixed costs leave: on the shared 2-core machine, with its
cores given to the benchmark (its autogroup at nice -20), the helper started 33 us after the call
and the calling thread's first range 16 us after it (waking the helper is a system call), the last
range's end to the return 16 us: 1.54x the serial speed on 2 threads (613 -> 399 us). When no core
is free it loses much: the woken helper shares the calling thread's core, or is preempted holding a
range the calling thread must wait for (at load 4-5 a forced split 200-pose batch ran at 0.84x the
serial speed in median, its 90th percentile 4.0 ms against 0.66 ms; with two CPU hogs besides, 6-13 ms
against 0.7 ms). The 1-minute load average cannot tell these apart on 2 cores, since it counts the
calling process itself. So a small batch is split only while splits pay, judged by the splits: one
whose wall time is not below the calling thread's CPU time a row times the batch (what the serial
call costs) keeps the next small batches serial, twice as many as the last time (1 at first, at
most :data:`MAX_SERIAL_RUN`), and one that pays halves that count. Interleaved with and without two
CPU hogs (load 6), 200-pose ``ik_batch`` calls with this gate stayed within 3% of the serial median
in every phase, 0-2 splits in 200 calls once the back-off had grown.

:func:`run_claims` is the same split for a kernel that claims its own rows (the subproblem families'
batches, :func:`kr16kin.ik.closed_form.claims.claimed_poses`): one compiled call a thread, each taking
guided row ranges from a shared counter by atomic compare-and-swap, so a range costs no Python call,
no slicing of seven arrays and no turn of the interpreter lock; the calling thread starts on the rows
while the helper wakes, and waits for it (a helper that woke after the rows were gone claims none)
spinning in the kernel, then on a lock. The same gate applies. On the shared machine at load 4.5-6,
forced splits of 200-pose batches ran at 0.88-0.95x the serial speed in median, 90th percentile
0.6-1.0 ms, where :func:`run_rows` ran them at 0.82-1.08x, 90th percentile 1.1-3.3 ms (no core was free:
neither gains there). On a quiet machine (load 0.4-0.9), 200-pose ``ik_batch`` calls each after an EAIK batched call
(tools/bench_families.py's pattern) on the three-parallel and 1-2-3-parallel families had a median ratio to EAIK's call of
0.29 with :func:`run_claims` against 0.32 with :func:`run_rows` (3 runs of 4 families, 3 arms x 30 calls each;
lower in 10 of the 12 pairs).
"""

from __future__ import annotations

import os
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from functools import lru_cache
from concurrent.futures import Future, ThreadPoolExecutor, as_completed
from typing import Any, TypeVar

from .errors import InputError

__all__ = ["set_num_threads", "get_num_threads", "run_rows", "run_claims", "map_unordered", "MIN_ROWS_PER_THREAD", "RANGE_FRACTION", "MAX_SERIAL_RUN"]

#: :func:`run_rows`' default fewest rows a thread (a thread hand-off costs tens of microseconds, about a
#: thousand poses of OPW IK), and the size from which a batch is split whatever the last splits did.
MIN_ROWS_PER_THREAD = 4096

#: The smallest row range of :func:`run_rows` holds ``min_rows / RANGE_FRACTION`` rows (1024 by default, 16 of a
#: subproblem family's 64: about 50 us of IK, against 5-6 us of Python a range, most of it slicing 7 arrays).
RANGE_FRACTION = 4

_lock = threading.Lock()
_requested: int | None = None
_pool: ThreadPoolExecutor | None = None
_pool_size = 0


class _Local(threading.local):
    """Per-thread state: ``worker`` is True in this module's worker threads (a class default, so that the
    other threads' look-up finds it without the cost of a missing attribute)."""

    worker = False


_local = _Local()
_clock, _cpu_clock = time.perf_counter, time.thread_time

T = TypeVar("T")
R = TypeVar("R")


def _default_threads() -> int:
    env = os.environ.get("KR16KIN_NUM_THREADS", "").strip()
    if env:
        try:
            n = int(env)
        except ValueError:
            raise InputError(f"KR16KIN_NUM_THREADS must be a positive integer, got {env!r}") from None
        if n < 1:
            raise InputError(f"KR16KIN_NUM_THREADS must be a positive integer, got {env!r}")
        return n
    return _default_cores()


_cores = 0  # the cores this process may run on, asked once per process (a system call and a set: 2 us)
_default = 0  # _default_threads(), kept once read (0: not yet; set_num_threads(None) reads it again)


def _default_cores() -> int:
    global _cores
    if not _cores:
        try:
            _cores = len(os.sched_getaffinity(0))
        except AttributeError:  # not on Linux
            _cores = os.cpu_count() or 1
    return _cores


def set_num_threads(n: int | None) -> None:
    """Use ``n`` threads for the batch kernels from now on (``None``: the default, see the module doc).

    Raises:
        InputError: ``n`` is not a positive integer.
    """
    global _requested, _cores, _default
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise InputError(f"the number of threads must be a positive integer or None, got {n!r}")
    with _lock:
        _requested = n
        _cores = _default = 0  # the default is asked again (the environment or the process's affinity may have changed)


def get_num_threads() -> int:
    """The number of threads the batch kernels use (1 inside one of this module's worker threads).

    Raises:
        InputError: ``KR16KIN_NUM_THREADS`` is set and not a positive integer (asked again at the next call).
    """
    global _default
    if _local.worker:
        return 1
    if _requested is not None:
        return _requested
    if not _default:
        _default = _default_threads()
    return _default


def _mark_worker() -> None:
    _local.worker = True


def _executor(n: int) -> ThreadPoolExecutor:
    """A pool of at least ``n`` threads, kept for the process (threads idle between batches)."""
    global _pool, _pool_size
    with _lock:
        if _pool is None or _pool_size < n:
            # a smaller pool is dropped, not shut down: a thread may still be submitting to it; its idle
            # threads end when the last reference to it goes
            _pool = ThreadPoolExecutor(max_workers=n, thread_name_prefix="kr16kin", initializer=_mark_worker)
            _pool_size = n
        return _pool


class _Job:
    """One :func:`run_rows` call's row ranges, taken in turn by the calling thread and the helpers.

    ``active`` counts the ranges a helper is running (under ``take``); the calling thread, out of
    ranges, waits on ``done`` only while one is (the helper that ends the last releases it)."""

    __slots__ = ("call", "todo", "take", "active", "waiting", "done", "error")

    def __init__(self, call: Callable[[tuple[int, int]], None], ranges: Sequence[tuple[int, int]]) -> None:
        self.call, self.todo = call, iter(ranges)
        self.take = threading.Lock()
        self.active, self.waiting = 0, False
        self.error: BaseException | None = None
        self.done = threading.Lock()
        self.done.acquire()

    def help(self) -> None:
        """Run ranges until none is left (in a helper thread); an exception stops the job and is kept for the caller."""
        take = self.take
        while True:
            with take:
                bounds = next(self.todo, None)
                if bounds is None:
                    return
                self.active += 1
            try:
                self.call(bounds)
            except BaseException as e:  # noqa: BLE001 - re-raised in the calling thread
                self.error = e
                self.todo = iter(())
            finally:
                with take:
                    self.active -= 1
                    if not self.active and self.waiting:
                        self.done.release()


class _Helper:
    """A daemon thread kept for the process, asleep on ``wake`` (a plain lock used as a binary semaphore) until
    :func:`run_rows` appends a job to its ``jobs``: no future or condition variable per call (as a pool's submit
    makes)."""

    __slots__ = ("wake", "jobs")

    def __init__(self, name: str) -> None:
        self.wake = threading.Lock()
        self.wake.acquire()
        self.jobs: deque[_Job | _Claims] = deque()
        threading.Thread(target=self._loop, name=name, daemon=True).start()

    def _loop(self) -> None:
        _mark_worker()
        while True:
            self.wake.acquire()
            while self.jobs:
                self.jobs.popleft().help()

    def post(self, job: _Job | _Claims) -> None:
        self.jobs.append(job)
        try:
            self.wake.release()
        except RuntimeError:  # already released: the helper looks at its jobs before it sleeps again
            pass


_helpers: list[_Helper] = []


def _helper_threads(n: int) -> list[_Helper]:
    """At least ``n`` helper threads of this process."""
    if len(_helpers) < n:
        with _lock:
            while len(_helpers) < n:
                _helpers.append(_Helper(f"kr16kin_rows_{len(_helpers)}"))
    return _helpers


def _forked() -> None:
    """In a forked child (which has none of its parent's threads): no helpers, no pool, the cores asked again."""
    global _pool, _pool_size, _lock, _cores, _default, _serial_left, _serial_run
    _lock = threading.Lock()
    _helpers.clear()
    _pool, _pool_size, _cores, _default, _serial_left, _serial_run = None, 0, 0, 0, 0, 0


#: Longest run of small batches kept on the calling thread after splits that did not pay (see :func:`run_rows`):
#: with two CPU hogs on the 2-core machine a split 200-pose batch took 11-13 ms in median (serial: 0.7 ms), so
#: one split in 257 batches adds at most 7% to their mean.
MAX_SERIAL_RUN = 256
_serial_left = 0  # small batches still to run serially
_serial_run = 0  # the length of the last such run (0: splits pay)


def _judge(paid: bool) -> None:
    """After a small batch's split: one that did not pay keeps the next ``2 r`` small batches on the calling
    thread (``r`` the last such run, 1 at first, at most :data:`MAX_SERIAL_RUN`), one that paid halves ``r``
    (races between threads are harmless)."""
    global _serial_left, _serial_run
    if paid:
        _serial_run //= 2
    else:
        _serial_run = _serial_left = min(MAX_SERIAL_RUN, 2 * _serial_run or 1)


def _split(n_rows: int, threads: int | None, min_rows: int) -> tuple[int, bool]:
    """``(n, small)``: the threads a batch of ``n_rows`` runs on (1: the calling thread alone; fewer than
    ``2 min_rows`` rows, or a small batch while splits do not pay, :func:`_judge`) and whether it is small
    (fewer than :data:`MIN_ROWS_PER_THREAD` rows a thread): :func:`run_rows`' and :func:`run_claims`' rule."""
    global _serial_left
    min_rows = max(1, min_rows)
    if n_rows < 2 * min_rows:
        return 1, False
    n = min(get_num_threads() if threads is None else threads, n_rows // min_rows)
    small = n_rows < n * MIN_ROWS_PER_THREAD
    if n > 1 and small and _serial_left > 0:
        _serial_left -= 1
        n = 1
    return n, small


@lru_cache(maxsize=256)
def _ranges(n_rows: int, n: int, smallest: int) -> tuple[tuple[int, int], ...]:
    """Contiguous ``(start, stop)`` ranges covering ``range(n_rows)`` for ``n`` threads, largest first: each
    ``1 / (2 n)`` of the rows left, at least ``smallest`` (guided self-scheduling: few ranges, and a thread
    that takes the last one leaves the others waiting at most that small range)."""
    bounds, start = [], 0
    while start < n_rows:
        stop = min(n_rows, start + max(smallest, -(-(n_rows - start) // (2 * n))))
        bounds.append((start, stop))
        start = stop
    return tuple(bounds)  # kept (lru_cache): the loop costs 6.5 us for 200 rows on 2 threads


def run_rows(kernel: Callable[..., Any], n_rows: int, args: Sequence[Any], rows: Sequence[int], *,
             threads: int | None = None, min_rows: int = MIN_ROWS_PER_THREAD) -> None:
    """Call ``kernel(*args)`` over ``range(n_rows)`` split in contiguous row ranges, on several threads.

    ``args[i]`` for ``i`` in ``rows`` are arrays whose first axis has ``n_rows`` entries; each
    call receives the slices ``a[start:stop]`` of those (views: the kernel writes its outputs
    in place) and the other arguments unchanged. The kernel must treat rows independently
    and release the GIL (``nogil=True``), or the threads only take turns.

    Fewer than ``2 min_rows`` rows run in one call on the calling thread. Otherwise the rows are
    cut into ranges, largest first (:func:`_ranges`: ``1 / (2 n)`` of the rows left each, at least
    ``min_rows /`` :data:`RANGE_FRACTION`), which the calling thread and ``n - 1`` helper threads take
    in turn as they finish one: a thread slowed down (another process on its core) takes fewer, and
    a helper that has not woken when the calling thread has done every range takes none and is not
    waited for. A small batch (fewer than :data:`MIN_ROWS_PER_THREAD` rows a thread) is split only
    while splits pay: after one whose wall time was not below the calling thread's CPU time per
    row times the batch (what the serial call would have cost), the next small batches run serially,
    twice as many as after the last such split (1 at first, at most :data:`MAX_SERIAL_RUN`), then one
    is split again to see; a split that pays halves that count (:func:`_judge`).

    Args:
        kernel: the compiled function.
        n_rows: the number of rows.
        args: its arguments.
        rows: positions in ``args`` of the row-indexed arrays.
        threads: override :func:`get_num_threads` for this call.
        min_rows: fewest rows per thread worth a thread hand-off: a kernel taking
            microseconds a row passes fewer than the default :data:`MIN_ROWS_PER_THREAD`.

    Raises:
        BaseException: whatever the kernel raised, in any thread (re-raised here once every range
            running has ended).
    """
    n, small = _split(n_rows, threads, min_rows)
    if n <= 1:
        kernel(*args)
        return

    def call(bounds: tuple[int, int]) -> None:
        a, b = bounds
        kernel(*[x[a:b] if i in rows else x for i, x in enumerate(args)])

    t0 = _clock()
    job = _Job(call, _ranges(n_rows, n, max(1, min_rows // RANGE_FRACTION)))
    for h in _helper_threads(n - 1)[:n - 1]:
        h.post(job)
    take, mine = job.take, 0  # the calling thread works too: the rows it ran, its CPU time for them
    cpu = _cpu_clock() if small else 0.0
    try:
        while True:
            with take:
                bounds = next(job.todo, None)
            if bounds is None:
                break
            call(bounds)
            mine += bounds[1] - bounds[0]
    finally:
        with take:
            job.todo = iter(())  # after an exception: no more ranges for the helpers
            job.waiting = job.active > 0
        if job.waiting:  # a helper is running a range: wait for it (one that has not woken took none)
            job.done.acquire()
    if job.error is not None:
        raise job.error
    if small and mine:  # the serial call's cost: the calling thread's CPU time a row (not its wall time, which a
        # helper sharing its core, or another process, stretches) times the batch
        cpu = _cpu_clock() - cpu
        _judge(_clock() - t0 < cpu * n_rows / mine)


class _Claims:
    """One :func:`run_claims` call: the kernel every thread calls once; ``active`` counts the helpers inside
    it (under ``take``); ``closed``: the calling thread is done, a helper that has not started does not."""

    __slots__ = ("kernel", "args", "take", "active", "closed", "waiting", "done", "error")

    def __init__(self, kernel: Callable[..., Any], args: tuple[Any, ...]) -> None:
        self.kernel, self.args = kernel, args
        self.take = threading.Lock()
        self.active, self.closed, self.waiting = 0, False, False
        self.error: BaseException | None = None
        self.done = threading.Lock()
        self.done.acquire()

    def help(self) -> None:
        """The kernel's call in a helper thread (its rows claimed from the shared array); an exception is kept."""
        with self.take:
            if self.closed:
                return
            self.active += 1
        try:
            self.kernel(*self.args, 0)
        except BaseException as e:  # noqa: BLE001 - re-raised in the calling thread
            self.error = e
        finally:
            with self.take:
                self.active -= 1
                if not self.active and self.waiting:
                    self.done.release()


#: How many times the calling thread of :func:`run_claims` reads whether the helpers have left the kernel before
#: it sleeps until they have (about 20 ns a read: some 40 us, a few claims' worth of rows).
CLAIM_SPINS = 2000


def run_claims(kernel: Callable[..., int], n_rows: int, args: Sequence[Any], claims: Any, *,
               threads: int | None = None, min_rows: int = MIN_ROWS_PER_THREAD,
               judged: Callable[[], bool] | None = None) -> None:
    """Call ``kernel(*args, claims, spins)`` on the calling thread and on helper threads, each claiming rows of
    ``range(n_rows)`` from ``claims`` until none is left: :func:`run_rows`' work without a Python call per range.

    The kernel's contract (:func:`kr16kin.ik.closed_form.claims.claimed_poses`): ``claims`` is an int64 array
    of zeros made for this call (a helper waking late may still read it), its ``claims[2]`` set here to the
    threads; each call counts itself in ``claims[1]`` while inside, claims
    row ranges atomically from ``claims[0]`` (so that each row is solved by exactly one thread: the result
    is bit-identical to the serial one), writes only the rows it claimed, and returns how many it solved;
    with ``spins > 0`` it then waits that many reads for ``claims[1]`` to be 0, returning ``-1 - rows`` if it
    is not. A helper that wakes after the rows are gone finds none and writes nothing. Threads and the gate
    are :func:`run_rows`': fewer than ``2 min_rows`` rows, or a small batch while splits do not pay, run on the
    calling thread alone. ``judged``, when given, is asked after the kernel: False leaves this split out of the
    gate (a call whose result the caller discards, its rows given up: its time says nothing of a split's).

    Raises:
        BaseException: whatever the kernel raised, in any thread (re-raised here once every helper inside it
            has left).
    """
    n, small = _split(n_rows, threads, min_rows)
    claims[2] = n
    if n <= 1:
        kernel(*args, claims, 0)
        return
    job = _Claims(kernel, (*args, claims))
    t0 = _clock()
    for h in _helper_threads(n - 1)[:n - 1]:
        h.post(job)
    cpu = _cpu_clock() if small else 0.0
    mine = kernel(*args, claims, CLAIM_SPINS)
    if small:
        cpu = _cpu_clock() - cpu
    if mine < 0:  # a helper is still inside: sleep until it leaves (one that has not started will not)
        mine = -1 - mine
        with job.take:
            job.closed = True
            job.waiting = job.active > 0
        if job.waiting:
            job.done.acquire()
    if job.error is not None:
        raise job.error
    if small and (judged is None or judged()):  # as in run_rows: the calling thread's CPU time a row times the batch
        # is the serial cost; a split in which it solved no row did not pay (a helper woken onto its core ran the
        # batch while it waited)
        _judge(mine > 0 and _clock() - t0 < cpu * n_rows / mine)


def map_unordered(func: Callable[[T], R], items: Iterable[T], *, threads: int | None = None) -> Iterator[tuple[T, R]]:
    """``(item, func(item))`` for every item, as they complete, on :func:`get_num_threads` threads.

    Inside ``func`` the batch kernels run serially (one level of parallelism). With one
    thread, the items are processed in order on the calling thread.
    """
    n = get_num_threads() if threads is None else threads
    if n <= 1:
        for item in items:
            yield item, func(item)
        return
    pool = _executor(n)
    pending: dict[Future[R], T] = {}
    it = iter(items)

    def submit_next() -> bool:
        try:
            item = next(it)
        except StopIteration:
            return False
        pending[pool.submit(func, item)] = item
        return True

    for _ in range(2 * n):  # keep 2 tasks per thread queued: bounded memory on huge item lists
        if not submit_next():
            break
    while pending:
        done = next(as_completed(pending))
        item = pending.pop(done)
        submit_next()
        yield item, done.result()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forked)
