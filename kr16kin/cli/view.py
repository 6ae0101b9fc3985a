"""``kr16kin view ik`` and ``kr16kin view track``: the browser pages (one self-contained HTML file each).

* ``kr16kin view ik X Y Z A B C [--kuka] -o branches.html``: every IK solution of one pose,
  side by side, one colour per branch, legend with branch names and KUKA S/T. An unreachable
  pose writes the page (the target frame and the reason) and exits 1, as ``kr16kin ik``.
* ``kr16kin view track [--path line|arc|FILE] [--branch N] -o track.html``: one branch
  following a demo path (:func:`kr16kin.study.demo.demo_paths`) or the path of a file
  (:mod:`kr16kin.motion.pathfile`: CSV rows X Y Z A B C in mm and deg, or a JSON path object
  such as the demo's ``line_path.json``): IK at the accuracy points (closed form, every
  branch, :func:`kr16kin.motion.tracking.track_path`), joint interpolation
  (:class:`kr16kin.motion.interpolation.JointTrajectory`) at the demo's speed, animated with
  the desired path and the accuracy points.

``--scene cell.toml`` draws the cell's obstacles and colours the links in contact (IK
solutions, the first colliding sample of a track; branches blocked by the cell are not
tracked). ``--png FILE`` also renders the page in headless Chromium (:mod:`kr16kin.viz.browser`);
``--serve`` shows it live on a local meshcat server (127.0.0.1) until Enter or Ctrl-C.
Every output is checked before the work starts and written atomically (:mod:`kr16kin.cli.outputs`).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys

import numpy as np

from .. import viz  # viz.Viewer (meshcat) is loaded when a view is drawn, not at startup
from ..errors import InputError
from ..motion.interpolation import JointTrajectory
from ..motion.pathfile import read_path_file
from ..motion.tracking import track_path
from ..study.demo import DEFAULT_SPEED, HOME, demo_paths
from ..viz.browser import screenshot
from . import interrupts
from .common import add_output_args, add_pose_args, add_robot_args, load_robot, prepare, target_pose
from .exits import Exit, InputFileError, NoResult, reading
from .limits import count, input_file, number
from .outputs import OutputPlan, PlannedFile
from .scene_option import add_scene_arg, clearance_m, load_scene

DEMO_PATHS = ("line", "arc")

#: Bounds of ``view track``: accuracy points (closed-form IK of 8 branches each) and animation samples
#: (each a robot configuration written into the page).
MAX_POINTS = 10_001
MAX_SAMPLES = 100_000

#: Longest path a file may give [m] (the KR 16-2 reaches 1.6 m: a longer path is a unit mistake or junk).
MAX_PATH_LENGTH_M = 100.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="browser views (meshcat, one self-contained HTML file): IK branches, trajectories")
    vsub = p.add_subparsers(dest="view", metavar="VIEW")
    p.set_defaults(func=lambda args: (p.print_help(), Exit.USAGE)[1])

    q = vsub.add_parser("ik", help="every IK solution of one pose, one semi-transparent robot per branch")
    add_pose_args(q)
    q.add_argument("--solver", metavar="NAME",
                   help="IK solver (default: the arm's closed form if it has one, else general)")
    q.add_argument("--layout", choices=("grid", "overlay"), default="grid",
                   help="robots side by side (default) or all on one base")
    q.add_argument("--all-windings", action="store_true",
                   help="one robot per solution (default: one per posture; other A4/A6 windings in the legend)")
    _common(q, "branches.html")
    q.set_defaults(func=view_ik)

    t = vsub.add_parser("track", help="one branch following a path, animated (desired path and accuracy points)")
    t.add_argument("--path", default="line", metavar="PATH",
                   help="the demo's 'line' or 'arc' (default: line), or a path file: CSV rows X Y Z [mm] A B C "
                        "[deg], or a JSON path object (e.g. the demo's line_path.json)")
    t.add_argument("--branch", type=count(0, 7), metavar="N",
                   help="branch index 0..7 (default: the complete branch starting nearest the home configuration)")
    t.add_argument("--points", type=count(2, MAX_POINTS), default=21, metavar="P",
                   help=f"accuracy points (default: 21, at most {MAX_POINTS:,})")
    t.add_argument("--method", choices=("poly6", "cubic", "quintic"), default="quintic",
                   help="joint interpolation (default: quintic)")
    t.add_argument("--speed", type=number(0.0, 100.0, lo_open=True), default=DEFAULT_SPEED, metavar="M_S",
                   help="mean TCP speed [m/s] setting the duration (never faster than the joint limits allow; "
                        f"default {DEFAULT_SPEED:g}, as the demo)")
    t.add_argument("--samples", type=count(2, MAX_SAMPLES), default=300, metavar="M",
                   help=f"animation samples (default: 300, at most {MAX_SAMPLES:,})")
    _common(t, "track.html")
    t.set_defaults(func=view_track)


def _common(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("-o", "--output", default=default, metavar="FILE", help=f"HTML file to write (default: {default})")
    p.add_argument("--png", metavar="FILE", help="also render a screenshot with headless Chromium")
    p.add_argument("--serve", action="store_true",
                   help="also show the scene live on a local meshcat server (127.0.0.1) until Enter")
    add_output_args(p)
    add_robot_args(p)
    add_scene_arg(p)


def _plan(args: argparse.Namespace, *inputs: str | None) -> tuple[OutputPlan, PlannedFile, PlannedFile | None]:
    """The page (``-o``) and the screenshot (``--png``), checked now."""
    plan = OutputPlan([args.urdf, args.scene, *inputs], no_clobber=args.no_clobber)
    html = plan.file(args.output, "-o")
    png = plan.file(args.png, "--png") if args.png else None
    return plan, html, png


def _scene(args: argparse.Namespace):
    """The ``--scene`` cell (None without one)."""
    if not args.scene:
        return None
    with reading(args.scene, "cell file"):
        return load_scene(args)


def _viewer(robot, args: argparse.Namespace, scene):
    with reading(args.urdf, "URDF") if args.urdf else contextlib.nullcontext():
        return viz.Viewer(robot, server=args.serve, scene=scene)


def _finish(viewer, args: argparse.Namespace, plan: OutputPlan, html: PlannedFile, png: PlannedFile | None,
            t_png: float | None = None) -> None:
    viewer.save_html(html.tmp)
    if png is not None:
        screenshot(html.tmp, png.tmp, t=t_png)
    for line in plan.commit():
        print(line + ("  (open it in a browser; works from file://, no server needed)"
                      if line.endswith(html.target) else ""))
    if args.serve:
        print(f"live at {viewer.url}  (press Enter to stop)")
        try:
            sys.stdin.readline()
        except KeyboardInterrupt:  # the documented way to stop the live view: not an interruption
            interrupts.reset()


def view_ik(args: argparse.Namespace) -> int:
    robot = load_robot(args)
    T = target_pose(args)
    plan, html, png = _plan(args)
    with plan:
        scene = _scene(args)
        prepare(robot, (args.solver,), scene)
        r = robot.ik(T, solver=args.solver, **({"scene": scene} if scene is not None else {}))
        with _viewer(robot, args, scene) as v:
            v.show_branches(r, layout=args.layout, all_windings=args.all_windings)
            n = len(v._robots)
            print(f"{len(r)} IK solution(s), {n} robot(s) drawn" + (f"; {r.message}" if r.message else ""))
            _finish(v, args, plan, html, png)
    return Exit.OK if r.success else Exit.NO_RESULT


def _path(args: argparse.Namespace, robot):
    """The demo path named by ``--path``, or the path of the file it names."""
    if args.path in DEMO_PATHS:
        return args.path, demo_paths(robot)[args.path]
    input_file(args.path, kind="path", what="path file")
    with reading(args.path, "path file"), np.errstate(all="ignore"):
        path = read_path_file(args.path)
        length = float(path.length)
    if not math.isfinite(length) or not 0 < length <= MAX_PATH_LENGTH_M:
        raise InputFileError(f"path file {args.path}: the path is {length:g} m long; expected a finite length up to "
                             f"{MAX_PATH_LENGTH_M:g} m (positions in mm without a header)")
    return args.path, path


def view_track(args: argparse.Namespace) -> int:
    if not args.speed > 0:
        raise InputError(f"--speed must be > 0 m/s, got {args.speed}")
    if args.samples < 2:
        raise InputError(f"--samples must be >= 2, got {args.samples}")
    robot = load_robot(args)
    is_file = args.path not in DEMO_PATHS
    name, path = _path(args, robot)
    plan, html, png = _plan(args, args.path if is_file else None)
    with plan:
        scene = _scene(args)
        prepare(robot, scene=scene)
        tr = track_path(robot, path, args.points, q_start=HOME, scene=scene, clearance=clearance_m(args))
        if args.branch is None:
            cands = [b for b in tr.branches if b.complete] or [b for b in tr.branches if b.longest_run()]
            if not cands:
                raise NoResult(f"no branch follows the path {name} at any accuracy point")
            br = min(cands, key=lambda b: float(np.linalg.norm(np.nan_to_num(b.q[b.longest_run()[0]]) - HOME)))
        else:
            if not 0 <= args.branch < len(tr.branches):
                raise InputError(f"--branch must be 0..{len(tr.branches) - 1}, got {args.branch}")
            br = tr.branches[args.branch]
        run = br.longest_run()
        if run is None or run[1] == run[0]:
            why = "; ".join(sorted({r for r in br.reasons if r})) or "no continuous run of two points"
            raise NoResult(f"branch {br.index} ({br.name or '?'}) cannot follow the path {name}: {why}")
        a, b = run
        s = tr.s[a:b + 1]
        u = (s - s[0]) / (s[-1] - s[0])
        length = path.length * (s[-1] - s[0])
        jt = JointTrajectory(br.q[a:b + 1], args.method, u_knots=u, velocity_limits=robot.velocity_limits,
                             duration=length / args.speed)
        samples = jt.sample(args.samples)
        part = "" if (a, b) == (0, len(tr.s) - 1) else f" (points {a}..{b} of 0..{len(tr.s) - 1})"
        label = f"{name}, branch {br.index} {br.name}{part}: {args.method}, {length * 1000:.0f} mm"
        print(f"{label}, {jt.duration:.2f} s")
        with _viewer(robot, args, scene) as v:
            v.play(samples, desired_path=path.positions(np.linspace(s[0], s[-1], 200)),
                   points=tr.targets[a:b + 1, :3, 3], label=label)
            _finish(v, args, plan, html, png, t_png=0.5 * float(samples.t[-1]))
    return Exit.OK
