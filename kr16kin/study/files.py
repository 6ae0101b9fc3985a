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
  ``.png`` (150 dpi), ``.svg`` and ``.pdf`` (:mod:`kr16kin.viz.demo_figures`; the data of Fig. 7
  is :func:`fig7_data` here);
* ``<path>_path.json``: the path itself (:mod:`kr16kin.motion.pathfile`; ``kr16kin view
  track --path line_path.json`` reads it back);
* with a cell (the demo cell by default): ``<path>_cell`` (every branch at the middle point
  in the cell, styled and labelled from the path's :class:`kr16kin.study.cell.CellVerdicts`,
  :func:`kr16kin.viz.cell_figure.fig_cell`, written by :mod:`kr16kin.viz.demo_figures`) and
  ``<path>_cell_legend.json`` (that figure's legend as drawn: label, line style, colour per entry);
* with planned moves (:mod:`kr16kin.study.moves`): ``<path>_moves.csv`` (per move ``approach``/``retreat``
  its samples, each move's time from 0: ``t_s``, ``q``, ``qd``, ``qdd``, the TCP ``x_m, y_m, z_m``) and the
  KRL modules ``<path>_approach.src/.dat``, ``<path>_retreat.src/.dat`` (``PTP`` to E6AXIS waypoints);
* whatever the ``path_writers`` given to :func:`write_outputs` add (the command line adds the
  cycle times and KRL programs of :func:`kr16kin.cli.program.write_demo_outputs`).

Then ``branches.html`` / ``track.html`` and ``summary.json`` (:mod:`kr16kin.study.summary`).
Units: SI and radians except the columns and keys whose names say ``_deg``.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..ik.result import label_branches
from ..motion.pathfile import path_to_dict
from ..motion.pathfile import write_csv as _csv
from ..poses import to_kuka
from .demo import BranchRun, DemoRun, PathRun
from .summary import json_default, summary_dict

__all__ = ["branch_label", "fig7_data", "point_times", "time_shift", "write_outputs"]

J = [f"a{i}" for i in range(1, 7)]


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


def time_shift(pr: PathRun, br: BranchRun) -> float:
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
        lab = branch_label(br)
        t0 = time_shift(pr, br)
        curves[lab] = (br.samples.t + t0, br.deviations[run.method].tcp)
        tk = point_times(pr, br, run.method)
        ok = np.isfinite(tk)
        points[lab] = (tk[ok] + t0, pr.analytic.targets[ok, :3, 3])
    return curves, points


def branch_label(br: BranchRun) -> str:
    """``"0 front/up/noflip"``: the branch's name on the figures."""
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
    if pr.moves is not None:
        files += _write_moves(run, pr, out)
    return files


def _write_moves(run: DemoRun, pr: PathRun, out: Path) -> list[Path]:
    """``<path>_moves.csv`` (every timed move's samples) and each move's KRL module."""
    done = [m for m in pr.moves.moves if m.samples is not None]
    if not done:
        return []
    rows = []
    for m in done:
        s = m.samples
        tcp = run.robot.fk_batch(s.q)[:, :3, 3]
        rows += [[m.name, *r] for r in np.column_stack([s.t, s.q, s.qd, s.qdd, tcp]).tolist()]
    files = [_csv(out / f"{pr.name}_moves.csv", ["move", "t_s"] + [f"q_{j}_rad" for j in J] + [f"qd_{j}_rad_s" for j in J]
                  + [f"qdd_{j}_rad_s2" for j in J] + ["x_m", "y_m", "z_m"], rows)]
    for m in done:
        if m.program is not None:
            files += list(m.program.write(out / f"{m.program.name}.src"))
    return files


PathWriter = Callable[..., list[Path]]


def write_outputs(run: DemoRun, out: Path, *, figures: bool = True, progress: Callable[[str], None] = print,
                  path_writers: Sequence[PathWriter] = (), pages: Callable[[DemoRun, Path], list[Path]] | None = None
                  ) -> list[Path]:
    """Write the demo's files into the existing folder ``out``; return their paths (``summary.json`` last).

    The CSV and JSON files are written here; the sections above this layer come as hooks (the
    command line passes them): ``path_writers``, each called as ``writer(run, path_run, out,
    figures=figures)`` for every path (the figures of :mod:`kr16kin.viz.demo_figures`, the cycle
    times and KRL programs), and ``pages(run, out)``, the browser pages. Every file they return
    is listed in ``summary.json`` like the others.

    A browser page that cannot be written (no WebGL scene, say) is reported in ``run.problems``,
    the progress and ``summary.json``, and the other files are still written.
    """
    files: list[Path] = []
    for pr in run.paths.values():
        files += _write_path(run, pr, out)
        for writer in path_writers:
            files += writer(run, pr, out, figures=figures)
    problems: list[str] = []
    if pages is not None:
        try:
            files += pages(run, out)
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
