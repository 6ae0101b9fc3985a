"""Run one function from many threads at once (a barrier start, the interpreter switching threads
every microsecond), for the tests that compare threaded calls with single-threaded ones."""

from __future__ import annotations

import sys
import threading
from typing import Any, Callable


def run_threads(work: Callable[[int], Any], n_threads: int) -> list:
    """``[work(0), ..., work(n_threads - 1)]``, each called in its own thread, all released together;
    the first exception of any thread is re-raised."""
    out: list = [None] * n_threads
    errors: list[BaseException] = []
    barrier = threading.Barrier(n_threads)

    def run(k: int) -> None:
        try:
            barrier.wait()
            out[k] = work(k)
        except BaseException as exc:  # re-raised below
            errors.append(exc)

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [threading.Thread(target=run, args=(k,)) for k in range(n_threads)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(old)
    if errors:
        raise errors[0]
    return out
