"""Benchmark: batched FK (a compiled numba kernel) against a Python loop over Pinocchio's FK, in one run.

Configurations per second for N = 10^5 (batched) and for a loop over Pinocchio
(``framesForwardKinematics`` + reading the flange placement: the least a Python caller
can do per configuration), plus ``Robot.fk`` called in a loop (validation and tool
frame included). Medians over repeats; the table goes to ``tools/results/bench_fk.md``.

    python tools/bench_fk.py [--n 100000] [--repeats 7]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from kr16kin import Robot

RESULTS = Path(__file__).parent / "results" / "bench_fk.md"


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--loop-n", type=int, default=20_000, help="configurations per loop repeat")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)

    robot = Robot.kr16()
    rng = np.random.default_rng(0)
    Q = rng.uniform(robot.lower, robot.upper, size=(args.n, 6))
    Ql = Q[: args.loop_n]
    model, data = robot.model, robot.data
    fid = model.getFrameId("tool0")

    def loop_pinocchio():
        for q in Ql:
            pin.framesForwardKinematics(model, data, q)
            data.oMf[fid].homogeneous

    def loop_robot_fk():
        for q in Ql:
            robot.fk(q)

    # Same answer first.
    ref = np.stack([robot.fk_pinocchio(q) for q in Q[:1000]])
    err = np.abs(robot.fk_batch(Q[:1000]) - ref).max()

    rows = []
    t_batch = median_time(lambda: robot.fk_batch(Q), args.repeats)
    t_pin = median_time(loop_pinocchio, args.repeats) * args.n / args.loop_n
    t_fk = median_time(loop_robot_fk, args.repeats) * args.n / args.loop_n
    for name, t in (("kr16kin fk_batch (compiled kernel, batched)", t_batch),
                    ("Python loop over pinocchio.framesForwardKinematics", t_pin),
                    ("Python loop over Robot.fk", t_fk)):
        rows.append((name, args.n / t, 1e6 * t / args.n, t_pin / t))

    lines = [
        "# Batched FK vs a Python loop over Pinocchio",
        "",
        f"KR 16-2, N = {args.n} random in-limit configurations, median of {args.repeats} repeats "
        f"(loops timed on {args.loop_n} configurations and scaled). Python {platform.python_version()}, "
        f"pin {pin.__version__}, numpy {np.__version__}, {platform.machine()}. "
        f"Max |difference| batch vs Pinocchio on 1000 configurations: {err:.2e}.",
        "",
        "| method | configurations / s | us / configuration | speed-up vs Pinocchio loop |",
        "|---|---:|---:|---:|",
    ]
    lines += [f"| {n} | {cps:,.0f} | {us:.3f} | {r:.2f}x |" for n, cps, us, r in rows]
    text = "\n".join(lines) + "\n"
    print(text)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(text)
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
