"""``kr16kin program``: a KUKA KRL program (``.src`` + ``.dat``) for one branch along a path.

``kr16kin program line|arc|PATH_FILE --branch NAME -o prog.src [--tool X Y Z A B C] [--tool-no N]
[--base-frame X Y Z A B C] [--base-no N] [--load-no N] [--config $config.dat] [--machine $machine.dat]
[--segment K] [--expert] [--vel M_S] [--acc M_S2] [--vel-ori1 DEG_S] [--vel-ori2 DEG_S] [--cdis MM]
[--points N] [--motion lin|circ] [--avoid DAT] [--no-clobber]``:

* ``line``/``arc``: the demo's paths (:func:`kr16kin.study.demo.demo_paths`, robot base frame),
  ``--points`` accuracy points (default 21);
* ``PATH_FILE``: the accuracy points themselves: a CSV of TCP poses in the ``--base-frame`` as
  :mod:`kr16kin.motion.pathfile` reads it (rows X Y Z [mm] A B C [deg], or a header naming the units:
  ``x_mm,y_mm,z_mm,a_deg,b_deg,c_deg``, ``x_m``/``a_rad`` columns; commas, semicolons, tabs or
  spaces; ``#`` comments, BOM and CRLF accepted), or a KRL ``.src`` (its motions, :func:`kr16kin.export.krl.krl_joint_paths`)
  or ``.dat`` (its points in file order), every point in its own tool and base: ``TOOL_DATA[n]`` and
  ``BASE_DATA[n]`` from the ``--config`` file (or ``--tool``/``--base-frame`` with ``--tool-no``/``--base-no``
  n); a program with points in several tools or bases is several paths, one chosen with ``--segment``;
* ``--branch``: the branch as the library prints it (``front/up/noflip``) or its index 0..7;
* the program is written with inline forms (``--expert``: plain KRL), tool, base and load numbers,
  speeds checked against ``$VEL_MA``/``$ACC_MA`` of ``--machine`` (default the KR 16's 3 m/s), and names
  that avoid those declared in ``--config`` and ``--avoid`` files.

Writes ``prog.src`` and ``prog.dat`` together or not at all, through the checked-output path
(:mod:`kr16kin.cli.outputs`: never over an input, never into a missing folder, exit 4 before any
work), prints the branch, the points, and the cycle time along the path: time-optimal under the
torque limits with the payload (``--payload-kg``, default the rated 16 kg) next to the interpolation's
velocity scaling. Also here: the demo's timing/program section (:func:`write_demo_outputs`,
:func:`print_demo_timing`).
"""

from __future__ import annotations

import argparse
import stat
import sys
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..errors import InfeasibleTimingError, InputError, OutputError
from ..motion.pathfile import read_pose_rows, write_csv
from .common import add_base_frame_arg, add_output_args, add_robot_args, base_frame, load_robot, tool_pose
from .exits import NoResult, reading
from .outputs import OutputPlan

__all__ = ["print_demo_timing", "read_path_file", "register", "write_demo_outputs"]

_COLS = {"x": 0, "y": 1, "z": 2, "a": 3, "b": 4, "c": 5}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("program", help="a KUKA KRL program (.src/.dat) for one branch along a path")
    p.add_argument("path", metavar="line|arc|PATH_FILE", help="a demo path, a CSV of TCP poses, or a KRL .src/.dat")
    p.add_argument("--branch", required=True, metavar="NAME", help="branch, e.g. front/up/noflip, or 0..7")
    p.add_argument("-o", "--output", required=True, metavar="PROG.src", help="the .src to write (and its .dat)")
    add_base_frame_arg(p)
    p.add_argument("--tool-no", type=int, metavar="N", help="TOOL_DATA[N] holds --tool on the controller (0: flange)")
    p.add_argument("--base-no", type=int, metavar="N", help="BASE_DATA[N] holds --base-frame (0: $WORLD)")
    p.add_argument("--load-no", type=int, metavar="N", help="LOAD_DATA[N] (--expert; inline forms load LOAD_DATA[tool])")
    p.add_argument("--config", metavar="$config.dat", help="the controller's $config.dat: TOOL_DATA, BASE_DATA")
    p.add_argument("--machine", metavar="$machine.dat", help="$VEL_MA/$ACC_MA limits (default: KR 16, 3 m/s CP)")
    p.add_argument("--segment", type=int, metavar="K", help="of a KRL input in several tools/bases, path K (1..)")
    p.add_argument("--avoid", action="append", default=[], metavar="DAT", help="a .dat whose names must not be reused")
    p.add_argument("--expert", action="store_true", help="plain KRL with system variables instead of inline forms")
    p.add_argument("--vel", type=float, default=0.25, help="CP speed $VEL.CP [m/s] (default 0.25)")
    p.add_argument("--acc", type=float, default=2.3, help="$ACC.CP [m/s^2] (default 2.3; other values need --expert)")
    p.add_argument("--vel-ori1", type=float, metavar="DEG_S", help="$VEL.ORI1 [deg/s] (--expert)")
    p.add_argument("--vel-ori2", type=float, metavar="DEG_S", help="$VEL.ORI2 [deg/s] (--expert)")
    p.add_argument("--cdis", type=float, default=5.0, help="approximation distance [mm], 0 for exact stops (default 5)")
    p.add_argument("--points", type=int, default=21, help="accuracy points of line/arc (default 21)")
    p.add_argument("--motion", choices=("lin", "circ"), help="LIN or CIRC (default: CIRC for arc, else LIN)")
    p.add_argument("--payload-kg", type=float, default=16.0, help="payload for the cycle time (default 16)")
    add_output_args(p)
    add_robot_args(p)
    p.set_defaults(func=program)


def read_path_file(path: str | FilePath, robot: Any = None, base_frame: Any = None) -> np.ndarray:
    """TCP poses ``(P, 4, 4)`` [m] in ``base_frame`` from a path file (CSV rows X Y Z A B C, units in an
    optional header: :func:`kr16kin.motion.pathfile.read_pose_rows`) or a KRL file.

    A KRL file's E6POS/POS are taken in declaration order; its E6AXIS/AXIS (the start of a program
    this command wrote) by ``robot``'s FK, expressed in ``base_frame``. (The CLI reads KRL files with
    their own tools and bases: :func:`kr16kin.export.krl.krl_joint_paths`.)

    Raises:
        InputError: unreadable file, missing columns, a value that is not a number or a field over
            128 KiB (with its line), < 2 poses.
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
    else:  # CSV (or a JSON path of poses): the one path-file reader
        return read_pose_rows(p)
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


def _outputs(args: argparse.Namespace) -> tuple[FilePath, FilePath]:
    """The ``.src`` and ``.dat`` that ``-o`` names (checked: a .src file name, not a device or a folder)."""
    text = str(args.output)
    out = FilePath(text)
    try:
        st = out.stat()
    except OSError:
        st = None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(text, "is a folder; -o needs the .src file to write")
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputError(text, "is not a regular file (a device, FIFO or socket); -o needs a .src file name")
    if out.suffix and out.suffix.lower() != ".src":
        raise OutputError(text, "-o must name a .src file (its .dat is written beside it)")
    src = out if out.suffix else out.with_name(out.name + ".src")
    return src, src.with_suffix(".dat")


def _krl_input(args: argparse.Namespace, robot: Any, tool: Any, B: Any) -> tuple[np.ndarray, Any, Any, Any]:
    """The chosen path of a KRL input: ``(TCP poses in its base, segment, tool frame, base frame)``."""
    from ..export.krl import krl_joint_paths

    frames = {}
    if tool is not None and args.tool_no:
        frames[f"TOOL_DATA[{args.tool_no}]"] = tool
    if B is not None and args.base_no:
        frames[f"BASE_DATA[{args.base_no}]"] = B
    dat = FilePath(args.path).suffix.lower() == ".dat"  # a .dat without FDATs: its points in --tool/--base-frame
    with reading(args.path, "KRL file"):
        paths = krl_joint_paths(robot.with_tool(np.eye(4)), args.path, config=args.config, frames=frames,
                                default_tool=tool if tool is not None or not dat else np.eye(4),
                                default_base=B if B is not None or not dat else np.eye(4))
    if len(paths) > 1 and args.segment is None:
        listing = "; ".join(f"path {k}: {p.describe()}" for k, p in enumerate(paths, start=1))
        raise InputError(f"{args.path} has {len(paths)} paths in different tools or bases (never merged): "
                         f"{listing}; choose one with --segment K")
    k = 1 if args.segment is None else args.segment
    if not 1 <= k <= len(paths):
        raise InputError(f"--segment {k}: {args.path} has {len(paths)} path(s)")
    seg = paths[k - 1]
    if len(seg.names) < 2:
        raise InputError(f"{args.path}: path {k} has {len(seg.names)} point; need at least 2")
    return np.stack(seg.poses), seg, seg.tool_frame, seg.base_frame


def program(args: argparse.Namespace) -> int:
    from ..dynamics import RATED_PAYLOAD, Payload
    from ..export.krl import MachineLimits, build_program, read_krl, read_machine_limits
    from ..motion.paths import Arc
    from ..motion.timing import time_optimal, velocity_scaled
    from ..motion.tracking import track_path
    from ..study.demo import HOME, demo_paths

    src_out, dat_out = _outputs(args)
    krl_in = args.path not in ("line", "arc") and FilePath(args.path).suffix.lower() in (".src", ".dat")
    inputs: list[Any] = [args.config, args.machine, *args.avoid, getattr(args, "urdf", None)]
    if args.path not in ("line", "arc"):
        inputs.append(args.path)
        if FilePath(args.path).suffix.lower() == ".src":  # the .dat read with it
            inputs.append(FilePath(args.path).with_suffix(".dat"))
    with OutputPlan(inputs, no_clobber=args.no_clobber) as plan:
        src_pf = plan.file(src_out, "-o")
        dat_pf = plan.file(dat_out, "-o (its .dat)")
        robot = load_robot(args)  # with the --tool of add_robot_args
        tool, B = tool_pose(args), base_frame(args)
        limits = MachineLimits()
        if args.machine:
            with reading(args.machine, "machine data"):
                limits = read_machine_limits(args.machine)
        reserved: list[str] = []
        for f in [args.config, *args.avoid]:
            if f:
                with reading(f, "KRL file"):
                    d = read_krl(f)
                reserved += [*d.points, *d.frames, *d.loads, *d.data]
        tool_no, base_no = args.tool_no, args.base_no
        seg = None
        if krl_in:
            poses, seg, tool_f, base_f = _krl_input(args, robot, tool, B)
            robot = robot.with_tool(tool_f)
            B = base_f
            tool_no = tool_no if tool_no is not None else (seg.tool if isinstance(seg.tool, int) else None)
            base_no = base_no if base_no is not None else (seg.base if isinstance(seg.base, int) else None)
            tr = track_path(robot, B @ poses, q_start=HOME)
            motion = args.motion or "lin"
        elif args.path in ("line", "arc"):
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
        if not args.expert:
            for frame, no, opt, what in ((robot.tool, tool_no, "--tool", "TOOL"), (B, base_no, "--base-frame", "BASE")):
                if frame is not None and no is None and not np.allclose(frame, np.eye(4), atol=1e-12):
                    raise InputError(f"{opt} needs --{what.lower()}-no N (the {what}_DATA[N] that holds it on the "
                                     f"controller), or --expert")
        b = tr.branches[_branch_index(args.branch, tr.branches)]
        if not b.complete:
            bad = [k for k, r in enumerate(b.reasons) if r]
            why = f"point {bad[0]}: {b.reasons[bad[0]]}" if bad else f"joint jumps at points {list(b.jumps)}"
            raise NoResult(f"branch {b.index} {b.name} cannot follow the whole path ({b.n_feasible}/{len(b.q)} points "
                           f"feasible; {why})")
        k = args.payload_kg / RATED_PAYLOAD.mass
        payload = Payload(args.payload_kg, RATED_PAYLOAD.com, RATED_PAYLOAD.inertia * max(k, 0.0))
        comments = [f" kr16kin program {args.path}: branch {b.index} {b.name}, {len(b.q)} accuracy points"]
        if seg is not None:
            comments.append(f" from {seg.describe()}")
        try:
            to = time_optimal(robot, b.q, u_knots=tr.s, payload=payload)
            vs = velocity_scaled(robot, b.q, u_knots=tr.s, payload=payload)
            cycle = (f"cycle time along the path: time-optimal {to.duration:.3f} s (payload {args.payload_kg:g} kg, "
                     f"torque limits), velocity-scaled {vs.trajectory.duration:.3f} s")
        except InfeasibleTimingError as exc:
            cycle = f"no timing within the torque limits: {exc}"
        comments.append(" " + cycle)
        prog = build_program(robot, b.q, motion=motion, name=src_out.stem, base_frame=B, vel_cp=args.vel,
                             acc_cp=args.acc, c_dis=args.cdis, comments=tuple(comments),
                             style="expert" if args.expert else "inline", tool_no=tool_no, base_no=base_no,
                             load_no=args.load_no, vel_ori1=args.vel_ori1, vel_ori2=args.vel_ori2, limits=limits,
                             reserved=reserved)
        s_bytes, d_bytes = prog.encoded()
        src_pf.tmp.write_bytes(s_bytes)
        dat_pf.tmp.write_bytes(d_bytes)
        lines = plan.commit()
    first = prog.points[next(iter(k for k in prog.points if "S" in prog.points[k]))]
    print(f"branch {b.index} {b.name}: {len(b.q)} points, PTP to the first (E6AXIS) then {motion.upper()}, "
          f"S {first['S']} T {first['T']} at the second")
    print(cycle)
    for line in lines:
        print(line)
    if seg is not None and not seg.complete:
        print(f"note: {sum(r is not None for r in seg.reasons)} point(s) of {args.path} have no solution with "
              f"their S and T", file=sys.stderr)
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
            rows.append([b.index, b.name, "", "", "", "", "", "", "", "", "", b.reason, ""])
            continue
        vs, to = b.velocity_scaled, b.time_optimal
        rows.append([b.index, b.name, vs.paper.duration, int(vs.feasible), vs.trajectory.duration, to.duration,
                     b.gain, to.ratios.peak, " ".join(to.ratios.binding()), b.deviation.max_position,
                     to.compute_time_s, "", b.cell_collision])
        s = b.samples
        cols = (["t_s"] + [f"q_a{j}_rad" for j in J] + [f"qd_a{j}_rad_s" for j in J] + [f"qdd_a{j}_rad_s2" for j in J]
                + [f"tau_a{j}_Nm" for j in J] + ["dev_position_m"])
        files.append(write_csv(out / f"{pr.name}_timeopt_b{b.index}.csv", cols,
                          np.column_stack([s.t, s.q, s.qd, s.qdd, b.torques, b.deviation.position]).tolist()))
        if b.program is not None:
            files += list(b.program.write(out / f"{b.program.name}.src"))
    files.insert(0, write_csv(out / f"{pr.name}_timing.csv",
                         ["branch", "name", "velocity_scaled_s", "velocity_scaled_within_limits", "feasible_scaled_s",
                          "time_optimal_s", "gain", "peak_ratio", "binding", "max_deviation_m", "compute_s",
                          "reason", "cell_collision"], rows))
    done = [b for b in pt.branches if b.time_optimal is not None]
    if figures and done:
        from ..viz.figures import fig_torques

        files += (fig_torques(out / f"{pr.name}_timing_torques.png",
                                 {f"{b.index} {b.name} ({b.time_optimal.duration:.3f} s)": (b.samples.t, b.torques)
                                  for b in done}, run.robot.effort_limits,
                                 title=f"{pr.name}: time-optimal joint torques against their limits (payload "
                                       f"{pt.payload.mass if pt.payload else 0:g} kg)"))  # PNG, SVG, PDF
    return files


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
    for b in pt.branches:
        if b.cell_collision:
            print(f"  {b.index} {b.name}: program {b.program.name if b.program else '-'} WARNS that the branch "
                  f"{b.cell_collision}", file=file)
