"""``kr16kin program``: a KUKA KRL program (``.src`` + ``.dat``) for one branch along a path.

``kr16kin program line|arc|PATH_FILE --branch NAME -o prog.src [--tool X Y Z A B C]
[--base-frame X Y Z A B C] [--vel M_S] [--acc M_S2] [--cdis MM] [--points N] [--motion lin|circ]``:

* ``line``/``arc``: the demo's paths (:func:`kr16kin.study.demo.demo_paths`, robot base frame),
  ``--points`` accuracy points (default 21);
* ``PATH_FILE``: the accuracy points themselves, as TCP poses in the base frame given by
  ``--base-frame`` (KUKA ``$BASE``): a CSV with a header naming the units
  (``x_mm,y_mm,z_mm,a_deg,b_deg,c_deg``, or ``x_m``/``a_rad`` columns; ``#`` comments, BOM and
  CRLF accepted), or a KRL ``.dat``/``.src`` whose E6POS declarations are taken in file order;
* ``--branch``: the branch as the library prints it (``front/up/noflip``) or its index 0..7;
* ``--tool``: the TCP in the flange frame (``$TOOL``), mm and deg; the path is the TCP's.

Writes ``prog.src`` and ``prog.dat`` (the module is named after the file), prints the branch, the
points, and the cycle time along the path: time-optimal under the torque limits with the payload
(``--payload-kg``, default the rated 16 kg) next to the interpolation's velocity scaling.
Also here: the demo's timing/program section (:func:`write_demo_outputs`, :func:`print_demo_timing`).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..errors import InfeasibleTimingError, InputError
from ..poses import from_kuka
from .exits import NoResult, reading
from .common import add_base_frame_arg, add_robot_args, base_frame, load_robot

__all__ = ["print_demo_timing", "read_path_file", "register", "write_demo_outputs"]

_COLS = {"x": 0, "y": 1, "z": 2, "a": 3, "b": 4, "c": 5}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("program", help="a KUKA KRL program (.src/.dat) for one branch along a path")
    p.add_argument("path", metavar="line|arc|PATH_FILE", help="a demo path, or a CSV / KRL .dat of TCP poses")
    p.add_argument("--branch", required=True, metavar="NAME", help="branch, e.g. front/up/noflip, or 0..7")
    p.add_argument("-o", "--output", required=True, metavar="PROG.src", help="the .src to write (and its .dat)")
    add_base_frame_arg(p)
    p.add_argument("--vel", type=float, default=0.25, help="$VEL.CP [m/s] (default 0.25)")
    p.add_argument("--acc", type=float, default=2.3, help="$ACC.CP [m/s^2] (default 2.3)")
    p.add_argument("--cdis", type=float, default=5.0, help="$APO.CDIS [mm], 0 for exact stops (default 5)")
    p.add_argument("--points", type=int, default=21, help="accuracy points of line/arc (default 21)")
    p.add_argument("--motion", choices=("lin", "circ"), help="LIN or CIRC (default: CIRC for arc, else LIN)")
    p.add_argument("--payload-kg", type=float, default=16.0, help="payload for the cycle time (default 16)")
    add_robot_args(p)
    p.set_defaults(func=program)


def read_path_file(path: str | FilePath, robot: Any = None, base_frame: Any = None) -> np.ndarray:
    """TCP poses ``(P, 4, 4)`` [m] in ``base_frame`` from a CSV (units in the header) or a KRL file.

    A KRL file's E6POS/POS are taken in declaration order; its E6AXIS/AXIS (the start of a program
    this command wrote) by ``robot``'s FK, expressed in ``base_frame``.

    Raises:
        InputError: unreadable file, missing columns, a non-numeric value (with its line), < 2 poses.
    """
    p = FilePath(path)
    if p.suffix.lower() in (".dat", ".src"):
        from ..export.krl import pose_of, read_positions

        poses = []
        for v in read_positions(p).values():
            if "X" in v:
                poses.append(pose_of(v))
            elif robot is not None:
                poses.append(robot.fk(np.radians([v[f"A{i}"] for i in range(1, 7)]), base_frame=base_frame))
    else:
        try:
            text = p.read_text(encoding="utf-8-sig")
        except OSError as exc:
            raise InputError(f"{p}: cannot read file ({exc.strerror or exc})") from None
        rows = [r for r in csv.reader(line for line in text.splitlines() if line.strip() and not line.startswith("#"))]
        if not rows:
            raise InputError(f"{p}: empty file (expected a header x_mm,y_mm,z_mm,a_deg,b_deg,c_deg)")
        head = [h.strip().lower() for h in rows[0]]
        idx, scale = [], []
        for key in "xyzabc":
            units = ("mm", "m") if key in "xyz" else ("deg", "rad")
            found = [(head.index(f"{key}_{u}"), u) for u in units if f"{key}_{u}" in head]
            if not found:
                raise InputError(f"{p}: header {','.join(rows[0])!r} lacks a {key}_{units[0]} or {key}_{units[1]} column")
            i, u = found[0]
            idx.append(i)
            scale.append({"mm": 1.0, "m": 1000.0, "deg": 1.0, "rad": 180.0 / np.pi}[u])
        poses = []
        for no, r in enumerate(rows[1:], start=2):
            try:
                v = [float(r[i]) * s for i, s in zip(idx, scale)]
            except (ValueError, IndexError):
                raise InputError(f"{p}: row {no} {r!r} is not six numbers in the header's columns") from None
            poses.append(from_kuka(*v))
    if len(poses) < 2:
        raise InputError(f"{p}: need at least 2 poses, found {len(poses)}")
    return np.stack(poses)


def _branch_index(text: str, tracks: Any) -> int:
    if text.strip().isdigit() and 0 <= int(text) < 8:
        return int(text)
    for b in tracks:
        if b.name == text.strip():
            return b.index
    names = ", ".join(f"{b.index} {b.name}" for b in tracks)
    raise InputError(f"unknown branch {text!r}; expected one of: {names}")


def program(args: argparse.Namespace) -> int:
    from ..dynamics import RATED_PAYLOAD, Payload
    from ..export.krl import build_program
    from ..motion.paths import Arc
    from ..motion.timing import time_optimal, velocity_scaled
    from ..motion.tracking import track_path
    from ..study.demo import HOME, demo_paths

    robot = load_robot(args)  # with the --tool of add_robot_args
    B = base_frame(args)
    if args.path in ("line", "arc"):
        path = demo_paths(robot)[args.path]
        tr = track_path(robot, path, args.points, q_start=HOME)
        motion = args.motion or ("circ" if isinstance(path, Arc) else "lin")
    else:
        with reading(args.path, "path file"):  # exit code 3 if it cannot be used
            poses = read_path_file(args.path, robot, B)
        if B is not None:
            poses = B @ poses
        tr = track_path(robot, poses, q_start=HOME)
        motion = args.motion or "lin"
    b = tr.branches[_branch_index(args.branch, tr.branches)]
    if not b.complete:
        bad = [k for k, r in enumerate(b.reasons) if r]
        why = f"point {bad[0]}: {b.reasons[bad[0]]}" if bad else f"joint jumps at points {list(b.jumps)}"
        raise NoResult(f"branch {b.index} {b.name} cannot follow the whole path ({b.n_feasible}/{len(b.q)} points "
                         f"feasible; {why})")
    k = args.payload_kg / RATED_PAYLOAD.mass
    payload = Payload(args.payload_kg, RATED_PAYLOAD.com, RATED_PAYLOAD.inertia * max(k, 0.0))
    comments = [f" kr16kin program {args.path}: branch {b.index} {b.name}, {len(b.q)} accuracy points"]
    try:
        to = time_optimal(robot, b.q, u_knots=tr.s, payload=payload)
        vs = velocity_scaled(robot, b.q, u_knots=tr.s, payload=payload)
        cycle = (f"cycle time along the path: time-optimal {to.duration:.3f} s (payload {args.payload_kg:g} kg, "
                 f"torque limits), velocity-scaled {vs.trajectory.duration:.3f} s")
    except InfeasibleTimingError as exc:
        cycle = f"no timing within the torque limits: {exc}"
    comments.append(" " + cycle)
    out = FilePath(args.output)
    prog = build_program(robot, b.q, motion=motion, name=out.stem if out.suffix else out.name, base_frame=B,
                         vel_cp=args.vel, acc_cp=args.acc, c_dis=args.cdis, comments=tuple(comments))
    src, dat = prog.write(out if out.suffix else out.with_suffix(".src"))
    first = prog.points["XP2"]
    print(f"branch {b.index} {b.name}: {len(b.q)} points, PTP XP1 (E6AXIS) then {motion.upper()}, "
          f"S {first['S']} T {first['T']} at XP2")
    print(cycle)
    print(f"wrote {src} and {dat}")
    return 0


# ----------------------------------------------------------------------------- the demo's section


def write_demo_outputs(run: Any, pr: Any, out: FilePath, *, figures: bool = True) -> list[FilePath]:
    """The demo's timing files for one path: ``<path>_timing.csv``, per timed branch
    ``<path>_timeopt_b<b>.csv`` and the KRL module ``<path>_branch<b>.src/.dat``, and the figure
    ``<path>_timing_torques.png`` (time-optimal torques against the effort limits)."""
    pt = pr.timing
    if pt is None:
        return []
    files: list[FilePath] = []
    rows = []
    J = range(1, 7)
    for b in pt.branches:
        if b.time_optimal is None:
            rows.append([b.index, b.name, "", "", "", "", "", "", "", "", "", b.reason])
            continue
        vs, to = b.velocity_scaled, b.time_optimal
        rows.append([b.index, b.name, vs.paper.duration, int(vs.feasible), vs.trajectory.duration, to.duration,
                     b.gain, to.ratios.peak, " ".join(to.ratios.binding()), b.deviation.max_position,
                     to.compute_time_s, ""])
        s = b.samples
        cols = (["t_s"] + [f"q_a{j}_rad" for j in J] + [f"qd_a{j}_rad_s" for j in J] + [f"qdd_a{j}_rad_s2" for j in J]
                + [f"tau_a{j}_Nm" for j in J] + ["dev_position_m"])
        files.append(_csv(out / f"{pr.name}_timeopt_b{b.index}.csv", cols,
                          np.column_stack([s.t, s.q, s.qd, s.qdd, b.torques, b.deviation.position]).tolist()))
        if b.program is not None:
            files += list(b.program.write(out / f"{b.program.name}.src"))
    files.insert(0, _csv(out / f"{pr.name}_timing.csv",
                         ["branch", "name", "velocity_scaled_s", "velocity_scaled_within_limits", "feasible_scaled_s",
                          "time_optimal_s", "gain", "peak_ratio", "binding", "max_deviation_m", "compute_s",
                          "reason"], rows))
    done = [b for b in pt.branches if b.time_optimal is not None]
    if figures and done:
        from ..viz.figures import fig_torques

        files += (fig_torques(out / f"{pr.name}_timing_torques.png",
                                 {f"{b.index} {b.name} ({b.time_optimal.duration:.3f} s)": (b.samples.t, b.torques)
                                  for b in done}, run.robot.effort_limits,
                                 title=f"{pr.name}: time-optimal joint torques against their limits (payload "
                                       f"{pt.payload.mass if pt.payload else 0:g} kg)"))  # PNG, SVG, PDF
    return files


def _csv(path: FilePath, header: list[str], rows: Any) -> FilePath:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([f"{x:.12g}" if isinstance(x, (float, np.floating)) else x for x in r])
    return path


def print_demo_timing(pr: Any, file: Any = None) -> None:
    """The cycle-time table of one path (terminal)."""
    pt = pr.timing
    if pt is None:
        return
    print(f"cycle time per branch (payload {pt.payload.mass if pt.payload else 0:g} kg): velocity-scaled (paper) "
          f"vs time-optimal (TOPP-RA: velocity, acceleration, torque limits)", file=file)
    print(f"  {'branch':<20}{'scaled s':>9}{'limits':>8}{'optimal s':>10}{'gain':>7}{'peak':>6}{'dev um':>9}"
          f"{'ms':>6}  binding", file=file)
    for b in pt.branches:
        if b.time_optimal is None:
            print(f"  {b.index} {b.name:<18}not timed: {b.reason}", file=file)
            continue
        vs, to = b.velocity_scaled, b.time_optimal
        ok = "ok" if vs.feasible else f"x{vs.stretch:.2f}"
        print(f"  {b.index} {b.name:<18}{vs.paper.duration:>9.3f}{ok:>8}{to.duration:>10.3f}{b.gain * 100:>6.1f}%"
              f"{to.ratios.peak:>6.2f}{b.deviation.max_position * 1e6:>9.3g}{to.compute_time_s * 1e3:>6.0f}  "
              f"{', '.join(to.ratios.binding())}", file=file)
