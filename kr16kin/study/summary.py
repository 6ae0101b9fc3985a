"""The demo's ``summary.json`` (:func:`summary_dict`) and its terminal table (:func:`print_summary`).

``summary.json`` is a JSON document like every other the command line writes: a top-level
``"format": "kr16kin.demo-summary"`` and ``"format_version"``, units in the keys (``_m``,
``_rad``, ``_s``, ``_Nm``, ...; counts and indices bare), the branches that have no
trajectory listed with their reason (``paths.<path>.absent_branches``), the planned moves
(``paths.<path>.moves``: branch, per move its waypoints, timing and program, or why not), and the
files written (``files``).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..motion.interpolation import METHODS
from ..poses import to_kuka
from .cell import point_ranges as _ranges
from .cell import scene_lines, scene_summary
from .demo import DemoRun, PathRun

__all__ = ["FORMAT", "FORMAT_VERSION", "absent_branches", "json_default", "print_summary", "summary_dict"]

FORMAT = "kr16kin.demo-summary"
FORMAT_VERSION = 1


def json_default(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    raise TypeError(type(x))


# ----------------------------------------------------------------------------- summary


def absent_branches(pr: PathRun) -> list[dict[str, Any]]:
    """The branches without a trajectory on the path (no ``<path>_branch<b>.csv``), each with why."""
    out = []
    for br in pr.branches:
        if br.run is not None:
            continue
        t = br.track
        reasons = sorted({r for r in t.reasons if r})
        if t.n_feasible == 0:
            why = "infeasible at every accuracy point: " + "; ".join(reasons)
        else:
            longest = t.longest_run()
            n = 0 if longest is None else longest[1] - longest[0] + 1
            why = (f"feasible at {t.n_feasible} of {len(t.feasible)} accuracy points, at most {n} in a row "
                   f"(a trajectory needs 3); elsewhere: " + "; ".join(reasons))
        out.append({"index": t.index, "name": t.name, "reason": why})
    return out


def _tool(run: DemoRun) -> dict[str, float] | None:
    T = run.robot.tool
    if np.array_equal(T, np.eye(4)):
        return None
    return dict(zip(("X_mm", "Y_mm", "Z_mm", "A_deg", "B_deg", "C_deg"), (float(x) for x in to_kuka(T))))


def summary_dict(run: DemoRun) -> dict[str, Any]:
    """Every scalar result of the demo, JSON-ready (SI units, radians; units in the keys).

    ``time_s`` is the run without ``warmup_s`` (loading or compiling the kernels), and each
    path's ``timings_s`` exclude it too.
    """
    d: dict[str, Any] = {"format": FORMAT, "format_version": FORMAT_VERSION, "robot": run.robot.name,
                         "tool": _tool(run), "points": run.points, "samples": run.samples, "method": run.method,
                         "payload": run.payload.to_dict() if run.payload else None, "speed_m_s": run.speed,
                         "time_s": run.time_s, "warmup_s": run.warmup_s,
                         "bees": {"run": run.bees_run, "reason_not_run": run.bees_message}, "paths": {},
                         "scene": scene_summary(run)}
    for pr in run.paths.values():
        p: dict[str, Any] = {"length_m": pr.path.length, "duration_s": pr.duration, "timings_s": pr.timings,
                             "reference_branch": pr.reference_branch, "reference_q_error_rad": pr.reference_q_error,
                             "reference_lost_at_fraction": pr.reference.lost_at if pr.reference else None,
                             "absent_branches": absent_branches(pr), "branches": []}
        for br in pr.branches:
            b = br.track.to_dict()
            b["interpolated_run"] = br.run
            b["bees"] = pr.bees.branches[br.track.index].to_dict() if pr.bees is not None else None
            b["bees_q_error_rad"] = br.bees_q_error
            b["deviation"] = {m: dv.to_dict() for m, dv in br.deviations.items()}
            b["fit_residual_rad"] = {m: jt.fit_residual.tolist() for m, jt in br.trajectories.items()}
            b["min_duration_s"] = {m: jt.min_duration for m, jt in br.trajectories.items()}
            b["torques"] = br.torque_stats.to_dict() if br.torque_stats else None
            p["branches"].append(b)
        for tag, sim, dev in (("simulation", pr.simulation, pr.simulation_deviation),
                              ("simulation_mismatch", pr.mismatch_simulation, pr.mismatch_deviation)):
            if sim is not None and dev is not None:
                p[tag] = {"deviation": dev.to_dict(), "max_joint_error_rad": float(sim.tracking_error.max()),
                          "saturated": sim.saturated}
        p["convergence"] = pr.convergence
        p["timing"] = pr.timing.to_dict() if pr.timing is not None else None
        p["moves"] = pr.moves.to_dict() if pr.moves is not None else None
        d["paths"][pr.name] = p
    return d


def print_summary(run: DemoRun, file: Any = None,
                  path_sections: Sequence[Callable[[PathRun, Any], None]] = ()) -> None:
    """The terminal table (degrees, micrometres); ``path_sections(path_run, file)`` add lines per path."""
    f = file or sys.stdout
    if run.bees_run:
        print("Bees Algorithm: run on every accuracy point (all_branches, polished); columns 'BA feas', 'BA-an deg'",
              file=f)
    else:
        print(f"Bees Algorithm: NOT RUN - {run.bees_message}", file=f)
    for pr in run.paths.values():
        print(f"\n== {pr.name}: {pr.path.length * 1000:.0f} mm, {run.points} points, duration {pr.duration:.2f} s "
              f"(interpolation {run.method}, payload {run.payload.mass if run.payload else 0:g} kg)", file=f)
        hdr = (f"{'branch':<22}{'feasible':>9}{'step deg':>9}  " + "".join(f"{m + ' um':>11}" for m in METHODS)
               + f"{'peak/limit':>11}{'BA feas':>8}{'BA-an deg':>10}")
        print(hdr, file=f)
        for br in pr.branches:
            t = br.track
            devs = "".join(f"{br.deviations[m].max_position * 1e6:>11.3g}" if m in br.deviations else f"{'-':>11}"
                           for m in METHODS)
            ratio = f"{br.torque_stats.peak_ratio.max():>11.2f}" if br.torque_stats else f"{'-':>11}"
            bf = f"{pr.bees.branches[t.index].n_feasible:>8}" if pr.bees is not None else f"{'-':>8}"
            be = f"{np.degrees(br.bees_q_error):>10.2e}" if br.bees_q_error is not None else f"{'-':>10}"
            print(f"{t.index} {t.name:<20}{t.n_feasible:>5}/{len(t.feasible):<3}{np.degrees(t.max_step):>9.2f}  "
                  f"{devs}{ratio}{bf}{be}", file=f)
            bad = [k for k, r in enumerate(t.reasons) if r]
            if bad:
                print(f"{'':<4}infeasible at {_ranges(bad)}: {t.reasons[bad[0]]}"
                      f"{' (first; all in summary.json)' if len(set(t.reasons[k] for k in bad)) > 1 else ''}", file=f)
        if pr.reference is not None:
            err = f"{np.degrees(pr.reference_q_error):.2e} deg" if pr.reference_q_error is not None else "n/a"
            lost = f", lost at s = {pr.reference.lost_at:.3f}" if pr.reference.lost_at is not None else ""
            print(f"reference (numeric continuation, branch {pr.reference_branch}): max |q_ref - q_analytic| {err}"
                  f"{lost}", file=f)
        for tag, dev in (("simulation, exact payload", pr.simulation_deviation),
                         ("simulation, payload 10 % off in the controller", pr.mismatch_deviation)):
            if dev is not None:
                print(f"{tag}: flange within {dev.max_position * 1e6:.3g} um of the path "
                      f"(RMS {dev.rms_position * 1e6:.3g} um)", file=f)
        if pr.convergence:
            print("max deviation [um] by number of accuracy points:", file=f)
            ns = sorted({r["n"] for r in pr.convergence})
            print(f"  {'method':<9}" + "".join(f"{n:>11}" for n in ns), file=f)
            for m in METHODS:
                cells = []
                for n in ns:
                    r = next(r for r in pr.convergence if r["n"] == n and r["method"] == m)
                    cells.append(f"{r['max_position_m'] * 1e6:>11.3g}" if r.get("complete") else f"{'infeas.':>11}")
                print(f"  {m:<9}" + "".join(cells), file=f)
        for section in path_sections:
            section(pr, f)
        for line in scene_lines(run, pr):
            print(line, file=f)
        for line in pr.moves.lines() if pr.moves is not None else ():
            print(line, file=f)
        print("timings: " + ", ".join(f"{k[:-2]} {v:.2f} s" for k, v in pr.timings.items()), file=f)
