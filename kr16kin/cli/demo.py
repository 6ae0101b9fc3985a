"""``kr16kin demo``: the paper's Section 7 on the bundled KR 16-2, written to a folder.

The files are listed in :mod:`kr16kin.study.files` (CSV, figures as PNG/SVG/PDF, path JSON,
browser pages) and :mod:`kr16kin.study.summary` (``summary.json``). The output folder is
checked (and created) before the run starts; the files are written into a staging folder
inside it and renamed into place at the end, so a failed run leaves no partial output
(:mod:`kr16kin.cli.outputs`); with ``--no-clobber`` a non-empty folder is refused. Angles in
CSV/JSON are radians, torques N m, lengths metres; the terminal summary uses degrees and
millimetres. A new section of the demo adds its files in :mod:`kr16kin.study.files` and
its keys in :func:`kr16kin.study.summary.summary_dict`; a new option is one ``add_argument``
here and one keyword of :func:`kr16kin.study.demo.run_demo`.
"""

from __future__ import annotations

import argparse
import sys
import time

from ..dynamics import RATED_PAYLOAD, rated_payload
from ..motion.interpolation import METHODS
from ..robot import Robot
from ..study.convergence import COUNTS
from ..study.demo import DEFAULT_SPEED, run_demo
from ..study.files import write_outputs
from ..study.summary import print_summary
from ..viz.demo_figures import pages, path_figures
from . import interrupts
from .common import add_output_args, add_tool_arg, tool_pose
from .exits import Exit, reading
from .limits import count, number
from .outputs import OutputPlan
from .program import print_demo_timing, write_demo_outputs
from .scene_option import DEMO_CLEARANCE_MM, add_scene_arg, load_scene

__all__ = ["register", "MAX_POINTS", "MAX_SAMPLES"]

#: Bounds of the demo's counts: accuracy points per path (IK of 8 branches each, the Bees Algorithm
#: about 0.1 s a point) and dense samples per trajectory (FK, torques and simulation of each branch).
MAX_POINTS = 2001
MAX_SAMPLES = 100_000


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo",
                       help="the main job: a line and an arc, every branch, interpolation, verification, torques")
    p.add_argument("-o", "--output", default="kr16kin_demo", metavar="DIR",
                   help="output directory (default ./kr16kin_demo)")
    p.add_argument("--points", type=count(2, MAX_POINTS), default=21,
                   help=f"accuracy points per path (default 21, at most {MAX_POINTS})")
    p.add_argument("--no-bees", action="store_true", help="skip the Bees Algorithm (analytic solver only)")
    p.add_argument("--method", choices=METHODS, default="quintic",
                   help="interpolation used for torques and simulation")
    p.add_argument("--samples", type=count(2, MAX_SAMPLES), default=1000,
                   help=f"dense FK samples per trajectory (default 1000, at most {MAX_SAMPLES:,})")
    p.add_argument("--speed", type=number(0.0, 100.0, lo_open=True), default=DEFAULT_SPEED,
                   help=f"mean TCP speed [m/s] unless the velocity limits need longer (default {DEFAULT_SPEED:g})")
    p.add_argument("--payload-kg", type=number(0.0, 1000.0), default=RATED_PAYLOAD.mass,
                   help="payload mass [kg] (default the rated 16 kg; COM/inertia scaled from the rated payload)")
    p.add_argument("--counts", type=_counts, default=COUNTS, metavar="N,N,...",
                   help="accuracy-point counts of the convergence study (default 5,11,21,41,81)")
    p.add_argument("--no-convergence", action="store_true", help="skip the convergence study")
    p.add_argument("--no-simulation", action="store_true", help="skip the forward simulation")
    p.add_argument("--no-figures", action="store_true", help="skip the figures (PNG, SVG, PDF)")
    p.add_argument("--no-html", action="store_true", help="skip the browser pages")
    add_scene_arg(p, demo=True)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    add_tool_arg(p)
    add_output_args(p)
    p.set_defaults(func=demo)


def _counts(text: str) -> tuple[int, ...]:
    try:
        out = tuple(int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers in 2..{MAX_POINTS}, got {text!r}") from None
    if not out or min(out) < 2 or max(out) > MAX_POINTS:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers in 2..{MAX_POINTS}, got {text!r}")
    return out


def demo(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()

    def progress(msg: str) -> None:
        interrupts.check()  # the demo's optional outputs catch broad errors: a Ctrl-C stops it here
        if not args.quiet:
            print(f"{time.perf_counter() - t0:6.1f} s  {msg}", flush=True)

    payload = rated_payload(args.payload_kg)
    robot = Robot.kr16(tool=tool_pose(args))
    if args.scene:
        with reading(args.scene, "cell file"):
            scene = load_scene(args)
    else:
        scene = load_scene(args)  # the demo cell, or None with --no-scene
    with OutputPlan([args.scene], no_clobber=args.no_clobber) as plan:
        folder = plan.folder(args.output, "-o")  # checked and created now, filled at the end
        run = run_demo(robot, points=args.points, bees=not args.no_bees, samples=args.samples, method=args.method,
                       payload=payload, speed=args.speed, counts=() if args.no_convergence else args.counts,
                       do_simulate=not args.no_simulation, progress=progress, scene=scene,
                       clearance=(DEMO_CLEARANCE_MM if args.clearance is None else args.clearance) / 1000.0)
        progress(f"writing {folder.path}/")
        files = write_outputs(run, folder.staging, figures=not args.no_figures, progress=progress,
                              path_writers=(path_figures, write_demo_outputs),  # figures; cycle times, KRL
                              pages=None if args.no_html else pages)
        lines = plan.commit()
    print_summary(run, path_sections=(print_demo_timing,))
    print(f"\n{len(files)} files in {folder.path}/   total {time.perf_counter() - t0:.1f} s "
          f"(of which {run.warmup_s:.1f} s loading the kernels)")
    for line in lines:
        print(line)
    for msg in run.problems:
        print(f"kr16kin demo: error: {msg}", file=sys.stderr)
    return Exit.NO_RESULT if run.problems else Exit.OK
