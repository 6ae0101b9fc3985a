"""Closed-form IK benchmark: kr16kin's analytic solver side by side with eaik and ssik, one run.

For every arm of :data:`ARMS` (add one with a line there), with a tool frame on the flange:

* single pose: microseconds per call of ``robot.ik(T)`` (validation, every in-limit winding,
  residuals, labels, the :class:`~kr16kin.ik.IKResult` object: its solutions a view of the buffer the
  compiled call filled, its other fields made on first read),
  the same with ``solutions`` read and with every field read (beside eaik with its ``Q`` read), of the
  solver behind it on an
  already validated target, of ``eaik.Robot.calculate_IK(T)`` (C++ via pybind11) and of
  ``ssik.Manipulator.solve(T)`` (limits and windings); and out of reach (the empty result, with and
  without reading its message, which is worded on first read), beside eaik on the same poses;
* batched, ``N`` poses: microseconds per pose of ``robot.ik_batch(T)`` (validation, tool frame,
  the 8 branches, in-limit representatives, masks and the residual of every branch) on 1, 2 and
  the default threads (:func:`kr16kin.set_num_threads`) and of eaik's ``calculate_IK_batched``
  with 1, 2 and its default 4 worker threads (``eaik.IK_Robot.Robot.IK_batched``; ssik has no
  batched call);
* the load-time checks of the family (``robot.family.check_time_s``: derivation, check 8, check 9);
* mean solutions per pose of each.

Every timing is the median over ``--repeats`` interleaved repeats (each repeat runs every
contender once, in turn, so that machine load hits all of them alike); with ``--cpu`` the
single-pose loops are timed by the thread's CPU time (other work on a shared machine not counted). Ratios are against
the targets of issue 3: batched at most 1/3 of eaik's batched time per pose (both on 1
thread), single pose within 3x of eaik's single call; of issue 12: ``ik_batch`` within
1.3 us per pose on the KR 16-2 with the residual in the kernel, load-time checks under 50 ms; and
of issue 31: single-pose ``robot.ik`` (limits and windings), its solutions read, at most 1.5x eaik's single call, UR5
``ik_batch`` at most 0.35x eaik's batched call with its default workers.

    python tools/bench_ik.py [--arm kr16|ur5] [--n 100000] [--single 2000] [--repeats 9] [--cpu] [--out tools/results/bench_ik.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from importlib.metadata import version
from pathlib import Path
from typing import Any, Callable

import numpy as np

from kr16kin import Robot
from kr16kin.ik.closed_form.solver import _LABELS
from kr16kin.ik.registry import solver_for
from kr16kin.parallel import get_num_threads, set_num_threads
from kr16kin.poses import as_pose

ROOT = Path(__file__).resolve().parent.parent

#: Tool frame used for every arm: 0.25 m out along the flange z, a little off axis, turned 90 deg.
TOOL = np.array([[0.0, -1.0, 0.0, 0.02], [1.0, 0.0, 0.0, -0.01], [0.0, 0.0, 1.0, 0.25], [0.0, 0.0, 0.0, 1.0]])


def eaik_from_robot(robot: Robot) -> Any:
    """An ``eaik`` robot with the same kinematics as ``robot`` (joint axes and offsets at q = 0,
    TCP including the tool frame), built from the Pinocchio model."""
    import eaik.pybindings.EAIK as E
    origins, H = robot.axis_lines()
    T0 = robot.fk(np.zeros(robot.dof))
    P = np.diff(np.vstack([np.zeros(3), origins, T0[:3, 3]]), axis=0)
    return E.Robot(H.T, P.T, T0[:3, :3], [], True)


def ssik_from_robot(robot: Robot) -> Any:
    """An ``ssik`` manipulator from the robot's URDF (flange frame: the tool is applied to targets)."""
    import ssik

    try:
        return ssik.Manipulator.from_urdf(str(robot.urdf_path), base=robot.base_link, ee=robot.tip_link)
    except ValueError:  # ssik wants the first moving link's parent (KR 16-2: base_link, fixed to base)
        return ssik.Manipulator.from_urdf(str(robot.urdf_path), ee=robot.tip_link)


def ur5() -> Robot:
    """example-robot-data's UR5 (version 6 installs data only: found through its file list)."""
    from importlib.metadata import distribution

    dist = distribution("example-robot-data")
    return Robot.from_urdf(next(dist.locate_file(f) for f in dist.files or () if f.name == "ur5_robot.urdf"))


#: (key for ``--arm``, label, robot factory, eaik factory); the robot factory returns the arm without tool.
ARMS: list[tuple[str, str, Callable[[], Robot], Callable[[Robot], Any]]] = [
    ("kr16", "KUKA KR 16-2", Robot.kr16, eaik_from_robot),
    ("ur5", "Universal Robots UR5 (example-robot-data; UR family, joints +-360 deg)", ur5, eaik_from_robot),
]

#: eaik's default number of worker threads (``eaik.IK_Robot.Robot.IK_batched(pose_batch, num_worker_threads=4)``).
EAIK_DEFAULT_WORKERS = 4


def _median_us(samples: list[float], count: int) -> float:
    return statistics.median(samples) / count * 1e6


def bench_arm(robot: Robot, eaik_robot_factory: Callable[[Robot], Any], n: int, *, n_single: int = 2000,
              n_ssik: int = 200, repeats: int = 5, seed: int = 0,
              ssik_factory: Callable[[Robot], Any] | None = ssik_from_robot, cpu: bool = False) -> dict[str, Any]:
    """Time one arm (``robot`` without tool; the tool frame :data:`TOOL` is added here); with ``cpu``
    the single-pose loops by the thread's CPU time (the batched calls, on threads, by wall time).

    Returns a dict of medians [us per pose] and mean solutions per pose.
    """
    tooled = robot.with_tool(TOOL)
    er = eaik_robot_factory(tooled)
    sk = ssik_factory(robot) if ssik_factory else None
    rng = np.random.default_rng(seed)
    Q = rng.uniform(robot.lower, robot.upper, (n, robot.dof))
    T = tooled.fk_batch(Q)  # TCP targets, all reachable and in limits
    T_list = list(T)  # eaik's batched call takes a list of 4x4 arrays: built outside its timing
    Ts = T[:n_single]
    T_flange = Ts[:n_ssik] @ np.linalg.inv(TOOL)  # ssik solves for the flange
    T_far = Ts.copy()
    T_far[:, :3, 3] = T_far[:, :3, 3] * 3.0 + 1.0  # out of reach: the empty result and its message
    solver = solver_for(tooled, "analytic")
    tooled.ik(T[0]), tooled.ik_batch(T[:10]), er.calculate_IK(T[0])  # warm-up (compiled kernels load)
    clock = time.thread_time if cpu else time.perf_counter
    # Keep the run to minutes: an arm whose single call takes over 0.5 ms gets 1/10 of the poses (timed by
    # the same clock as the loops: on a loaded machine the wall time of 20 calls says little).
    t0 = clock()
    for t in T[:20]:
        tooled.ik(t)
    if (clock() - t0) / 20 > 5e-4:
        n_single = max(20, n_single // 10)
        Ts = T[:n_single]
        T_far = T_far[:n_single]
    if sk is not None:
        sk.solve(T_flange[0])

    def loop(f: Callable[[Any], Any], poses: Any) -> float:
        t0 = clock()
        for t in poses:
            f(t)
        return clock() - t0

    def timed(f: Callable[[], Any]) -> float:
        t0 = time.perf_counter()
        f()
        return time.perf_counter() - t0

    def on_threads(k: int | None, f: Callable[[], float]) -> Callable[[], float]:
        def run() -> float:
            set_num_threads(k)
            try:
                return f()
            finally:
                set_num_threads(None)
        return run

    def ik_cold(t: Any) -> Any:  # as if every pose had a label sequence never seen before (labels read)
        _LABELS.clear()
        return tooled.ik(t).branches

    def ik_read(t: Any) -> Any:  # every field made and read (robot.ik makes them on first read)
        r = tooled.ik(t)
        return (r.solutions, r.branches, r.position_residuals, r.orientation_residuals, r.within_limits, r.singular,
                r.info)

    def eaik_read(t: Any) -> Any:  # eaik's solutions read (pybind11 converts them on access)
        r = er.calculate_IK(t)
        return r.Q, r.is_LS

    # a stream of poses never solved before: each repeat its own n_single poses, the cache emptied at the start
    fresh = iter(tooled.fk_batch(rng.uniform(robot.lower, robot.upper, (repeats * n_single, robot.dof)))
                 .reshape(repeats, n_single, 4, 4))

    def ik_fresh() -> float:
        poses = next(fresh)
        _LABELS.clear()
        return loop(lambda t: tooled.ik(t).branches, poses)

    s: dict[str, list[float]] = {k: [] for k in ("ik", "ik_read", "eaik_read", "ik_sol", "ik_fresh", "ik_cold", "ik_raw",
                                                 "solve", "as_pose", "eaik", "ssik",
                                                 "ik_far", "ik_far_msg", "eaik_far",
                                                 "batch", "batch2", "solve_batch", "eaik_b1", "eaik_b2", "eaik_bd", "batchd")}
    runs: list[tuple[str, Callable[[], float]]] = [
        ("ik", lambda: loop(tooled.ik, Ts)),
        ("ik_sol", lambda: loop(lambda t: tooled.ik(t).solutions, Ts)),
        ("ik_read", lambda: loop(ik_read, Ts)),
        ("eaik_read", lambda: loop(eaik_read, Ts)),
        ("ik_fresh", ik_fresh),
        ("ik_cold", lambda: loop(ik_cold, Ts)),
        ("ik_raw", lambda: loop(lambda t: tooled.ik(t, limits=False), Ts)),
        ("solve", lambda: loop(solver.solve, Ts)),
        ("as_pose", lambda: loop(as_pose, Ts)),
        ("eaik", lambda: loop(er.calculate_IK, Ts)),
        ("ik_far", lambda: loop(tooled.ik, T_far)),
        ("ik_far_msg", lambda: loop(lambda t: tooled.ik(t).message, T_far)),
        ("eaik_far", lambda: loop(er.calculate_IK, T_far)),
        ("batch", on_threads(1, lambda: timed(lambda: tooled.ik_batch(T)))),
        ("batch2", on_threads(2, lambda: timed(lambda: tooled.ik_batch(T)))),
        ("batchd", on_threads(None, lambda: timed(lambda: tooled.ik_batch(T)))),
        ("solve_batch", on_threads(1, lambda: timed(lambda: solver.solve_batch(T)))),
        ("eaik_b1", lambda: timed(lambda: er.calculate_IK_batched(T_list, 1))),
        ("eaik_b2", lambda: timed(lambda: er.calculate_IK_batched(T_list, 2))),
        ("eaik_bd", lambda: timed(lambda: er.calculate_IK_batched(T_list, EAIK_DEFAULT_WORKERS))),
    ]
    if sk is not None:
        runs.append(("ssik", lambda: loop(sk.solve, T_flange)))
    for rep in range(repeats):  # every contender once per repeat, the order rotated (no position bias)
        for name, run in runs[rep % len(runs):] + runs[:rep % len(runs)]:
            s[name].append(run())

    # distinct label sequences among the single-pose targets (the label cache's size after one pass)
    _LABELS.clear()
    for t in Ts:
        tooled.ik(t).branches
    n_label_seqs = len(_LABELS)
    # solutions per pose (outside the timings)
    ours = np.mean([len(tooled.ik(t)) for t in Ts])
    b = tooled.ik_batch(T)
    eaik_n = np.mean([int(np.sum(~np.asarray(e.is_LS, bool))) for e in er.calculate_IK_batched(T_list[:n_single], 1)])
    out = {
        "n": n, "n_single": n_single, "n_ssik": n_ssik, "repeats": repeats, "label_seqs": n_label_seqs,
        "ik_us": _median_us(s["ik"], n_single), "ik_sol_us": _median_us(s["ik_sol"], n_single),
        "ik_read_us": _median_us(s["ik_read"], n_single), "eaik_read_us": _median_us(s["eaik_read"], n_single),
        "ik_cold_us": _median_us(s["ik_cold"], n_single),
        "ik_fresh_us": _median_us(s["ik_fresh"], n_single), "ik_raw_us": _median_us(s["ik_raw"], n_single),
        "sols_ik_raw": float(np.mean([len(tooled.ik(t, limits=False)) for t in Ts])), "solve_us": _median_us(s["solve"], n_single),
        "as_pose_us": _median_us(s["as_pose"], n_single), "eaik_us": _median_us(s["eaik"], n_single),
        "ik_far_us": _median_us(s["ik_far"], n_single), "ik_far_msg_us": _median_us(s["ik_far_msg"], n_single),
        "eaik_far_us": _median_us(s["eaik_far"], n_single),
        "far_empty": float(np.mean([len(tooled.ik(t)) == 0 for t in T_far])),
        "batch_us": _median_us(s["batch"], n), "batch2_us": _median_us(s["batch2"], n),
        "check_ms": robot.family.check_time_s * 1e3, "family": robot.family.describe(),
        "solve_batch_us": _median_us(s["solve_batch"], n),
        "eaik_b1_us": _median_us(s["eaik_b1"], n), "eaik_b2_us": _median_us(s["eaik_b2"], n),
        "eaik_bd_us": _median_us(s["eaik_bd"], n), "batchd_us": _median_us(s["batchd"], n),
        "threads_default": get_num_threads(),
        "sols_ik": float(ours), "sols_batch_valid": float(b.valid.sum(1).mean()),
        "sols_batch_in_limits": float(b.within_limits.sum(1).mean()), "sols_eaik": float(eaik_n),
    }
    if sk is not None:
        out["ssik_us"] = _median_us(s["ssik"], n_ssik)
        out["sols_ssik"] = float(np.mean([len(sk.solve(t)) for t in T_flange]))
    return out


def machine_line() -> str:
    """The machine, its load at the end of the run, and the versions measured."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return (f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
            f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (shared machine) at the end of the run "
            f"({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}). kr16kin {version('kr16kin')}, numpy "
            f"{np.__version__}, numba {version('numba')}, eaik {version('eaik')}, ssik {version('ssik')}.")


def report(rows: list[tuple[str, str, dict[str, Any]]], cpu: bool = False) -> str:
    lines = [
        "# bench_ik: closed-form IK, kr16kin vs eaik and ssik",
        "",
        "Medians over interleaved repeats, microseconds per pose; targets with a tool frame on the flange; "
        + ("single-pose calls timed by the thread's CPU time (`--cpu`: the shared machine's other work not counted), "
           "batched calls by wall time; " if cpu else "wall time; ")
        + f"`python tools/bench_ik.py{' --cpu' if cpu else ''}` reproduces this file (`--arm ur5` one section).",
        "",
    ]
    for key, label, r in rows:
        first = key == "kr16"
        ssik_us = f"{r['ssik_us']:.1f}" if "ssik_us" in r else "n/a"
        ssik_sols = f"{r['sols_ssik']:.2f}" if "sols_ssik" in r else "n/a"
        ratio_b = r["batch_us"] / r["eaik_b1_us"]
        ratio_s = r["ik_us"] / r["eaik_us"]
        lines += [
            f"## {label}",
            "",
            r["machine"],
            "",
            f"Family: {r['family']}.",
            "",
            f"Single pose: {r['n_single']} poses ({r['n_ssik']} for ssik) x {r['repeats']} repeats. "
            f"Batched: N = {r['n']} x {r['repeats']} repeats.",
            "",
            "| call | us per pose | solutions per pose |",
            "| --- | ---: | ---: |",
            f"| `robot.ik(T)`: validated target, every in-limit winding, IKResult (solutions a view of the buffer the "
            f"compiled call filled, the other fields made on first read) | "
            f"{r['ik_us']:.1f} | {r['sols_ik']:.2f} |",
            f"| `robot.ik(T).solutions` | {r['ik_sol_us']:.1f} | |",
            f"| `robot.ik(T)`, every field read (solutions, branches, residuals, limit and singular flags, info) | "
            f"{r['ik_read_us']:.1f} | |",
            f"| `robot.ik(T).branches` on a stream of poses never solved before (label cache empty at its start; the "
            f"{r['n_single']} poses give {r['label_seqs']} distinct label sequences) | {r['ik_fresh_us']:.1f} | |",
            f"| `robot.ik(T).branches` with the label cache cleared before each call (worst case: no label sequence "
            f"seen before) | {r['ik_cold_us']:.1f} | |",
            f"| the solver on a validated target (`AnalyticSolver.solve`) | {r['solve_us']:.1f} | |",
            f"| `kr16kin.poses.as_pose` alone (robot.ik checks the target in the compiled call) | {r['as_pose_us']:.1f} | |",
            f"| `robot.ik(T, limits=False)`: the geometric branches only, as eaik | {r['ik_raw_us']:.1f} | "
            f"{r['sols_ik_raw']:.2f} |",
            f"| eaik `calculate_IK(T)` (C++, pybind11; raw branches) | {r['eaik_us']:.1f} | {r['sols_eaik']:.2f} |",
            f"| eaik `calculate_IK(T)`, its `Q` and `is_LS` read | {r['eaik_read_us']:.1f} | |",
            f"| `robot.ik(T)` out of reach (positions x 3 + 1 m; {100 * r['far_empty']:.0f}% empty): the empty "
            f"result, its message not read | {r['ik_far_us']:.1f} | |",
            f"| the same, the message read (worded on first read) | {r['ik_far_msg_us']:.1f} | |",
            f"| eaik `calculate_IK(T)` on the same poses | {r['eaik_far_us']:.1f} | |",
            f"| ssik `solve(T)` (limits and windings) | {ssik_us} | {ssik_sols} |",
            f"| `robot.ik_batch(T)`: validation, tool frame, 8 branches, in-limit representatives, masks | "
            f"{r['batch_us']:.2f} | {r['sols_batch_valid']:.2f} branches, {r['sols_batch_in_limits']:.2f} in limits |",
            f"| the same on 2 threads (`kr16kin.set_num_threads(2)`) | {r['batch2_us']:.2f} | |",
            f"| the same with the default threads ({r['threads_default']} here) | {r['batchd_us']:.2f} | |",
            f"| of which the solver on validated targets (`AnalyticSolver.solve_batch`), 1 thread | "
            f"{r['solve_batch_us']:.2f} | |",
            f"| eaik `calculate_IK_batched`, 1 thread | {r['eaik_b1_us']:.2f} | |",
            f"| eaik `calculate_IK_batched`, 2 threads | {r['eaik_b2_us']:.2f} | |",
            f"| eaik `calculate_IK_batched`, its default {EAIK_DEFAULT_WORKERS} worker threads | {r['eaik_bd_us']:.2f} | |",
            "",
            "| target (issue 3) | measured | met |" if first else
            "| issue 3's targets (set for the KR 16-2), applied to this arm | measured | met |",
            "| --- | ---: | :---: |",
            f"| load-time family checks (derivation, check 8, check 9) < 50 ms | {r['check_ms']:.1f} ms | "
            f"{'yes' if r['check_ms'] < 50 else 'no'} |",
            *([f"| `ik_batch` (1 thread, residual in the kernel) <= 1.3 us per pose (issue 12) | {r['batch_us']:.2f} | "
               f"{'yes' if r['batch_us'] <= 1.3 else 'no'} |"] if first else []),
            f"| batched <= 1/3 of eaik batched (1 thread) per pose | {ratio_b:.2f} of eaik "
            f"({r['eaik_b1_us'] / r['batch_us']:.1f}x faster) | {'yes' if ratio_b <= 1 / 3 else 'no'} |",
            f"| batched solver call (validated targets) vs eaik batched, 1 thread | "
            f"{r['solve_batch_us'] / r['eaik_b1_us']:.2f} of eaik | |",
            f"| batched vs eaik batched, both on 2 threads | {r['batch2_us'] / r['eaik_b2_us']:.2f} of eaik | |",
            f"| batched (1 thread) <= 0.35 of eaik batched with its default {EAIK_DEFAULT_WORKERS} workers (issue 31) | "
            f"{r['batch_us'] / r['eaik_bd_us']:.2f} of eaik | {'yes' if r['batch_us'] / r['eaik_bd_us'] <= 0.35 else 'no'} |",
            f"| the same, both with their default threads ({r['threads_default']} and {EAIK_DEFAULT_WORKERS} workers) | "
            f"{r['batchd_us'] / r['eaik_bd_us']:.2f} of eaik | {'yes' if r['batchd_us'] / r['eaik_bd_us'] <= 0.35 else 'no'} |",
            f"| single `robot.ik` within 3x of eaik single | {ratio_s:.2f}x eaik | {'yes' if ratio_s <= 3 else 'no'} |",
            f"| single `robot.ik` (limits and windings) <= 1.5x eaik single (issue 31) | {ratio_s:.2f}x eaik | "
            f"{'yes' if ratio_s <= 1.5 else 'no'} |",
            f"| the same with its solutions read (`robot.ik(T).solutions`) <= 1.5x eaik single (issue 31, the solutions "
            f"used) | {r['ik_sol_us'] / r['eaik_us']:.2f}x eaik | {'yes' if r['ik_sol_us'] / r['eaik_us'] <= 1.5 else 'no'} |",
            f"| the same, every field read, vs eaik with its solutions read | "
            f"{r['ik_read_us'] / r['eaik_read_us']:.2f}x eaik | |",
            f"| single `robot.ik` out of reach, message read, vs eaik on the same poses | "
            f"{r['ik_far_msg_us'] / r['eaik_far_us']:.2f}x eaik | |",
            f"| the same on a stream of poses never solved before | {r['ik_fresh_us'] / r['eaik_us']:.2f}x eaik | "
            f"{'yes' if r['ik_fresh_us'] / r['eaik_us'] <= 3 else 'no'} |",
            f"| the same, label cache cleared before each call (worst case) | {r['ik_cold_us'] / r['eaik_us']:.2f}x eaik "
            f"| |",
            f"| single solver call (validated target) within 3x of eaik | {r['solve_us'] / r['eaik_us']:.2f}x eaik "
            f"| {'yes' if r['solve_us'] / r['eaik_us'] <= 3 else 'no'} |",
            f"| single `robot.ik(T, limits=False)` (same branches as eaik) within 3x of eaik | "
            f"{r['ik_raw_us'] / r['eaik_us']:.2f}x eaik | {'yes' if r['ik_raw_us'] / r['eaik_us'] <= 3 else 'no'} |",
            "",
        ]
    lines += [
        "Notes: eaik returns the raw geometric branches (no joint limits, no windings, no residuals, no labels); "
        "ssik and `robot.ik` return every in-limit solution including the extra windings of joints whose range "
        "exceeds 360 deg (A1, A4, A6 on the KR 16-2; all but the elbow on the UR5: up to 8 x 2^5 = 256), hence more "
        "solutions per pose. "
        "`robot.ik_batch` keeps 8 fixed slots (one representative each). "
        "`robot.ik` keeps the tuples of branch labels it has built, keyed by the pose's label codes (the same "
        "sequences recur, see the count in the stream row); every repeat after the first finds them, hence the "
        "stream and worst-case rows.",
        "",
    ]
    return "\n".join(lines)


def _sections(text: str) -> dict[str, str]:
    """``text`` (a report) cut into its head, one section per arm (by label) and the notes."""
    head, _, rest = text.partition("\n## ")
    body, _, notes = rest.rpartition("\nNotes: ")
    out = {"head": head + "\n", "notes": "Notes: " + notes}
    for part in body.split("\n## "):
        label = part.split("\n", 1)[0]
        out[label] = "## " + part + "\n"
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000, help="poses of the batched timing")
    ap.add_argument("--single", type=int, default=2000, help="poses of the single-pose timings")
    ap.add_argument("--ssik", type=int, default=200, help="poses of the ssik timing (it is slower)")
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--out", type=Path, default=ROOT / "tools" / "results" / "bench_ik.md")
    ap.add_argument("--arm", choices=[a[0] for a in ARMS], action="append",
                    help="measure only this arm (repeatable); the other arms' sections of --out are kept")
    ap.add_argument("--cpu", action="store_true", help="time single-pose loops by the thread's CPU time")
    args = ap.parse_args()
    rows = []
    for key, label, factory, eaik_factory in ARMS:
        if args.arm and key not in args.arm:
            continue
        r = bench_arm(factory(), eaik_factory, args.n, n_single=args.single, n_ssik=args.ssik, repeats=args.repeats,
                      cpu=args.cpu)
        r["machine"] = machine_line()
        rows.append((key, label, r))
        print(label, {k: round(v, 3) if isinstance(v, float) else v for k, v in r.items()}, flush=True)
    text = report(rows, args.cpu)
    if args.arm and args.out.exists():  # keep the sections of the arms not measured now
        new = _sections(text)
        old = _sections(args.out.read_text())
        text = new["head"] + "".join(new.get(label, old.get(label, "")) for _, label, _, _ in ARMS) + new["notes"]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
