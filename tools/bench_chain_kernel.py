"""Before/after timing of the kernels that walk the robot's chain: FK, closed-form IK (its residual FK and
labels), the Newton refiner, the general 6R solver, the capability map's Jacobian determinant and the
collision check (broad phase), each through the public API.

Two checkouts, each with its own virtual env (kr16kin installed editable from it), are timed in
alternating processes (``--rounds`` rounds; the order flips every round), one thread each; every
process loads (or compiles, first) its kernels before timing. Per case: the median over rounds of
each process's median over ``--repeats`` calls. Writes a Markdown table (``--out``).

    python tools/bench_chain_kernel.py --before /work/venvs/c26b/bin/python --after /work/venvs/k29/bin/python \
        [--rounds 5] [--repeats 7] [--out tools/results/bench_chain_kernel.md]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _cases():  # runs inside a worker process
    import numpy as np

    import kr16kin
    from kr16kin import Robot
    from kr16kin.ik.refine import refine
    from kr16kin.parallel import set_num_threads
    from kr16kin.reach import kernels as rk
    from kr16kin.reach.chunk import jacobian_tables
    from kr16kin.study.cell import demo_cell

    set_num_threads(1)
    robot = Robot.kr16()
    rng = np.random.default_rng(0)
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    Q = rng.uniform(lo, hi, (100_000, 6))
    q64 = Q[:64].copy()
    T20 = robot.fk_batch(Q[:20_000])
    Tr = robot.fk_batch(Q[:2000])
    Qr = Q[:2000] + rng.normal(0, 1e-3, (2000, 6))
    jt = jacobian_tables(robot)
    det_out = np.empty(len(Q))
    scene = demo_cell()
    Qc = Q[:1000].copy()
    p2 = np.pi / 2  # an offset wrist (UFactory xArm 6): no closed-form family, the general solver
    arm = Robot.from_dh(a=[0, 0.28948866, 0.0775, 0, 0.076, 0], alpha=[-p2, 0, -p2, p2, -p2, 0],
                        d=[0.267, 0, 0, 0.3425, 0, 0.097], theta=[0, -1.3849179, 1.3849179, 0, 0, 0], name="xarm6")
    Tg = arm.fk_batch(rng.uniform(-2.0, 2.0, (10, 6)))
    Tk = robot.fk_batch(Q[:3])

    def fk_small():
        for _ in range(1000):
            robot.fk_batch(q64)

    def general_arm():
        for T in Tg:
            arm.ik(T, solver="general")

    def general_kr16():
        for T in Tk:
            robot.ik(T, solver="general")

    return kr16kin.__file__, {
        "fk_batch 100k configurations": lambda: robot.fk_batch(Q),
        "fk_batch 64 configurations x 1000 calls": fk_small,
        "ik_batch (closed form) 20k poses": lambda: robot.ik_batch(T20),
        "refine 2000 configurations (1e-3 off)": lambda: refine(robot, Tr, Qr),
        "general solver, xArm 6, 10 poses": general_arm,
        "general solver, KR 16-2 (3 eliminations), 3 poses": general_kr16,
        "reach |det J| 100k configurations": lambda: rk.det_jacobian(Q, *jt, det_out),
        "in_collision 1000 configurations (demo cell)": lambda: robot.in_collision(Qc, scene),
    }


def worker(repeats: int) -> None:
    where, cases = _cases()
    out = {"kr16kin": where}
    for name, fn in cases.items():
        fn()  # load or compile, and warm the caches
        ts = []
        for _ in range(repeats):
            t = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t)
        out[name] = statistics.median(ts)
    print("RESULT " + json.dumps(out))


def _run(python: str, repeats: int, env: dict[str, str]) -> dict:
    p = subprocess.run([python, str(Path(__file__).resolve()), "--worker", "--repeats", str(repeats)],
                       capture_output=True, text=True, env=env, check=True, timeout=3600, cwd=tempfile.gettempdir())
    line = next(x for x in p.stdout.splitlines() if x.startswith("RESULT "))
    return json.loads(line[7:])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worker", action="store_true")
    ap.add_argument("--before")
    ap.add_argument("--after")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", default="tools/results/bench_chain_kernel.md")
    args = ap.parse_args()
    if args.worker:
        worker(args.repeats)
        return
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    envs = {"before": {**env, "NUMBA_CACHE_DIR": str(Path(tempfile.gettempdir()) / "bench_chain_kernel_before")},
            "after": env}
    pythons = {"before": args.before, "after": args.after}
    runs: dict[str, list[dict]] = {"before": [], "after": []}
    for r in range(args.rounds):
        for side in (("before", "after") if r % 2 == 0 else ("after", "before")):
            t = time.perf_counter()
            runs[side].append(_run(pythons[side], args.repeats, envs[side]))
            print(f"round {r + 1} {side}: {time.perf_counter() - t:.0f} s", file=sys.stderr, flush=True)
    names = [k for k in runs["after"][0] if k != "kr16kin"]
    lines = ["# Chain kernel before/after (`tools/bench_chain_kernel.py`)", "",
             f"before: {runs['before'][0]['kr16kin']}; after: {runs['after'][0]['kr16kin']}", "",
             f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, shared with other engineers' "
             f"test runs (timings noisy); one thread; {args.rounds} rounds of alternating processes, "
             f"{args.repeats} calls each; medians.", "",
             "| case | before [ms] | after [ms] | after/before | spread before | spread after |",
             "|---|---:|---:|---:|---:|---:|"]
    for n in names:
        b = [x[n] * 1e3 for x in runs["before"]]
        a = [x[n] * 1e3 for x in runs["after"]]
        mb, ma = statistics.median(b), statistics.median(a)
        lines.append(f"| {n} | {mb:.3g} | {ma:.3g} | {ma / mb:.3f} | {min(b):.3g}-{max(b):.3g} | "
                     f"{min(a):.3g}-{max(a):.3g} |")
    text = "\n".join(lines) + "\n"
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
