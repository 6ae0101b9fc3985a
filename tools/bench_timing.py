"""Benchmark: the time-optimal timing of the demo's paths per branch, its cost, and the KRL round trip.

1. For the demo's line and arc (21 accuracy points) and every complete branch, with the rated
   16 kg payload and the default limits (:func:`kr16kin.motion.limits.joint_limits`): the cycle
   time with the paper's velocity scaling (:func:`kr16kin.motion.timing.velocity_scaled`), the
   time-optimal one (:func:`kr16kin.motion.timing.time_optimal`), the gain, which limits bind, and
   the time to compute it (median of repeats, toppra imported beforehand). Peer in the same run:
   toppra used as its documentation shows (``SplineInterpolator`` through the knots at arc length,
   ``propose_gridpoints``, the same three constraints with the same RNEA, ``compute_trajectory``),
   its duration checked on the same dense grid.
2. The same with the acceleration guard lifted (1000 rad/s^2), where the torques bind: payload 0
   against 16 kg.
3. Discretisation: the duration against the number of TOPP-RA stages on one branch.
4. KRL: 10^4 random in-limit configurations through E6POS text (float32 REALs) and back: position
   and orientation error of the text, ``ik_kuka`` exactness and time per call.

Writes ``tools/results/bench_timing.md``.

    python tools/bench_timing.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import logging
import platform
from pathlib import Path

import numpy as np
import pinocchio as pin
import toppra as ta
import toppra.algorithm
import toppra.constraint

import bench_fk  # tools/ is on sys.path when a tool runs as a script
from kr16kin import Robot
from kr16kin.dynamics import RATED_PAYLOAD, Payload, model_with_payload
from kr16kin.export.krl import e6pos, real
from kr16kin.ik.result import label_branches
from kr16kin.motion.limits import joint_limits, limit_ratios
from kr16kin.motion.timing import DEFAULT_GRIDPOINTS, time_optimal, velocity_scaled
from kr16kin.motion.tracking import track_path
from kr16kin.poses import from_kuka, orientation_distance, to_kuka
from kr16kin.study.demo import HOME, demo_paths

RESULTS = Path(__file__).parent / "results" / "bench_timing.md"


def median_time(fn, repeats: int) -> float:
    fn()  # warm-up
    return bench_fk.median_time(fn, repeats)


def toppra_plain(robot, q, s, payload, limits, gridpoints=None):
    """toppra as its examples use it (the peer): a cubic spline through the knots, its gridpoints
    (``propose_gridpoints``) or ``gridpoints`` uniform stages."""
    path = ta.SplineInterpolator(s, q)
    model = model_with_payload(robot, payload)
    data = model.createData()
    cons = [ta.constraint.JointVelocityConstraint(np.column_stack([-limits.velocity, limits.velocity])),
            ta.constraint.JointAccelerationConstraint(np.column_stack([-limits.acceleration, limits.acceleration])),
            ta.constraint.JointTorqueConstraint(lambda a, b, c: pin.rnea(model, data, a, b, c),
                                                np.column_stack([-limits.effort, limits.effort]), np.zeros(6),
                                                discretization_scheme=ta.constraint.DiscretizationType.Interpolation)]
    grid = None if gridpoints is None else np.linspace(s[0], s[-1], gridpoints + 1)
    return ta.algorithm.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel").compute_trajectory(0, 0)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    R = args.repeats
    robot = Robot.kr16()
    logging.getLogger("toppra").setLevel(logging.WARNING)
    limits = joint_limits(robot)
    lines = ["# bench_timing: time-optimal timing of the demo's paths, per branch", "",
             (f"KR 16-2, 21 accuracy points, payload {RATED_PAYLOAD.mass:g} kg, default limits (URDF speeds and "
              f"efforts, acceleration = speed / 0.1 s); medians of {R} repeats; {platform.processor() or 'cpu'}, "
              "shared 2-core machine (times are upper bounds)."), "",
             "## 1. Cycle time per branch: velocity scaling (paper) vs time-optimal", "",
             ("| path | branch | velocity-scaled s | within limits | time-optimal s | gain | binding | compute | "
              f"toppra plain: s, compute | toppra plain, {DEFAULT_GRIDPOINTS} stages | ratios |"),
             "|---|---|---:|---|---:|---:|---|---:|---:|---:|---:|"]
    torque_rows = []
    for name, path in demo_paths(robot).items():
        tr = track_path(robot, path, 21, q_start=HOME)
        for b in (b for b in tr.branches if b.complete):
            vs = velocity_scaled(robot, b.q, u_knots=tr.s, payload=RATED_PAYLOAD)
            to = time_optimal(robot, b.q, u_knots=tr.s, payload=RATED_PAYLOAD)
            t_ours = median_time(lambda: time_optimal(robot, b.q, u_knots=tr.s, payload=RATED_PAYLOAD), R)
            plain = toppra_plain(robot, b.q, tr.s, RATED_PAYLOAD, limits)
            t_plain = median_time(lambda: toppra_plain(robot, b.q, tr.s, RATED_PAYLOAD, limits), R)
            t_same = median_time(lambda: toppra_plain(robot, b.q, tr.s, RATED_PAYLOAD, limits, DEFAULT_GRIDPOINTS), R)
            tt = np.linspace(0, plain.duration, 5001)
            pr = limit_ratios(robot, plain(tt), plain(tt, 1), plain(tt, 2), limits, RATED_PAYLOAD)
            ok = "yes" if vs.feasible else f"no (x{vs.stretch:.3f}: {vs.trajectory.duration:.3f} s)"
            lines.append(f"| {name} | {b.index} {b.name} | {vs.paper.duration:.3f} | {ok} | {to.duration:.3f} | "
                         f"{(1 - to.duration / vs.trajectory.duration) * 100:.1f} % | {', '.join(to.ratios.binding())} | "
                         f"{t_ours * 1e3:.0f} ms | {plain.duration:.3f} s (peak ratio {pr.peak:.3f}), "
                         f"{t_plain * 1e3:.0f} ms | {t_same * 1e3:.0f} ms | {t_ours / t_plain:.2f} / "
                         f"{t_ours / t_same:.2f} |")
            fast = {}
            for m in (0.0, RATED_PAYLOAD.mass):
                p = Payload(m, RATED_PAYLOAD.com, RATED_PAYLOAD.inertia * m / RATED_PAYLOAD.mass)
                fast[m] = time_optimal(robot, b.q, u_knots=tr.s, payload=p, acceleration_limits=1e3)
            torque_rows.append(f"| {name} | {b.index} {b.name} | {fast[0.0].duration:.3f} | "
                               f"{fast[RATED_PAYLOAD.mass].duration:.3f} | "
                               f"{(fast[RATED_PAYLOAD.mass].duration / fast[0.0].duration - 1) * 100:.1f} % | "
                               f"{', '.join(fast[RATED_PAYLOAD.mass].ratios.binding())} |")
        if name == "arc":
            b = next(b for b in tr.branches if b.name == "back/down/noflip")
            conv = [(n, time_optimal(robot, b.q, u_knots=tr.s, payload=RATED_PAYLOAD, gridpoints=n))
                    for n in (50, 100, 200, 400, 800, 1600)]
    lines += ["", ("'within limits': the paper's timing checked on 4001 samples against the same acceleration and "
                   "torque limits; the gain is against its feasible (stretched) duration. 'toppra plain' is the peer: "
                   "its own cubic spline through the knots, its own grid; 'peak ratio' its largest ratio to a limit "
                   "on 5001 samples (> 1: a limit exceeded between its grid points; ours are within on the dense "
                   "check by construction). 'ratios': our compute time / the peer's, with its grid and with ours (the rest is "
                   "our dense check and curve evaluation)."), "",
              "## 2. Torques binding (acceleration guard at 1000 rad/s^2): payload 0 vs 16 kg", "",
              "| path | branch | 0 kg s | 16 kg s | longer by | binding at 16 kg |", "|---|---|---:|---:|---:|---|",
              *torque_rows, "", "## 3. Duration against the number of TOPP-RA stages (arc, back/down/noflip)", "",
              "| stages | duration s | stretch | compute |", "|---:|---:|---:|---:|"]
    lines += [f"| {n} | {t.duration:.5f} | {t.stretch:.5f} | {t.compute_time_s * 1e3:.0f} ms |" for n, t in conv]
    rng = np.random.default_rng(0)
    Q = rng.uniform(robot.lower, robot.upper, (10_000, 6))
    pos_err, ori_err, q_err = [], [], []
    T = robot.fk(Q)
    for q, Tk, p in zip(Q, T, e6pos(robot, Q)):
        text = {c: float(real(p[c])) for c in "XYZABC"}
        Tt = from_kuka(*(text[c] for c in "XYZABC"))
        pos_err.append(np.linalg.norm(Tt[:3, 3] - Tk[:3, 3]) * 1000)
        ori_err.append(np.degrees(orientation_distance(Tt, Tk)))
    labels = label_branches(robot, Q)
    X = [to_kuka(Tk) for Tk in T]
    for q, x, b in zip(Q, X, labels):
        q_err.append(np.abs(robot.ik_kuka(*x, b.status, b.turn).solutions[0] - q).max())
    t_k = median_time(lambda: [robot.ik_kuka(*x, b.status, b.turn) for x, b in zip(X[:200], labels[:200])], R) / 200
    lines += ["", "## 4. KRL text round trip and ik_kuka (10^4 random in-limit configurations, every winding)", "",
              "| quantity | max | median |", "|---|---:|---:|",
              f"| E6POS text (float32 REALs) vs FK: position | {max(pos_err):.2e} mm | {np.median(pos_err):.2e} mm |",
              f"| E6POS text vs FK: orientation | {max(ori_err):.2e} deg | {np.median(ori_err):.2e} deg |",
              f"| ik_kuka(FK(q), S, T) - q (double precision pose) | {max(q_err):.2e} rad | {np.median(q_err):.2e} rad |",
              f"| ik_kuka time per call | | {t_k * 1e6:.0f} us |", ""]
    RESULTS.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
