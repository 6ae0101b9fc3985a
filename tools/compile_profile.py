"""Compile CPU per kernel: which compiled kernels a workload compiles, and the CPU seconds of each.

Runs one workload in this process with ``NUMBA_CACHE_DIR`` a fresh empty folder (set before numba is
imported), listening to numba's ``numba:compile`` events: each compile of a dispatcher (one
signature) is timed with ``time.process_time`` at its start and end. Reported per kernel: the
signatures compiled, the inclusive CPU seconds (callees compiled meanwhile included) and the
exclusive ones (without them); the workload's own CPU and wall seconds.

Workloads (``--what``): ``ik`` (``Robot.kr16()``, one ``robot.ik``), ``batch`` (one
``robot.ik_batch`` of 64 poses), ``ur`` (a UR5's ``ik`` and ``ik_batch``), ``families`` (the same on
seeded random arms of the spherical-wrist, three-parallel and 1-2-3-parallel subproblem families of
``tests/hp_arms.py``), or a ``kr16kin`` command line after ``--`` (``-- demo -q -o /tmp/x``), run in
process (its warm-up steps too, which the command would compile in helper processes: each step's CPU
is listed).

    python tools/compile_profile.py --what ik [--top 20]
    python tools/compile_profile.py -- ik 1200 0 1400 0 90 0 --kuka
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--what", default="ik", choices=["ik", "batch", "ur", "families"])
    ap.add_argument("--top", type=int, default=25, help="kernels listed (by exclusive CPU)")
    ap.add_argument("cli", nargs="*", help="a kr16kin command line (after --) instead of --what")
    args = ap.parse_args(argv)

    cache = tempfile.mkdtemp(prefix="kr16kin_ctk_")
    os.environ["NUMBA_CACHE_DIR"] = cache

    import numpy as np
    from numba.core import event

    stack: list[list] = []
    incl: dict[str, float] = defaultdict(float)
    excl: dict[str, float] = defaultdict(float)
    sigs: dict[str, int] = defaultdict(int)
    late: set[str] = set()  # compiled after the warm-up (a command line's), not by one of its steps
    warmed: list[bool] = []

    class Listener(event.Listener):
        def on_start(self, ev):  # noqa: D102
            d = ev.data["dispatcher"]
            name = f"{d.py_func.__module__.rsplit('.', 1)[-1]}:{d.py_func.__name__}"
            if warmed and not stack:
                late.add(name)
            stack.append([name, time.process_time(), 0.0])

        def on_end(self, ev):  # noqa: D102
            name, t0, child = stack.pop()
            if os.environ.get("CTK_SIGS"):
                print("compiled", name, ev.data["args"], file=sys.stderr)
            dt = time.process_time() - t0
            incl[name] += dt
            excl[name] += dt - child
            sigs[name] += 1
            if stack:
                stack[-1][2] += dt

    event.register("numba:compile", Listener())
    step_cpu: dict[str, float] = {}
    if args.cli:  # kr16kin.jit.warm_up compiles cold steps in helper processes, which this listener does not
        # hear: all of them here instead (one process, as a machine with one core), timed per step
        from kr16kin import jit

        jit._start_helpers = lambda cold, workers, later=(): ([], set())  # type: ignore[assignment]
        orig_warm_up = jit.warm_up

        def timed_warm_up(steps, **kw):
            for s in steps:
                run = s.run

                def timed_run(run=run, name=s.name):
                    t = time.process_time()
                    try:
                        return run()
                    finally:
                        step_cpu[name] = step_cpu.get(name, 0.0) + time.process_time() - t
                object.__setattr__(s, "run", timed_run)
            try:
                return orig_warm_up(steps, **kw)
            finally:
                warmed.append(True)
        jit.warm_up = timed_warm_up  # type: ignore[assignment]
    if os.environ.get("CTK_NOINLINE"):  # experiment: numba-level inlining dropped everywhere
        import numba
        orig = numba.njit

        def njit_noinline(*a, **k):
            k.pop("inline", None)
            return orig(*a, **k)
        numba.njit = njit_noinline
    t_cpu, t_wall = time.process_time(), time.perf_counter()
    if args.cli:
        from kr16kin.cli import main as cli_main
        rc = cli_main(args.cli)
        if rc:
            print(f"kr16kin {' '.join(args.cli)} exited {rc}", file=sys.stderr)
    else:
        import kr16kin
        if args.what == "families":
            from pathlib import Path

            sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
            from hp_arms import hp_robot, random_hp

            rng = np.random.default_rng(0)
            folder = Path(tempfile.mkdtemp(prefix="kr16kin_ctk_arms_"))
            for kind in ("spherical", "parallel3", "parallel123"):
                arm = hp_robot(*random_hp(kind, rng), folder, kind)
                T = arm.fk_batch(rng.uniform(-1.5, 1.5, (8, 6)))
                arm.ik(T[0])
                arm.ik_batch(T)
        elif args.what == "ur":
            from importlib.metadata import distribution
            dist = distribution("example-robot-data")
            robot = kr16kin.Robot.from_urdf(next(dist.locate_file(f) for f in dist.files or ()
                                                 if f.name == "ur5_robot.urdf"))
        else:
            robot = kr16kin.Robot.kr16()
        if args.what != "families":
            Ts = robot.fk_batch(np.random.default_rng(0).uniform(-1.5, 1.5, (64, 6)))
            if args.what in ("ik", "ur"):
                robot.ik(Ts[0])
            if args.what in ("batch", "ur"):
                robot.ik_batch(Ts)
    cpu, wall = time.process_time() - t_cpu, time.perf_counter() - t_wall
    comp = sum(excl.values())
    print(f"workload: {' '.join(args.cli) or args.what}; CPU {cpu:.1f} s, wall {wall:.1f} s; "
          f"compiling {comp:.1f} s of CPU in {sum(sigs.values())} signatures of {len(sigs)} kernels")
    for name, t in step_cpu.items():
        print(f"warm-up step {name!r}: {t:.1f} s CPU")
    print(f"{'kernel':45s} {'sigs':>4s} {'incl [s]':>9s} {'excl [s]':>9s}")
    for name in sorted(excl, key=excl.get, reverse=True)[:args.top]:
        print(f"{name:45s} {sigs[name]:4d} {incl[name]:9.1f} {excl[name]:9.1f}"
              f"{'  after the warm-up' if name in late else ''}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
