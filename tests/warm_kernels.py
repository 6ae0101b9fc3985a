"""Compile the kernels the suite uses once, before the xdist workers start (tests/conftest.py).

On an empty kernel cache (a clean clone, a fresh venv) every process that reaches a kernel
first compiles it: a worker, and also each ``kr16kin`` or docs example that a test starts as a
subprocess at the same time (the README's example compiled the OPW kernels beside the worker
compiling them: the same 70 s of CPU twice). :func:`prewarm` compiles the cold groups once, in
one process per worker, split by their expected compile times, so that every later process
loads them from numba's disk cache. Nothing is asserted here: a kernel that fails to compile
fails the tests that use it.

:data:`GROUPS` is :data:`kr16kin.study.warmup.STEPS` plus the one group the package's warm-up does
not name (the Newton refiner); ``cold_s`` is its compile time in one cold run of the suite (2026-12-25,
CPU seconds on a busy shared machine).
"""

from __future__ import annotations

import resource
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

TESTS = Path(__file__).parent


def _refine() -> None:
    from kr16kin import Robot
    from kr16kin.ik.refine import refine

    robot = Robot.kr16()
    q = np.array([0.3, -1.2, 1.0, 0.5, 0.4, 0.2])
    refine(robot, robot.fk(q), q + 1e-3)


def _extra_steps() -> list:
    from kr16kin.jit import Step

    return [
        Step("Newton refinement", ("kr16kin.ik.refine:_refine_rows",), 6.0, _refine),
    ]


def groups() -> list:
    """Every group of kernels the suite uses (:data:`kr16kin.study.warmup.STEPS` first)."""
    from kr16kin.study.warmup import STEPS

    return [*STEPS, *_extra_steps()]


def split(steps: list, n: int) -> list[list]:
    """``steps`` in ``n`` lists of about equal expected compile time (longest first to the lightest list)."""
    bins: list[list] = [[] for _ in range(n)]
    load = [0.0] * n
    for s in sorted(steps, key=lambda s: -s.cold_s):
        i = load.index(min(load))
        bins[i].append(s)
        load[i] += s.cold_s
    return [b for b in bins if b]


_RUN = ("import sys; sys.path.insert(0, sys.argv[1]); import warm_kernels as w; "
        "by = {s.name: s for s in w.groups()}; [by[n].run() for n in sys.argv[2:]]")


def prewarm(workers: int, say: Callable[[str], None]) -> None:
    """Compile the cold groups of :func:`groups` in ``workers`` processes at once, and wait for them."""
    from kr16kin.jit import cold_steps

    cold = cold_steps(groups())
    if not cold:
        return
    parts = split(cold, max(1, workers))
    say(f"kr16kin tests: empty kernel cache: compiling {len(cold)} groups of kernels in {len(parts)} "
        f"processes before the workers start")
    t, before = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
    procs = [subprocess.Popen([sys.executable, "-c", _RUN, str(TESTS), *(s.name for s in part)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for part in parts]
    for part, p in zip(parts, procs):
        _, err = p.communicate()
        if p.returncode:  # the tests that use these kernels fail on their own, with the real error
            say(f"kr16kin tests: compiling {', '.join(s.name for s in part)} failed: {err.strip().splitlines()[-1:]}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    say(f"kr16kin tests: kernels compiled in {time.perf_counter() - t:.0f} s ({cpu:.0f} s of CPU)")
