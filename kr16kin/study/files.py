"""The demo's files, written into one folder: CSV, figures (PNG, SVG, PDF), path JSON, browser pages.

Per path (``line``, ``arc``):

* ``<path>_points.csv``: every solver x branch x accuracy point: ``solver, branch, name, k,
  s, t_s, feasible, reason, q_a1_rad .. q_a6_rad``; ``t_s`` is the time at which that
  branch's interpolated trajectory (the one in ``<path>_branch<b>.csv``) passes the point,
  ``nan`` where the branch does not pass it (as ``q`` at infeasible points);
* ``<path>_branch<b>.csv``: the sampled trajectory of branch ``b``, all numbers: ``t_s,
  branch, status, turn`` (KUKA S/T of each sample's configuration), ``q``, ``qd``, ``qdd``, ``tau``,
  the TCP ``x_m, y_m, z_m, a_deg, b_deg, c_deg`` (KUKA A, B, C) and its deviation from
  the path; branches that follow no part of the path have no file and are listed with
  their reason in ``summary.json`` (``paths.<path>.absent_branches``);
* ``<path>_reference.csv``, ``<path>_simulation*.csv``, ``<path>_convergence.csv``;
* ``<path>_fig6_joints``, ``_fig7_xyz``, ``_fig8_deviation``, ``_fig9_torques``, each as
  ``.png`` (150 dpi), ``.svg`` and ``.pdf``;
* ``<path>_path.json``: the path itself (:mod:`kr16kin.motion.pathfile`; ``kr16kin view
  track --path line_path.json`` reads it back);
* with a cell (the demo cell by default): ``<path>_cell`` (every branch at the middle point
  in the cell, :func:`kr16kin.viz.cell_figure.fig_cell`);
* whatever the ``path_writers`` given to :func:`write_outputs` add (the command line adds the
  cycle times and KRL programs of :func:`kr16kin.cli.program.write_demo_outputs`).

Then ``branches.html`` / ``track.html`` and ``summary.json`` (:mod:`kr16kin.study.summary`).
Units: SI and radians except the columns and keys whose names say ``_deg``.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..ik.result import label_branches
from ..motion.pathfile import path_to_dict
from ..poses import to_kuka
from .demo import BranchRun, DemoRun, PathRun
from .summary import json_default, summary_dict

__all__ = ["fig7_data", "point_times", "write_outputs"]

J = [f"a{i}" for i in range(1, 7)]


def _csv(path: Path, header: list[str], rows: Any) -> Path:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([f"{x:.12g}" if isinstance(x, (float, np.floating)) else x for x in r])
    return path


def point_times(pr: PathRun, br: BranchRun, method: str) -> NDArray[np.float64]:
    """``(P,)`` times [s] at which branch ``br``'s trajectory passes each accuracy point (NaN where it does not).

    The trajectory interpolates the knots ``s[a..e]`` of its run; the time of knot ``k`` is the
    rest-to-rest time law inverted at ``u_k = (s_k - s_a) / (s_e - s_a)``
    (:meth:`~kr16kin.motion.interpolation.JointTrajectory.time_at`).
    """
    s = pr.analytic.s
    t = np.full(len(s), np.nan)
    if br.run is None or method not in br.trajectories:
        return t
    a, e = br.run
    k = np.arange(a, e + 1)
    t[k] = br.trajectories[method].time_at((s[k] - s[a]) / (s[e] - s[a]))
    return t


def _shift(pr: PathRun, br: BranchRun) -> float:
    """Where a branch's time 0 sits on the figures' axis: its run starts at ``s_a * duration``."""
    return float(pr.analytic.s[br.run[0]] * pr.duration) if br.run is not None else 0.0


Curves = dict[str, tuple[NDArray, NDArray]]


def fig7_data(run: DemoRun, pr: PathRun) -> tuple[Curves, Curves]:
    """The data behind Fig. 7: per branch label, the TCP curve ``(t, xyz)`` and the accuracy points
    ``(t_k, p_k)`` at the times that branch's trajectory passes them (same time axis)."""
    curves, points = {}, {}
    for br in pr.branches:
        if br.samples is None:
            continue
        lab = _label(br)
        t0 = _shift(pr, br)
        curves[lab] = (br.samples.t + t0, br.deviations[run.method].tcp)
        tk = point_times(pr, br, run.method)
        ok = np.isfinite(tk)
        points[lab] = (tk[ok] + t0, pr.analytic.targets[ok, :3, 3])
    return curves, points


def _label(br: BranchRun) -> str:
    return f"{br.track.index} {br.track.name}"


def _write_points(run: DemoRun, pr: PathRun, out: Path) -> Path:
    times = {br.track.index: point_times(pr, br, run.method) for br in pr.branches}
    rows = []
    for trk in (pr.analytic, pr.bees):
        if trk is None:
            continue
        for bt in trk.branches:
            t = times[bt.index]
            for k in range(len(trk.s)):
                rows.append([trk.solver, bt.index, bt.name, k, trk.s[k], float(t[k]), int(bt.feasible[k]),
                             bt.reasons[k], *bt.q[k]])
    return _csv(out / f"{pr.name}_points.csv", ["solver", "branch", "name", "k", "s", "t_s", "feasible", "reason",
                                                 *(f"q_{j}_rad" for j in J)], rows)


def _write_branch(run: DemoRun, pr: PathRun, br: BranchRun, out: Path) -> Path:
    sm, dev = br.samples, br.deviations[run.method]  # same sample times
    labels = label_branches(run.robot, sm.q)
    abc = to_kuka(run.robot.fk_batch(sm.q))[:, 3:]
    cols = (["t_s", "branch", "status", "turn"] + [f"q_{j}_rad" for j in J] + [f"qd_{j}_rad_s" for j in J]
            + [f"qdd_{j}_rad_s2" for j in J] + [f"tau_{j}_Nm" for j in J]
            + ["x_m", "y_m", "z_m", "a_deg", "b_deg", "c_deg", "dev_position_m", "dev_orientation_rad"])
    data = np.column_stack([sm.q, sm.qd, sm.qdd, br.torques, dev.tcp, abc, dev.position, dev.orientation])
    rows = ([float(t), br.track.index, lb.status, lb.turn, *d]
            for t, lb, d in zip(sm.t, labels, data.tolist()))
    return _csv(out / f"{pr.name}_branch{br.track.index}.csv", cols, rows)


def _write_path(run: DemoRun, pr: PathRun, out: Path) -> list[Path]:
    files = [_write_points(run, pr, out)]
    files += [_write_branch(run, pr, br, out) for br in pr.branches if br.samples is not None]
    if pr.reference is not None:
        files.append(_csv(out / f"{pr.name}_reference.csv", ["s"] + [f"q_{j}_rad" for j in J],
                          np.column_stack([pr.reference.s_dense, pr.reference.q_dense]).tolist()))
    for sim, dev, tag in ((pr.simulation, pr.simulation_deviation, "simulation"),
                          (pr.mismatch_simulation, pr.mismatch_deviation, "simulation_mismatch")):
        if sim is not None and dev is not None:
            files.append(_csv(out / f"{pr.name}_{tag}.csv",
                              ["t_s"] + [f"q_{j}_rad" for j in J] + [f"tau_{j}_Nm" for j in J]
                              + ["x_m", "y_m", "z_m", "dev_position_m", "dev_orientation_rad", "joint_error_rad"],
                              np.column_stack([sim.t, sim.q, sim.tau, dev.tcp, dev.position, dev.orientation,
                                               sim.tracking_error]).tolist()))
    if pr.convergence:
        keys = ["n", "method", "complete", "max_position_m", "rms_position_m", "max_orientation_rad",
                "rms_orientation_rad", "max_knot_position_m", "duration_s"]
        files.append(_csv(out / f"{pr.name}_convergence.csv", keys, [[r.get(k) for k in keys] for r in pr.convergence]))
    p = out / f"{pr.name}_path.json"
    p.write_text(json.dumps(path_to_dict(pr.path), indent=1))
    files.append(p)
    return files


def _figures(run: DemoRun, pr: PathRun, out: Path) -> list[Path]:
    from ..viz.figures import fig_deviation, fig_flange_xyz, fig_joint_angles, fig_torques

    done = [b for b in pr.branches if b.samples is not None]
    s, D = pr.analytic.s, pr.duration
    series = {_label(b): (b.samples.t + _shift(pr, b), b.samples.q) for b in done}
    knots, bees = {}, {}
    for b in done:
        t = point_times(pr, b, run.method) + _shift(pr, b)
        k = np.flatnonzero(b.track.feasible & np.isfinite(t))
        knots[_label(b)] = (t[k], b.track.q[k])
        if pr.bees is not None:
            bb = pr.bees.branches[b.track.index]
            k = np.flatnonzero(bb.feasible & np.isfinite(t))
            if len(k):
                bees[_label(b)] = (t[k], bb.q[k])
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
    dev = {_label(b): (b.samples.t + _shift(pr, b), b.deviations[run.method].position) for b in done}
    if pr.simulation is not None and pr.simulation_deviation is not None:
        dev["simulation (ABA)"] = (pr.simulation.t + _shift(pr, pr.branches[rb]), pr.simulation_deviation.position)
    files += fig_deviation(out / f"{pr.name}_fig8_deviation.png", dev,
                           title=f"{pr.name}: distance of the TCP to the path ({run.method})")
    tau = {_label(b): (b.samples.t + _shift(pr, b), b.torques) for b in done}
    files += fig_torques(out / f"{pr.name}_fig9_torques.png", tau, run.robot.effort_limits,
                         title=f"{pr.name}: joint torques by branch (payload "
                               f"{run.payload.mass if run.payload else 0:g} kg)")
    if run.scene is not None:
        from ..viz.cell_figure import fig_cell

        files += fig_cell(out / f"{pr.name}_cell.png", run.robot, run.scene, pr.analytic,
                          desired=pr.path.positions(np.linspace(0, 1, 200)),
                          title=f"{pr.name} in {run.scene.name}: every branch at the middle accuracy point")
    return files


def _html(run: DemoRun, out: Path) -> list[Path]:
    from ..viz import save_branches_html, save_track_html

    pr = next(iter(run.paths.values()))
    mid = len(pr.analytic.results) // 2
    files = [Path(save_branches_html(run.robot, pr.analytic.results[mid], out / "branches.html", scene=run.scene))]
    if pr.reference_branch is not None and pr.branches[pr.reference_branch].samples is not None:
        desired = pr.path.positions(np.linspace(0, 1, 200))
        files.append(Path(save_track_html(run.robot, pr.branches[pr.reference_branch].samples, out / "track.html",
                                          desired_path=desired, points=pr.analytic.targets[:, :3, 3],
                                          scene=run.scene)))
    return files


PathWriter = Callable[..., list[Path]]


def write_outputs(run: DemoRun, out: Path, *, figures: bool = True, html: bool = True,
                  progress: Callable[[str], None] = print, path_writers: Sequence[PathWriter] = ()) -> list[Path]:
    """Write the demo's files into the existing folder ``out``; return their paths (``summary.json`` last).

    ``path_writers``: more sections, each called as ``writer(run, path_run, out, figures=figures)``
    for every path and returning the files it wrote (listed in ``summary.json`` like the others).

    A browser page that cannot be written (no WebGL scene, say) is reported in ``run.problems``,
    the progress and ``summary.json``, and the other files are still written.
    """
    files: list[Path] = []
    for pr in run.paths.values():
        files += _write_path(run, pr, out)
        if figures:
            files += _figures(run, pr, out)
        for writer in path_writers:
            files += writer(run, pr, out, figures=figures)
    problems: list[str] = []
    if html:
        try:
            files += _html(run, out)
        except Exception as exc:  # noqa: BLE001 - reported (progress, summary.json, exit status), not hidden
            problems.append(f"browser pages NOT written: {type(exc).__name__}: {exc}")
            progress(problems[-1])
    p = out / "summary.json"
    summary = summary_dict(run)
    summary["problems"] = problems
    summary["files"] = sorted(f.name for f in [*files, p])
    p.write_text(json.dumps(summary, indent=1, default=json_default))
    files.append(p)
    run.problems = problems
    return files
