"""Benchmark: batched ``in_collision`` against a Python loop over ``pinocchio.computeCollisions``, in one run.

KR 16-2 in the demo cell (5 obstacles: floor, table, pillar, fence, fixture) plus its
self-collision pairs; N = 10^4 configurations uniform inside the joint limits (seed 0).
Rows, all on the same geometry and pairs (``kr16kin.collision.checker(robot, cell)``):

* the peer: a Python loop over ``pinocchio.computeCollisions(model, data, geom, gdata, q,
  True)`` (first contact stops each configuration) with Pinocchio's default GeometryData,
  as a user would write it, and the same loop with fresh GJK guesses (exact);
* ``robot.in_collision(Q, cell)``: validation, the numba sphere prefilter, the rest through
  coal's broad-phase pool (``computeCollisionsInParallel``, one thread);
* the parts: the broad-phase pool alone, Pinocchio's ``GeometryPool`` (no broad phase,
  every pair in C++), the prefilter alone (and what it settles);
* ``robot.in_collision(q, cell)`` called in a loop (the single-configuration API);
* the same for self-collision only.

Medians over interleaved repeats (every method once per round); the table goes to
``tools/results/bench_collision.md``. Every answer is compared with the exact one.

    python tools/bench_collision.py [--n 10000] [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

from kr16kin import Robot
from kr16kin.collision import checker
from kr16kin.scene import Scene
from kr16kin.selfcollision import _no_cached_guess
from kr16kin.study.cell import demo_cell

RESULTS = Path(__file__).parent / "results" / "bench_collision.md"


def _rows(robot: Robot, scene: Scene, Q: np.ndarray, loop_n: int, repeats: int) -> tuple[list, dict]:
    c = checker(robot, scene)
    model, gm = robot.model, c.geometry
    data, gd_default = model.createData(), gm.createData()
    gd_fresh = gm.createData()
    _no_cached_guess(gd_fresh)
    gpool = pin.GeometryPool(model, gm, 1)
    for g in gpool.getGeometryDatas():
        _no_cached_guess(g)
    QT = np.asfortranarray(Q.T)
    Ql = Q[:loop_n]
    c.pool, c.prefilter  # noqa: B018 - built before timing
    c.prefilter.classify(Q[:10])  # compile

    def loop(gd):
        return lambda: np.array([pin.computeCollisions(model, data, gm, gd, q, True) for q in Ql])

    methods = {
        "peer: Python loop over pinocchio.computeCollisions (default GeometryData)": (loop(gd_default), loop_n),
        "Python loop over pinocchio.computeCollisions, fresh GJK guesses (exact)": (loop(gd_fresh), loop_n),
        "kr16kin robot.in_collision(Q, scene), batched": (lambda: robot.in_collision(Q, scene), len(Q)),
        "  part: broad-phase pool alone (C++, AABB tree, 1 thread)":
            (lambda: c.batch(Q, prefilter=False), len(Q)),
        "  part: pinocchio.GeometryPool, every pair (C++, no broad phase)":
            (lambda: pin.computeCollisionsInParallel(1, gpool, QT, True), len(Q)),
        "  part: sphere prefilter alone (numba)": (lambda: c.prefilter.classify(Q), len(Q)),
        "kr16kin robot.in_collision(q, scene) in a Python loop": (lambda: [robot.in_collision(q, scene) for q in Ql],
                                                                  loop_n),
    }
    times: dict[str, list[float]] = {k: [] for k in methods}
    cpu: dict[str, list[float]] = {k: [] for k in methods}
    for _ in range(repeats):
        for k, (fn, n) in methods.items():
            t, c0 = time.perf_counter(), time.process_time()
            fn()
            times[k].append((time.perf_counter() - t) / n)
            cpu[k].append((time.process_time() - c0) / n)
    exact = c.batch(Q, prefilter=False)
    truth_loop = loop(gd_fresh)()
    answers = {
        "peer: Python loop over pinocchio.computeCollisions (default GeometryData)": loop(gd_default)(),
        "Python loop over pinocchio.computeCollisions, fresh GJK guesses (exact)": truth_loop,
        "kr16kin robot.in_collision(Q, scene), batched": robot.in_collision(Q, scene)[:loop_n],
        "  part: broad-phase pool alone (C++, AABB tree, 1 thread)": exact[:loop_n],
        "  part: pinocchio.GeometryPool, every pair (C++, no broad phase)":
            np.asarray(pin.computeCollisionsInParallel(1, gpool, QT, True), bool)[:loop_n],
        "kr16kin robot.in_collision(q, scene) in a Python loop": np.array([robot.in_collision(q, scene) for q in Ql]),
    }
    hit, free = c.prefilter.classify(Q)
    peer = float(np.median(times[next(iter(methods))]))
    peer_cpu = float(np.median(cpu[next(iter(methods))]))
    rows = []
    for k in methods:
        t, tc = float(np.median(times[k])), float(np.median(cpu[k]))
        wrong = int(np.sum(answers[k] != truth_loop)) if k in answers else None
        rows.append((k, 1e6 * t, peer / t, 1e6 * tc, peer_cpu / tc, wrong))
    stats = {"colliding": float(exact.mean()), "hit": float(hit.mean()), "free": float(free.mean()),
             "pairs": (c.n_scene_pairs, c.n_self_pairs), "batch_equals_exact": bool(np.array_equal(
                 robot.in_collision(Q, scene), exact))}
    return rows, stats


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--loop-n", type=int, default=5_000, help="configurations per loop repeat")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", DeprecationWarning)

    robot = Robot.kr16()
    Q = np.random.default_rng(0).uniform(robot.lower, robot.upper, size=(args.n, 6))
    cell = demo_cell()
    out = [
        "# Batched in_collision vs a Python loop over pinocchio.computeCollisions",
        "",
        f"KR 16-2, N = {args.n} random in-limit configurations (seed 0), median of {args.repeats} interleaved "
        f"repeats (loops timed on {args.loop_n} configurations). Python {platform.python_version()}, "
        f"pin {pin.__version__}, numpy {np.__version__}, {platform.machine()}, one thread, shared 2-core machine. "
        "'wrong' counts answers differing from the exact loop on the loop's configurations. Wall time is what a "
        "caller waits on this shared machine (other jobs running: load average "
        "LOADAVG at the end of the run); CPU time "
        "(time.process_time, one thread) is the work itself, the figure to compare with the 20 us target.",
    ]
    for title, scene in ((f"demo cell ({len(cell)} obstacles) + self-collision", cell),
                         ("self-collision only", Scene())):
        rows, st = _rows(robot, scene, Q, args.loop_n, args.repeats)
        out += ["", f"## {title}", "",
                f"Pairs checked: {st['pairs'][0]} robot-obstacle, {st['pairs'][1]} self. Colliding: "
                f"{100 * st['colliding']:.1f} % of the configurations. The prefilter settles "
                f"{100 * st['hit']:.1f} % as colliding and {100 * st['free']:.1f} % as free, leaving "
                f"{100 * (1 - st['hit'] - st['free']):.1f} % to coal. Batch equals the exact answer on all "
                f"{args.n}: {st['batch_equals_exact']}.",
                "", "| method | wall us / configuration | speed-up vs the peer loop | CPU us / configuration | "
                    "CPU speed-up | wrong |", "|---|---:|---:|---:|---:|---:|"]
        out += [f"| {k} | {us:.2f} | {ratio:.2f}x | {cus:.2f} | {cratio:.2f}x | {'' if w is None else w} |"
                for k, us, ratio, cus, cratio, w in rows]
    out[2] = out[2].replace("LOADAVG", " ".join(f"{x:.1f}" for x in os.getloadavg()))
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text("\n".join(out) + "\n")
    print("\n".join(out))


if __name__ == "__main__":
    main()
