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
  of cores this process may run on (``os.sched_getaffinity``).

Code already running in one of this module's worker threads (a capability-map chunk)
calls the kernels serially: parallelism is never nested.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor, as_completed
from typing import Any, TypeVar

from .errors import InputError

__all__ = ["set_num_threads", "get_num_threads", "run_rows", "map_unordered", "MIN_ROWS_PER_THREAD", "RANGES_PER_THREAD"]

#: Below this many rows per thread a batch runs on the calling thread alone (a thread hand-off
#: costs tens of microseconds, about a thousand poses of IK).
MIN_ROWS_PER_THREAD = 4096

#: Most row ranges per thread in :func:`run_rows` (each at least :data:`MIN_ROWS_PER_THREAD` rows).
RANGES_PER_THREAD = 4

_lock = threading.Lock()
_requested: int | None = None
_pool: ThreadPoolExecutor | None = None
_pool_size = 0
_pool_pid = 0
_local = threading.local()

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


def _default_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def set_num_threads(n: int | None) -> None:
    """Use ``n`` threads for the batch kernels from now on (``None``: the default, see the module doc).

    Raises:
        InputError: ``n`` is not a positive integer.
    """
    global _requested
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise InputError(f"the number of threads must be a positive integer or None, got {n!r}")
    with _lock:
        _requested = n


def get_num_threads() -> int:
    """The number of threads the batch kernels use (1 inside one of this module's worker threads)."""
    if getattr(_local, "worker", False):
        return 1
    return _requested if _requested is not None else _default_threads()


def _mark_worker() -> None:
    _local.worker = True


def _executor(n: int) -> ThreadPoolExecutor:
    """A pool of at least ``n`` threads, kept for the process (threads idle between batches)."""
    global _pool, _pool_size, _pool_pid
    with _lock:
        if _pool is None or _pool_size < n or _pool_pid != os.getpid():  # a forked child has none of its threads
            # a smaller pool is dropped, not shut down: a thread may still be submitting to it; its idle
            # threads end when the last reference to it goes
            _pool = ThreadPoolExecutor(max_workers=n, thread_name_prefix="kr16kin", initializer=_mark_worker)
            _pool_size, _pool_pid = n, os.getpid()
        return _pool


#: A small batch (under :data:`MIN_ROWS_PER_THREAD` rows a thread) is split only while the 1-minute load
#: average leaves this much more than one core per helper thread free: on the shared 2-core machine at load
#: 9, a 200-pose subproblem-family batch took 1.2-5x longer on 2 threads than on 1 (the helper waits for a
#: core, or is preempted holding a range).
FREE_CORE_MARGIN = 0.5


def _cores_free(helpers: int) -> bool:
    """Whether the machine's 1-minute load average leaves ``helpers`` cores free (True where unknown)."""
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # not on this platform
        return True
    return load + helpers + FREE_CORE_MARGIN <= _default_cores()


def _split(n_rows: int, parts: int) -> list[tuple[int, int]]:
    """``parts`` contiguous ``(start, stop)`` ranges covering ``range(n_rows)``, sizes differing by at most 1."""
    q, r = divmod(n_rows, parts)
    bounds, start = [], 0
    for i in range(parts):
        stop = start + q + (1 if i < r else 0)
        bounds.append((start, stop))
        start = stop
    return bounds


def run_rows(kernel: Callable[..., Any], n_rows: int, args: Sequence[Any], rows: Sequence[int], *,
             threads: int | None = None, min_rows: int = MIN_ROWS_PER_THREAD) -> None:
    """Call ``kernel(*args)`` over ``range(n_rows)`` split in contiguous row ranges, on several threads.

    ``args[i]`` for ``i`` in ``rows`` are arrays whose first axis has ``n_rows`` entries; each
    call receives the slices ``a[start:stop]`` of those (views: the kernel writes its outputs
    in place) and the other arguments unchanged. The kernel must treat rows independently
    and release the GIL (``nogil=True``), or the threads only take turns.

    A large batch is cut into up to :data:`RANGES_PER_THREAD` ranges per thread (each at least
    ``min_rows / RANGES_PER_THREAD`` rows), which the threads take in turn as they finish one: a
    thread slowed down (another process on its core) takes fewer, so the batch ends when the work
    does, not when the slowest fixed share does; a helper thread that has not started when the
    calling thread has done every range (no core was free) is cancelled, not waited for. A batch of
    fewer than :data:`MIN_ROWS_PER_THREAD` rows a thread (a ``min_rows`` below the default) is
    split only while the load average leaves the helpers' cores free (:data:`FREE_CORE_MARGIN`).

    Args:
        kernel: the compiled function.
        n_rows: the number of rows.
        args: its arguments.
        rows: positions in ``args`` of the row-indexed arrays.
        threads: override :func:`get_num_threads` for this call.
        min_rows: fewest rows per thread worth a thread hand-off: a kernel taking
            microseconds a row passes fewer than the default :data:`MIN_ROWS_PER_THREAD`.
    """
    n = get_num_threads() if threads is None else threads
    n = max(1, min(n, n_rows // max(1, min_rows)))
    if 1 < n and n_rows < n * MIN_ROWS_PER_THREAD and not _cores_free(n - 1):
        n = 1  # a small batch: a helper waiting for a busy core costs more than the split saves
    if n == 1:
        kernel(*args)
        return
    sliced = set(rows)

    def call(bounds: tuple[int, int]) -> None:
        a, b = bounds
        kernel(*(x[a:b] if i in sliced else x for i, x in enumerate(args)))

    per_range = max(1, min_rows // RANGES_PER_THREAD)  # ranges of at least a quarter of a thread's minimum
    k = max(1, min(RANGES_PER_THREAD, n_rows // (n * per_range)))
    todo = iter(_split(n_rows, n * k))
    take = threading.Lock()

    def work() -> None:
        while True:
            with take:
                bounds = next(todo, None)
            if bounds is None:
                return
            call(bounds)

    futures = [_executor(n - 1).submit(work) for _ in range(n - 1)]
    work()  # the calling thread works too
    for f in futures:
        if not f.cancel():  # a helper not started yet (no core free: a loaded machine) took no range: not waited for
            f.result()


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
