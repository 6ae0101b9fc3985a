"""``kr16kin plan``: a collision-free joint path around a cell, timed, as CSV (and a KRL program).

``kr16kin plan --cell CELL.toml --start A1..A6 (--goal A1..A6 | --goal-pose X Y Z A B C [--s S] [--t T])
--out path.csv [--krl prog.src [--approx PCT | --approx-mm MM]] [--html page.html] [--clearance MM] [--time-limit S]
[--seed N] [--planner NAME]``

Degrees and millimetres: ``--start``/``--goal`` in degrees, ``--goal-pose`` KUKA XYZABC (mm, deg) of the
TCP in the robot's base frame; every free in-limit IK solution of it is a goal (``--s``/``--t``: only the
solutions with that KUKA Status/Turn). ``--clearance`` [mm]: closer counts as a collision.

The path (:func:`kr16kin.plan.plan`) is timed segment by segment, each straight joint segment from rest
to rest under the velocity, acceleration and torque limits with the payload (TOPP-RA,
:func:`kr16kin.motion.timing.time_optimal`): the timed motion stays on the checked segments. The CSV
holds one row per waypoint (``a1_deg .. a6_deg`` and the arrival time ``t_s``); ``--krl`` writes the
waypoints as ``PTP`` moves to E6AXIS points (:func:`kr16kin.export.krl.build_program`, ``motion="ptp"``),
each interior waypoint approximated (``C_PTP``, ``$APO.CPTP`` = ``--approx``, default :data:`DEFAULT_APPROX` %;
or ``C_DIS`` with ``--approx-mm``) as far as its blend is certified free (:func:`kr16kin.plan.approximate`:
halved down to an exact stop where it is not); ``--approx 0``: exact stops everywhere;
``--html`` the timed move animated in the cell, the tool's path drawn (:meth:`kr16kin.viz.Viewer.show_plan`).

Exit 0 with the path; exit 1 (no output file) with a one-line reason when there is none.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import Any

import numpy as np

from ..cell.scene import Scene
from ..dynamics import rated_payload
from ..errors import InfeasibleTimingError, InputError
from ..export.krl import build_program
from ..motion.segments import time_segments
from ..plan import approximate
from ..poses import from_kuka
from .common import add_output_args, add_robot_args, joint_values, load_robot
from .exits import NoResult
from .limits import number
from .outputs import OutputPlan
from .scene_option import millimetres

__all__ = ["DEFAULT_APPROX", "register"]

#: [%] ``--approx``: the ``$APO.CPTP`` asked at every corner of a written program.
DEFAULT_APPROX = 50


def percent(text: str) -> int:
    """argparse type of ``--approx``: a whole percent 0 .. 100 (``$APO.CPTP``)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole percent 0 .. 100 ($APO.CPTP), got {text!r}") from None
    if not (0 <= v <= 100 and v == int(v)):
        raise argparse.ArgumentTypeError(f"expected a whole percent 0 .. 100 ($APO.CPTP), got {text!r}")
    return int(v)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="a collision-free joint path around a cell (OMPL), timed; CSV and KRL")
    p.add_argument("--cell", required=True, metavar="CELL.toml", help="the cell (obstacles, robot mount)")
    p.add_argument("--start", required=True, nargs=6, type=float, metavar="A", help="start A1..A6 [deg]")
    goal = p.add_mutually_exclusive_group(required=True)
    goal.add_argument("--goal", nargs=6, type=float, metavar="A", help="goal A1..A6 [deg]")
    goal.add_argument("--goal-pose", nargs=6, type=float, metavar="V",
                      help="goal TCP pose X Y Z [mm] A B C [deg] in the robot's base frame: every free IK branch")
    p.add_argument("--s", type=int, metavar="S", help="with --goal-pose: only solutions of KUKA Status S (0..7)")
    p.add_argument("--t", type=int, metavar="T", help="with --goal-pose: only solutions of KUKA Turn T (0..63)")
    p.add_argument("--out", required=True, metavar="PATH.csv", help="the path: one row per waypoint")
    p.add_argument("--krl", metavar="PROG.src", help="also write a KRL program (.src and .dat)")
    apx = p.add_mutually_exclusive_group()
    apx.add_argument("--approx", type=percent, metavar="PCT",
                     help=f"--krl: approximate each waypoint by C_PTP with $APO.CPTP = PCT %% where the blend is "
                          f"certified free, less (halved) or an exact stop where it is not (default {DEFAULT_APPROX}; "
                          f"0: exact stops)")
    apx.add_argument("--approx-mm", type=millimetres, metavar="MM",
                     help="--krl: approximate by C_DIS with $APO.CDIS = MM mm instead, certified the same way")
    p.add_argument("--html", metavar="FILE", help="also write the move animated in the cell (one self-contained "
                                                   "HTML page, as kr16kin view)")
    p.add_argument("--clearance", type=millimetres, default=0.0, metavar="MM", help="clearance [mm] (default 0)")
    p.add_argument("--time-limit", type=float, default=1.0, metavar="S", help="planning time limit [s] (default 1)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    p.add_argument("--planner", choices=("rrtconnect", "rrtstar", "bitstar"), default="rrtconnect",
                   help="OMPL planner (default rrtconnect; rrtstar and bitstar use the whole time limit)")
    p.add_argument("--payload-kg", type=number(0.0, 1000.0), default=16.0,
                   help="payload mass [kg] for the timing (default the rated 16 kg; COM/inertia scaled from the rated payload)")
    p.add_argument("--verbose", action="store_true", help="OMPL's console log")
    add_robot_args(p)
    add_output_args(p)
    p.set_defaults(func=plan_command)


def _goal(robot: Any, args: argparse.Namespace) -> Any:
    if args.goal is not None:
        if args.s is not None or args.t is not None:
            raise InputError("--s and --t go with --goal-pose, not with --goal")
        return joint_values(robot, args.goal, deg=True, option="--goal", check_limits=True)
    v = np.asarray(args.goal_pose, dtype=float)
    if not np.all(np.isfinite(v)):
        raise InputError(f"--goal-pose needs 6 finite numbers (X Y Z mm, A B C deg), got {' '.join(map(str, v))}")
    T = from_kuka(v)
    if args.s is None and args.t is None:
        return T
    for flag, x, top in (("--s", args.s, 7), ("--t", args.t, 63)):
        if x is not None and not 0 <= x <= top:
            raise InputError(f"{flag} must be 0..{top}, got {x}")
    ik = robot.ik(T)
    keep = [q for q, b, w in zip(ik.solutions, ik.branches, ik.within_limits)
            if w and (args.s is None or b.status == args.s) and (args.t is None or b.turn == args.t)]
    if not keep:
        raise NoResult(f"no in-limit IK solution of the goal pose with S {args.s} T {args.t} "
                       f"({len(ik.solutions)} solutions in all{': ' + ik.message if ik.message else ''})")
    return keep


def _timing(robot: Any, P: np.ndarray, payload_kg: float) -> tuple[Any, str]:
    """The path timed segment by segment from rest to rest (None if it cannot be), and a summary line."""
    try:
        timed = time_segments(robot, P, payload=rated_payload(payload_kg))
    except InfeasibleTimingError as exc:
        return None, f"no timing within the torque limits: {exc}"
    return timed, timed.summary()


def plan_command(args: argparse.Namespace) -> int:
    robot = load_robot(args)
    scene = Scene.load(args.cell)
    start = joint_values(robot, args.start, deg=True, option="--start", check_limits=True)
    goal = _goal(robot, args)
    if not args.krl and (args.approx is not None or args.approx_mm is not None):
        raise InputError("--approx and --approx-mm set the approximation of the KRL program: they go with --krl")
    with OutputPlan([args.cell, args.urdf], no_clobber=args.no_clobber) as out:
        csv_file = out.file(args.out, "--out")
        krl = None
        if args.krl:
            src = Path(args.krl) if Path(args.krl).suffix else Path(args.krl).with_suffix(".src")
            krl = (out.file(src, "--krl"), out.file(src.with_suffix(".dat"), "--krl"), src.stem)
        page = out.file(args.html, "--html") if args.html else None
        res = robot.plan(start, goal, scene=scene, time_limit=args.time_limit, clearance=args.clearance * 1e-3,
                         seed=args.seed, planner=args.planner, verbose=args.verbose)
        if not res.ok:
            raise NoResult(res.reason)
        timed, timing = _timing(robot, res.path, args.payload_kg)
        t = timed.t_knots if timed is not None else None
        with open(csv_file.tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["waypoint"] + [f"a{j}_deg" for j in range(1, 7)] + ["t_s"])
            for i, q in enumerate(res.path):
                w.writerow([i] + [f"{x:.12g}" for x in np.degrees(q)] + [f"{t[i]:.6g}" if t is not None else ""])
        approx = None
        if krl is not None:
            if args.approx_mm is not None:
                approx = approximate(robot, res.path, scene, mm=args.approx_mm, clearance=args.clearance * 1e-3)
            else:
                approx = approximate(robot, res.path, scene, percent=DEFAULT_APPROX if args.approx is None
                                     else args.approx, clearance=args.clearance * 1e-3)
            prog = build_program(robot, res.path, motion="ptp", name=krl[2], approx=approx.values,
                                 approx_unit=approx.unit,
                                 comments=(f" kr16kin plan: {len(res.path)} waypoints in cell {scene.name or args.cell}",
                                           " " + timing,
                                           " " + approx.summary()))
            src_bytes, dat_bytes = prog.encoded()  # as the controller stores them: CRLF, Windows-1252
            krl[0].tmp.write_bytes(src_bytes)
            krl[1].tmp.write_bytes(dat_bytes)
        if page is not None:
            from ..viz import Viewer

            with Viewer(robot, scene=scene) as v:
                v.show_plan(timed if timed is not None else res, label=f"kr16kin plan in {scene.name or args.cell}: "
                            + (timing if timed is not None else "untimed, each segment at the velocity limits"))
                v.save_html(page.tmp)
        branch = f"; goal branch {res.goal_branch}" if res.goal_branch is not None else ""
        print(f"{len(res.path)} waypoints, {res.length:.3f} rad in joint space, planned in {res.planning_time:.3f} s "
              f"({res.planner}{branch})")
        print(timing)
        if approx is not None:
            print(approx.summary())
        for line in out.commit():
            print(line)
    return 0
