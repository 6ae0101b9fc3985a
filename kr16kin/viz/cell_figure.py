"""The demo's cell figure: the obstacles, the path and every branch's posture, side and top view.

:func:`fig_cell` draws, in the robot's base frame (millimetres on the axes), the outline of
each obstacle of a :class:`kr16kin.cell.scene.Scene` projected on the x-z plane (side view) and
the x-y plane (top view) - the convex hull of its corners, or of points on its surface for
cylinders and spheres - the desired path, and each branch of the cell's verdicts
(:class:`kr16kin.study.cell.CellVerdicts`) as its arm's polyline (base, joint origins, flange) at
one accuracy point (the middle one, or the branch's nearest in-limit point), in the branch's
colour. Style and legend come from the verdicts and nothing else: dashed when the branch collides
somewhere along the path (closer than the clearance), solid when free, labelled with
:meth:`BranchVerdict.label` (what it hits, where, and its minimum clearance) - the same text as the
demo's summary. The legend as drawn (each entry's label, line style and colour, read back from
the figure) is written beside the images as ``<name>_legend.json``. The floor (anything below the
base plane) is left out of the top view. Agg backend, figure closed after writing.
"""

from __future__ import annotations

import json
from pathlib import Path as FilePath
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

from ..cell.scene import Box, Cylinder, Mesh, Scene, Sphere
from .figures import _plt, _save
from .style import branch_hex

__all__ = ["MOVE_COLOURS", "fig_cell", "outline_points"]

#: Colours of the planned moves' tool paths (approach, retreat).
MOVE_COLOURS = ("#c02890", "#d08000")


def outline_points(o: Any, T: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points ``(K, 3)`` of obstacle ``o`` at base-frame pose ``T`` whose hull is its outline [m]."""
    if isinstance(o, Box):
        h = np.asarray(o.size) / 2
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    elif isinstance(o, (Cylinder, Sphere)):
        a = np.linspace(0, 2 * np.pi, 48, endpoint=False)
        if isinstance(o, Cylinder):
            ring = np.stack([o.radius * np.cos(a), o.radius * np.sin(a)], 1)
            local = np.vstack([np.column_stack([ring, np.full(48, z)]) for z in (-o.length / 2, o.length / 2)])
        else:
            u = np.linspace(0, np.pi, 13)
            local = o.radius * np.array([[np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)]
                                         for t in u for p in a[::2]])
    elif isinstance(o, Mesh):
        try:
            local = np.asarray(o.geometry().vertices(), dtype=float)
        except Exception:  # noqa: BLE001 - an unreadable mesh is simply not drawn
            return np.zeros((0, 3))
    else:
        return np.zeros((0, 3))
    return local @ T[:3, :3].T + T[:3, 3]


def _hull(ax: Any, P: NDArray[np.float64], **style: Any) -> None:
    if len(P) < 3:
        return
    try:
        v = ConvexHull(P).vertices
    except Exception:  # noqa: BLE001 - degenerate (flat) outline: draw the points' extent
        v = np.array([np.argmin(P[:, 0]), np.argmax(P[:, 0])])
    ax.fill(*P[v].T, **style)


def fig_cell(path: str | FilePath, robot: Any, scene: Scene, tracking: Any, verdicts: Any, point: int | None = None,
             *, desired: NDArray[np.float64] | None = None, title: str = "",
             moves: dict[str, NDArray[np.float64]] | None = None) -> list[FilePath]:
    """Write the cell figure (see the module docstring) for accuracy point ``point`` (default: the middle),
    as PNG, SVG and PDF like the demo's other figures (:func:`kr16kin.viz.figures._save`), and its legend
    as JSON; return the paths.

    Args:
        tracking: the :class:`kr16kin.motion.tracking.Tracking` the verdicts were made on (the postures).
        verdicts: its :class:`kr16kin.study.cell.CellVerdicts` (styles and labels).
        desired: ``(K, 3)`` the path [m, base frame] (default: the tracking's accuracy points).
        moves: per label, the TCP's path ``(K, 3)`` [m, base frame] of a planned move, drawn dotted.
    """
    plt = _plt()

    k = len(tracking.s) // 2 if point is None else int(point)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.6))
    views = ((0, 2, "x [mm]", "z [mm]", "side view (x-z)"), (0, 1, "x [mm]", "y [mm]", "top view (x-y)"))
    for o, T in zip(scene, scene.poses_in_base()):
        P = outline_points(o, T) * 1000
        for ax, (i, j, *_rest) in zip(axes, views):
            if j == 1 and len(P) and P[:, 2].max() <= 1e-6:
                continue  # the floor would cover the top view
            _hull(ax, P[:, [i, j]], color="0.55", alpha=0.35, lw=0)
            if len(P):
                c = P.mean(0)
                ax.annotate(o.name, (c[i], c[j]), ha="center", va="center", fontsize=8, color="0.25")
    line = (tracking.targets[:, :3, 3] if desired is None else np.asarray(desired)) * 1000
    by_index = {b.index: b for b in tracking.branches}
    for v in verdicts.branches:
        b = by_index[v.index]
        at = min(v.points, key=lambda p: (abs(p - k), p))  # the middle point, or the nearest in the limits
        q = b.q[at]
        pts = np.vstack([np.zeros(3), robot.joint_origins(q), robot.fk(q)[:3, 3]]) * 1000
        label = v.label() + ("" if at == k else f" [drawn at point {at}]")
        for ax, (i, j, *_rest) in zip(axes, views):
            ax.plot(pts[:, i], pts[:, j], "--" if v.collides else "-", color=branch_hex(v.index), lw=2.2,
                    marker="o", ms=3.5, label=label if ax is axes[0] else None)
    for ax, (i, j, xl, yl, name) in zip(axes, views):
        ax.plot(line[:, i], line[:, j], color="#1060d0", lw=2.5, label="path" if ax is axes[0] else None)
        ax.plot(*line[k, [i, j]], "*", color="#1060d0", ms=12)
        for (lab, P), c in zip((moves or {}).items(), MOVE_COLOURS):
            ax.plot(P[:, i] * 1000, P[:, j] * 1000, ":", color=c, lw=2.2, label=lab if ax is axes[0] else None)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(name)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    axes[0].set_xlim(-1400, 1700)
    axes[0].set_ylim(-100, 2100)
    axes[1].set_xlim(-1400, 1700)
    axes[1].set_ylim(-1000, 1000)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=1, fontsize=7, frameon=False)
    fig.suptitle(title or f"{scene.name}: every in-limit branch at accuracy point {k} "
                          f"(dashed: closer than {verdicts.clearance * 1e3:g} mm somewhere on the path)")
    fig.tight_layout(rect=(0, max(0.26, 0.04 + 0.03 * len(labels)), 1, 0.95))  # room for the legend below
    legend = [{"label": t, "linestyle": h.get_linestyle(), "color": plt.matplotlib.colors.to_hex(h.get_color())}
              for h, t in zip(handles, labels)]
    p = FilePath(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    files = _save(fig, p)
    j = p.with_name(p.stem + "_legend.json")
    j.write_text(json.dumps({"format": "kr16kin.cell-figure-legend", "format_version": 1, "point": k,
                             "clearance_m": verdicts.clearance, "entries": legend}, indent=1) + "\n")
    return [*files, j]
