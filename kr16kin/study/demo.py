"""The main job, after the paper's Section 7: a line and an arc followed by every branch.

For each demo path (:func:`demo_paths`: a straight line and a circular arc in front of the
KR 16-2, tool tilted 40 deg from straight down, well inside the workspace):

1. ``points`` accuracy points (21 in the paper);
2. every IK branch at every point with the closed-form solver (``"analytic"``) and, unless
   ``bees=False``, with the Bees Algorithm (``"bees"``, ``all_branches=True, polish=True``),
   assembled into one continuous trajectory per branch (:func:`kr16kin.motion.tracking.track_path`);
   when the BA solver is not registered or cannot be imported (:func:`bees_status`) the demo
   says so in its progress, its summary and ``summary.json`` and runs without it;
3. the ADAMS-like reference: continuation of the branch nearest the home configuration in
   5 mm Cartesian steps with the numeric solver (:func:`kr16kin.motion.tracking.reference_track`);
4. for every branch's longest feasible run, joint interpolation by each method (poly6, cubic,
   quintic) at one common duration (the velocity-limited minimum over branches, or the path
   length over ``speed``, whichever is longer), verified by dense FK (``samples``);
5. joint torques along the main method's trajectories with the payload (rated 16 kg);
6. computed-torque forward simulation (ABA) of the reference branch, with the exact payload
   and with the payload's mass 10 % off in the controller;
7. the deviation for 5, 11, 21, 41, 81 accuracy points per method (reference branch);
8. unless ``timing=False``, per complete branch the cycle time with the paper's velocity scaling and
   time-optimal under torque limits, and a KRL program (:mod:`kr16kin.study.timing`);
9. unless ``moves=False``, the moves from HOME to the path's start and from its end back to HOME,
   planned around the cell (OMPL, fixed seed), timed and written as KRL ``PTP`` programs, for the
   complete branch free in the cell nearest HOME (:mod:`kr16kin.study.moves`).

The study itself is the paper's: the free arm, every branch. With a ``scene`` (by default the
demo cell, :func:`kr16kin.study.cell.demo_cell`: a table under the paths, a pillar beside the
robot) the cell is reported beside it, branch by branch, with a clearance (``clearance``, 20 mm by
default): the accuracy points and the samples of its interpolated run where a branch comes closer
than that to the cell or to itself, with what, and its minimum clearance along the path
(:func:`kr16kin.study.cell.cell_verdicts`, ``PathRun.cell``). Step 8 writes a KRL program for every
complete branch; one that collides in the cell carries the collision in its header (a warning) and in
``summary.json`` (``cell_collision``).

Before any of it the kernels are loaded (compiled on first use, with a notice on stderr:
:mod:`kr16kin.study.warmup`), so that no timing includes compilation.
:func:`run_demo` returns everything as a :class:`DemoRun`; :mod:`kr16kin.study.files` writes
the figures, CSV/JSON and pages, :mod:`kr16kin.study.summary` the summary.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ..cell.scene import Scene
from ..dynamics import RATED_PAYLOAD, Payload, Simulation, TorqueStats, joint_torques, simulate, torque_stats
from ..errors import InputError
from ..ik import registry
from ..ik.result import wrap_angle
from ..motion.interpolation import METHODS, JointTrajectory, SampledTrajectory
from ..motion.paths import Arc, CartesianPath, Line
from ..motion.tracking import BranchTrack, ReferenceTrack, Tracking, reference_track, track_path
from ..motion.verify import Deviation, path_deviation, verify_trajectory
from ..robot import Robot
from .cell import DEMO_CLEARANCE, CellVerdicts, cell_verdicts, demo_cell
from .convergence import COUNTS, convergence
from .timing import time_path
from .warmup import LATER, ready, steps_for, warm_up

__all__ = ["DEFAULT_SPEED", "demo_paths", "run_demo", "run_path", "bees_status", "DemoRun", "PathRun", "BranchRun",
           "HOME"]

#: Mean TCP speed [m/s] of the demo's trajectories (and of ``kr16kin view track``) unless the joints need longer.
DEFAULT_SPEED = 0.25

#: The KR 16-2's home configuration (A2 = -90 deg, A3 = +90 deg, flange pointing down) [rad].
HOME = np.array([0.0, -np.pi / 2, np.pi / 2, 0.0, np.pi / 2, 0.0])


def demo_paths(robot: Robot) -> dict[str, CartesianPath]:
    """The demo's two paths (sized for the KR 16-2; metres, base frame), tool held constant.

    The flange z axis points down, tilted 40 deg towards the robot (about base y). The paths lie
    in front of the robot near its A1 = 0 plane, where six of the eight branches exist (the
    A1 range of +-185 deg lets the shoulder-back branches follow only paths seen from A1 within
    a few degrees of 180 deg; the back/up branches are outside the A2/A3 limits here).
    """
    R = np.diag([-1.0, 1.0, -1.0]) @ Rotation.from_euler("y", np.radians(40)).as_matrix()
    return {
        "line": Line(np.array([0.45, 0.05, 0.95]), np.array([0.75, -0.05, 1.10]), rotation=R),
        "arc": Arc.through(np.array([0.45, 0.05, 1.0]), np.array([0.6, 0.0, 1.12]), np.array([0.75, -0.05, 1.0]),
                           rotation=R),
    }


@dataclass
class BranchRun:
    """One branch on one path: its interpolated run, verification and torques."""

    track: BranchTrack
    run: tuple[int, int] | None
    trajectories: dict[str, JointTrajectory] = field(default_factory=dict)
    deviations: dict[str, Deviation] = field(default_factory=dict)
    samples: SampledTrajectory | None = None  # main method
    torques: NDArray[np.float64] | None = None
    torque_stats: TorqueStats | None = None
    bees_q_error: float | None = None  # max |q_BA - q_analytic| mod 2 pi [rad] where both are feasible


@dataclass
class PathRun:
    """Everything computed for one path."""

    name: str
    path: CartesianPath
    analytic: Tracking
    bees: Tracking | None
    reference: ReferenceTrack | None
    reference_branch: int | None
    reference_q_error: float | None  # max |q_ref - q_analytic| over the accuracy points [rad]
    branches: list[BranchRun]
    duration: float
    simulation: Simulation | None = None
    simulation_deviation: Deviation | None = None
    mismatch_simulation: Simulation | None = None
    mismatch_deviation: Deviation | None = None
    convergence: list[dict[str, Any]] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    timing: Any = None  # kr16kin.study.timing.PathTiming: cycle times, time-optimal torques, KRL programs
    cell: CellVerdicts | None = None  # what every branch meets in the scene (None: no scene)
    moves: Any = None  # kr16kin.study.moves.PathMoves: planned moves home -> path start, path end -> home
    warmup_s: float = 0.0  # waiting for kernels the demo's warm-up left compiling in the background, outside every timing


@dataclass
class DemoRun:
    """:func:`run_demo`'s result; ``bees_message`` says why BA did not run (``""`` when it did)."""

    robot: Robot
    paths: dict[str, PathRun]
    method: str
    points: int
    samples: int
    payload: Payload | None
    speed: float
    time_s: float
    bees_run: bool = False
    bees_message: str = ""
    problems: list[str] = field(default_factory=list)  # outputs that could not be written
    warmup_s: float = 0.0  # loading (or compiling) the kernels, before and outside every timing
    scene: Scene | None = None  # the cell collisions were checked against
    clearance: float = DEMO_CLEARANCE  # [m] closer than this to the cell counts as colliding


def bees_status(robot: Robot, solver: str = "bees") -> tuple[bool, str]:
    """Whether the BA solver is registered, importable and accepts ``robot``: ``(ok, reason if not)``."""
    if solver not in registry.available():
        return False, (f"IK solver {solver!r} is not registered (entry-point group {registry.GROUP}; "
                       f"available: {', '.join(registry.available())})")
    try:
        registry.solver_for(robot, solver)
    except ImportError as exc:
        return False, f"IK solver {solver!r} is registered but cannot be imported ({exc})"
    except Exception as exc:  # noqa: BLE001 - any construction failure is reported, not hidden
        return False, f"IK solver {solver!r} cannot be built for {robot.name} ({type(exc).__name__}: {exc})"
    return True, ""


def _ref_branch(tr: Tracking) -> int | None:
    """The complete branch whose first configuration is nearest HOME (else the most feasible)."""
    cands = [b for b in tr.branches if b.complete] or [b for b in tr.branches if b.feasible[0]]
    if not cands:
        return None
    return min(cands, key=lambda b: float(np.linalg.norm(b.q[0] - HOME))).index


def _interpolate_branch(robot: Robot, path: CartesianPath, br: BranchRun, s: NDArray, duration: float, samples: int,
                        methods: Sequence[str], method: str, payload: Payload | None,
                        scene: Scene | None = None) -> None:
    a, b = br.run  # type: ignore[misc]
    u = (s[a:b + 1] - s[a]) / (s[b] - s[a])
    frac = s[b] - s[a]
    targets = path.poses(s[a:b + 1])
    for m in methods:
        jt = JointTrajectory(br.track.q[a:b + 1], m, u_knots=u,  # type: ignore[arg-type]
                             velocity_limits=robot.velocity_limits,
                             duration=duration * frac)
        br.trajectories[m] = jt
        br.deviations[m] = verify_trajectory(robot, path, jt, samples, knot_targets=targets, scene=scene)
    main = br.trajectories[method]
    br.samples = main.sample(samples)
    br.torques = joint_torques(robot, br.samples.q, br.samples.qd, br.samples.qdd, payload)
    br.torque_stats = torque_stats(br.torques, robot.effort_limits)


def run_path(robot: Robot, name: str, path: CartesianPath, *, points: int = 21, bees: bool = True, samples: int = 1000,
             method: str = "quintic", payload: Payload | None = RATED_PAYLOAD, speed: float = DEFAULT_SPEED,
             counts: Sequence[int] = COUNTS, do_simulate: bool = True, sim_dt: float = 2e-3,
             bees_options: dict[str, Any] | None = None, progress: Callable[[str], None] = print,
             timing: bool = True, scene: Scene | None = None, clearance: float = DEMO_CLEARANCE,
             moves: bool = True) -> PathRun:
    """Steps 1-9 of the module docstring for one path (checked against ``scene`` with ``clearance`` [m] if given)."""
    timings: dict[str, float] = {}
    waited = 0.0  # for kernels still compiling in the background (kr16kin.study.warmup.ready), before each timing
    t = time.perf_counter()
    progress(f"[{name}] {points} accuracy points, {path.length * 1000:.0f} mm; analytic IK, all branches")
    an = track_path(robot, path, points, solver="analytic", q_start=HOME)
    timings["analytic_tracking_s"] = time.perf_counter() - t
    ba = None
    if bees:
        waited += ready("Bees Algorithm")
        t = time.perf_counter()
        progress(f"[{name}] Bees Algorithm IK, all branches, {points} points (polished)")
        opts = {"all_branches": True, "polish": True, **(bees_options or {})}
        t_ba = t

        def tick(k: int, n: int) -> None:
            if (k + 1) % max(1, n // 4) == 0 and k + 1 < n:
                progress(f"[{name}]   BA {k + 1}/{n} points ({time.perf_counter() - t_ba:.1f} s)")

        ba = track_path(robot, path, points, solver="bees", q_start=HOME, on_point=tick, **opts)
        timings["bees_tracking_s"] = time.perf_counter() - t
    rb = _ref_branch(an)
    ref, ref_err = None, None
    if rb is not None:
        t = time.perf_counter()
        progress(f"[{name}] reference: continuation of {an.branches[rb].name} in 5 mm steps (numeric IK)")
        q0 = an.branches[rb].q[np.flatnonzero(an.branches[rb].feasible)[0]]
        ref = reference_track(robot, path, q0, points, solver="numeric", max_restarts=0)
        both = ref.track.feasible & an.branches[rb].feasible
        ref_err = float(np.abs(ref.track.q[both] - an.branches[rb].q[both]).max()) if both.any() else None
        timings["reference_s"] = time.perf_counter() - t
    s = an.s
    runs = []
    for bt in an.branches:
        run = bt.longest_run()
        br = BranchRun(bt, run if run is not None and run[1] - run[0] >= 2 else None)
        if ba is not None:
            bb = ba.branches[bt.index]
            both = bb.feasible & bt.feasible
            if both.any():  # the same solution up to a winding (each track picks its own near its past)
                br.bees_q_error = float(np.abs(wrap_angle(bb.q[both] - bt.q[both])).max())
        runs.append(br)
    if scene is not None:
        waited += ready("collision prefilter")  # the FK verification checks the cell
    t = time.perf_counter()
    progress(f"[{name}] interpolation ({', '.join(METHODS)}), {samples}-sample FK verification, torques")
    # common duration: velocity-limited minimum over branches of the main method, or length / speed
    need = [path.length / speed]
    for br in runs:
        if br.run is not None:
            a, b = br.run
            u = (s[a:b + 1] - s[a]) / (s[b] - s[a])
            jt = JointTrajectory(br.track.q[a:b + 1], method, u_knots=u,  # type: ignore[arg-type]
                                 velocity_limits=robot.velocity_limits)
            need.append(jt.min_duration / (s[b] - s[a]))
    duration = float(max(need))
    for br in runs:
        if br.run is not None:
            _interpolate_branch(robot, path, br, s, duration, samples, METHODS, method, payload, scene)
    timings["interpolation_verification_torques_s"] = time.perf_counter() - t
    cell = None
    if scene is not None:
        t = time.perf_counter()
        progress(f"[{name}] every branch in the cell {scene.name!r}, clearance {clearance * 1e3:g} mm")
        cell = cell_verdicts(robot, scene, an, {br.track.index: br.samples for br in runs if br.samples is not None},
                             clearance=clearance, path=name)
        timings["cell_check_s"] = time.perf_counter() - t
    pr = PathRun(name, path, an, ba, ref, rb, ref_err, runs, duration, timings=timings, cell=cell)
    if timing:
        pr.timing = time_path(robot, name, path, an, payload=payload, samples=samples, progress=progress,
                              scene=scene, blocked=cell.blocked() if cell is not None else None)
        timings["timing_programs_s"] = pr.timing.time_s
    if moves:
        from .moves import plan_moves

        waited += ready("motion planner")
        pr.moves = plan_moves(robot, pr, HOME, scene=scene, clearance=clearance, payload=payload, samples=samples,
                              progress=progress)
        timings["planned_moves_s"] = pr.moves.time_s
    if do_simulate and rb is not None and runs[rb].run is not None:
        t = time.perf_counter()
        progress(f"[{name}] forward simulation (ABA, computed torque) of {an.branches[rb].name}")
        jt = runs[rb].trajectories[method]
        pr.simulation = simulate(robot, jt, payload=payload, dt=sim_dt)
        pr.simulation_deviation = path_deviation(robot, path, pr.simulation.q)
        if payload is not None and payload.mass > 0:
            wrong = Payload(0.9 * payload.mass, payload.com, 0.9 * payload.inertia)
            pr.mismatch_simulation = simulate(robot, jt, payload=payload, controller_payload=wrong, dt=sim_dt)
            pr.mismatch_deviation = path_deviation(robot, path, pr.mismatch_simulation.q)
        timings["simulation_s"] = time.perf_counter() - t
    if counts and rb is not None:
        t = time.perf_counter()
        progress(f"[{name}] accuracy points {', '.join(map(str, counts))} x {len(METHODS)} methods")
        pr.convergence = convergence(robot, path, rb, counts=counts, samples=samples, q_start=HOME)
        timings["convergence_s"] = time.perf_counter() - t
    pr.warmup_s = waited
    return pr


def run_demo(robot: Robot | None = None, *, points: int = 21, bees: bool = True, samples: int = 1000,
             method: str = "quintic", payload: Payload | None = RATED_PAYLOAD, speed: float = DEFAULT_SPEED,
             counts: Sequence[int] = COUNTS, do_simulate: bool = True, paths: dict[str, CartesianPath] | None = None,
             bees_options: dict[str, Any] | None = None, progress: Callable[[str], None] = print,
             timing: bool = True, scene: Scene | None | str = "demo", clearance: float = DEMO_CLEARANCE,
             moves: bool = True) -> DemoRun:
    """Run the demo on ``robot`` (default: the bundled KR 16-2) and return everything it computed.

    ``scene``: the cell collisions are checked against; ``"demo"`` (default) the demo cell on the
    bundled KR 16-2 (none on another robot), ``None`` no collision checks. ``clearance`` [m]:
    closer than this to the cell (or in a checked self pair) counts as colliding (default 20 mm).

    Raises:
        InputError: ``points < 2``, ``samples < 2``, an unknown ``method``, a non-positive ``speed``, a
            negative ``clearance``.
    """
    if not (isinstance(clearance, (int, float)) and np.isfinite(clearance) and clearance >= 0):
        raise InputError(f"clearance must be a finite distance >= 0 [m], got {clearance!r}")

    if method not in METHODS:
        raise InputError(f"method must be one of {METHODS}, got {method!r}")
    if not speed > 0:
        raise InputError(f"speed must be > 0 m/s, got {speed!r}")
    if int(samples) < 2:
        raise InputError(f"samples must be >= 2, got {samples!r}")
    if scene == "demo":
        scene = demo_cell() if robot is None or robot.name == "kuka_kr16_2" else None  # laid out for the KR 16-2
    elif scene is not None and not isinstance(scene, Scene):
        raise InputError(f"scene must be a kr16kin.cell.scene.Scene, 'demo' or None, got {scene!r}")
    robot = robot or Robot.kr16()
    paths = paths or demo_paths(robot)
    bees_msg = "not requested (bees=False)"
    if bees:
        bees, why = bees_status(robot)
        bees_msg = "" if bees else why
        if not bees:
            progress(f"Bees Algorithm NOT RUN: {why}; continuing with the analytic solver only")
    t_warm = time.perf_counter()
    # outside every timing; a cold cache compiled on every core, the kernels needed after the IK (BA, cell,
    # planner) in a helper process while this one compiles the closed form and goes on (run_path waits for
    # them); the demo solves one pose at a time (robot.ik): no batch kernel
    warm_up(steps_for(robot, ("analytic", "bees") if bees else ("analytic",), scene=scene, plan=moves),
            workers=os.cpu_count() or 1, later=LATER)
    warmup_s = time.perf_counter() - t_warm
    t0 = time.perf_counter()
    out = {name: run_path(robot, name, p, points=points, bees=bees, samples=samples, method=method,
                          payload=payload, speed=speed, counts=counts, do_simulate=do_simulate,
                          bees_options=bees_options, progress=progress, timing=timing, scene=scene,
                          clearance=clearance, moves=moves)
           for name, p in paths.items()}
    waited = sum(pr.warmup_s for pr in out.values())  # in the paths, for kernels compiling in the background
    return DemoRun(robot, out, method, points, samples, payload, speed, time.perf_counter() - t0 - waited,
                   bees_run=bool(bees), bees_message=bees_msg, scene=scene, warmup_s=warmup_s + waited,
                   clearance=float(clearance))
