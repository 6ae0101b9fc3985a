"""The demo's figures and browser pages, written for :func:`kr16kin.study.files.write_outputs`.

* :func:`path_figures`: per path the paper's Figs. 6-9 (:mod:`kr16kin.viz.figures`; Fig. 7 from
  :func:`kr16kin.study.files.fig7_data`: each accuracy point at the time its branch passes it)
  and, with a cell, the cell figure (:mod:`kr16kin.viz.cell_figure`), each as PNG, SVG, PDF;
* :func:`pages`: ``branches.html`` and ``track.html`` (:mod:`kr16kin.viz`).

They sit in the viz layer (the study layer below it does not draw); the command line passes
them to ``write_outputs`` as hooks.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..study.demo import DemoRun, PathRun
from ..motion.interpolation import SampledTrajectory
from ..study.files import branch_label, fig7_data, point_times, time_shift
from ..study.moves import cycle
from . import _viewer, save_branches_html, save_track_html
from .cell_figure import fig_cell
from .figures import fig_deviation, fig_flange_xyz, fig_joint_angles, fig_torques

__all__ = ["pages", "path_figures"]


def path_figures(run: DemoRun, pr: PathRun, out: Path, *, figures: bool = True) -> list[Path]:
    """The paper's Figs. 6-9 of one path (and the cell figure with a cell), each as PNG, SVG and PDF."""
    if not figures:
        return []

    done = [b for b in pr.branches if b.samples is not None]
    s, D = pr.analytic.s, pr.duration
    series = {branch_label(b): (b.samples.t + time_shift(pr, b), b.samples.q) for b in done}
    knots, bees = {}, {}
    for b in done:
        t = point_times(pr, b, run.method) + time_shift(pr, b)
        k = np.flatnonzero(b.track.feasible & np.isfinite(t))
        knots[branch_label(b)] = (t[k], b.track.q[k])
        if pr.bees is not None:
            bb = pr.bees.branches[b.track.index]
            k = np.flatnonzero(bb.feasible & np.isfinite(t))
            if len(k):
                bees[branch_label(b)] = (t[k], bb.q[k])
    ref = None
    rb = pr.reference_branch
    if pr.reference is not None and rb is not None and pr.branches[rb].samples is not None:
        b = pr.branches[rb]
        a, e = b.run
        sd = pr.reference.s_dense
        ok = np.all(np.isfinite(pr.reference.q_dense), axis=1) & (sd >= s[a]) & (sd <= s[e])
        t_ref = s[a] * D + b.trajectories[run.method].time_at((sd[ok] - s[a]) / (s[e] - s[a]))
        ref = (t_ref, pr.reference.q_dense[ok])
    files = fig_joint_angles(out / f"{pr.name}_fig6_joints.png", series, knots, bees or None, ref,
                             title=f"{pr.name}: joint angles by branch ({run.method}; dots analytic IK"
                                   f"{', x BA' if bees else ''})")
    curves, points = fig7_data(run, pr)
    files += fig_flange_xyz(out / f"{pr.name}_fig7_xyz.png", curves, points,
                            title=f"{pr.name}: TCP x, y, z by branch, accuracy points at the times each branch "
                                  "passes them")
    dev = {branch_label(b): (b.samples.t + time_shift(pr, b), b.deviations[run.method].position) for b in done}
    if pr.simulation is not None and pr.simulation_deviation is not None:
        dev["simulation (ABA)"] = (pr.simulation.t + time_shift(pr, pr.branches[rb]), pr.simulation_deviation.position)
    files += fig_deviation(out / f"{pr.name}_fig8_deviation.png", dev,
                           title=f"{pr.name}: distance of the TCP to the path ({run.method})")
    tau = {branch_label(b): (b.samples.t + time_shift(pr, b), b.torques) for b in done}
    files += fig_torques(out / f"{pr.name}_fig9_torques.png", tau, run.robot.effort_limits,
                         title=f"{pr.name}: joint torques by branch (payload "
                               f"{run.payload.mass if run.payload else 0:g} kg)")
    files += _moves_figure(run, pr, out)
    if run.scene is not None and pr.cell is not None:
        moves = {f"{m.name} (planned, branch {pr.moves.branch}): tool path": run.robot.fk_batch(m.samples.q)[:, :3, 3]
                 for m in (pr.moves.moves if pr.moves is not None else []) if m.samples is not None}
        files += fig_cell(out / f"{pr.name}_cell.png", run.robot, run.scene, pr.analytic, pr.cell,
                          desired=pr.path.positions(np.linspace(0, 1, 200)), moves=moves,
                          title=f"{pr.name} in {run.scene.name}: every in-limit branch at the middle accuracy point "
                                f"(dashed: closer than {pr.cell.clearance * 1e3:g} mm somewhere on the path)")
    return files


def _moves_figure(run: DemoRun, pr: PathRun, out: Path) -> list[Path]:
    """``<path>_moves``: the joint angles of approach, the path and retreat against the cycle's time."""
    cyc = cycle(pr)
    if cyc is None:
        return []
    motion, spans = cyc
    series = {f"{name} ({a:.2f}-{b:.2f} s)": (motion.t[m], motion.q[m])
              for name, a, b in spans for m in [(motion.t >= a) & (motion.t <= b)]}
    return fig_joint_angles(out / f"{pr.name}_moves.png", series,
                            title=f"{pr.name}: home -> path start -> path end -> home, joint angles (moves planned "
                                  f"around {run.scene.name if run.scene is not None else 'no cell'}, "
                                  "time-optimal with the payload, stopping at every waypoint)")


def pages(run: DemoRun, out: Path) -> list[Path]:
    """``branches.html`` (the branches at the middle point of the first path), ``track.html`` (its
    reference branch moving along it) and ``cycle.html`` (home -> each path -> home: the planned moves and
    the paths, animated in the cell, the tool's path drawn)."""
    pr = next(iter(run.paths.values()))
    mid = len(pr.analytic.results) // 2
    files = [Path(save_branches_html(run.robot, pr.analytic.results[mid], out / "branches.html", scene=run.scene))]
    if pr.reference_branch is not None and pr.branches[pr.reference_branch].samples is not None:
        desired = pr.path.positions(np.linspace(0, 1, 200))
        files.append(Path(save_track_html(run.robot, pr.branches[pr.reference_branch].samples, out / "track.html",
                                          desired_path=desired, points=pr.analytic.targets[:, :3, 3],
                                          scene=run.scene)))
    files += _cycle_page(run, out)
    return files


def _cycle_page(run: DemoRun, out: Path) -> list[Path]:
    parts = [c for c in (cycle(pr) for pr in run.paths.values()) if c is not None]
    if not parts:
        return []
    t, q, t0, names = [], [], 0.0, []
    for k, (motion, spans) in enumerate(parts):
        keep = slice(1 if k else 0, None)  # every cycle starts and ends at home, at rest
        t.append(motion.t[keep] + t0)
        q.append(motion.q[keep])
        t0 += float(motion.t[-1])
        names.append(spans[1][0])
    zeros = np.zeros((sum(len(x) for x in t), run.robot.dof))
    whole = SampledTrajectory(np.concatenate(t), np.vstack(q), zeros, zeros)
    with _viewer()(run.robot, scene=run.scene) as v:
        v.show_plan(whole, label=f"home -> {' -> home -> '.join(names)} -> home: planned moves (PTP) and paths, "
                                 f"{t0:.2f} s")
        return [v.save_html(out / "cycle.html")]
