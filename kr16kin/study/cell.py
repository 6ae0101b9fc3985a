"""The demo's cell: the KR 16-2 on the floor, a table under the demo paths, a pillar beside the robot.

``cell.toml`` beside this module (package data), millimetres and degrees, cell frame at a
floor corner and the robot mounted at (1500, 2000) mm turned 90 deg. In the robot's base
frame: the table (0.7 x 0.9 x 0.75 m) stands under the line and the arc of
:func:`kr16kin.study.demo.demo_paths` (x from 0.45 to 1.15 m), so the elbow-down branches
(front/down) hit it with the link arm; the pillar (radius 80 mm) stands at
(-0.10, -0.36) m, where the link arm of the shoulder-back branches (A1 near 180 deg, the
link arm on the robot's -y side) passes, so back/down is blocked along both paths; the
fence behind the robot and a fixture on the table block nothing on the demo paths but
count in the benchmark (5 obstacles). front/up (noflip and flip) stays free.

:func:`cell_points` checks every branch of the demo's (collision-free) study at its accuracy
points against the cell; :func:`scene_summary` and :func:`scene_lines` give the demo's
``summary.json`` and terminal summary their cell part (which branches the cell blocks, where
and with what, and the dense check of each interpolated run). The cell reports; it does not
remove branches from the study.
"""

from __future__ import annotations

from importlib import resources
from typing import Any

import numpy as np

from ..collision import first_collision, in_collision, pair_label
from ..motion.tracking import Tracking
from ..robot import Robot
from ..scene import Scene

__all__ = ["cell_points", "demo_cell", "point_ranges", "scene_summary", "scene_lines"]


def demo_cell() -> Scene:
    """The demo's :class:`kr16kin.scene.Scene` (read from the packaged ``cell.toml``)."""
    with resources.as_file(resources.files("kr16kin.study") / "cell.toml") as p:
        return Scene.load(p)


def point_ranges(idx: list[int]) -> str:
    """``[0, 1, 2, 5]`` -> ``"points 0-2, 5"``."""
    parts, start = [], idx[0]
    for a, b in zip(idx, idx[1:] + [None]):
        if b != a + 1:
            parts.append(f"{start}-{a}" if a > start else f"{a}")
            start = b
    return ("point " if len(idx) == 1 else "points ") + ", ".join(parts)


def cell_points(robot: Robot, scene: Scene, tracking: Tracking) -> dict[int, dict[str, Any]]:
    """Per branch index, the accuracy points where its (feasible) configuration collides, and with what.

    ``{index: {"points": [k, ...], "pairs": ["link_2 vs table", ...]}}``, only branches with a
    collision; a point where the branch has no solution is not checked.
    """
    out: dict[int, dict[str, Any]] = {}
    for b in tracking.branches:
        k = np.flatnonzero(b.feasible)
        if not len(k):
            continue
        hit = k[in_collision(robot, b.q[k], scene)]  # one batched query, then the pair of each hit
        if len(hit):
            pairs = {pair_label(first_collision(robot, b.q[i], scene)) for i in hit}
            out[b.index] = {"points": [int(i) for i in hit], "pairs": sorted(pairs)}
    return out


def scene_summary(run: Any) -> dict[str, Any] | None:
    """The cell part of ``summary.json``: obstacles, mount, and per path the branches collision blocks."""
    scene = run.scene
    if scene is None:
        return None
    out: dict[str, Any] = {"name": scene.name, "obstacles": scene.names, "mount_m": scene.mount.tolist(), "paths": {}}
    for pr in run.paths.values():
        out["paths"][pr.name] = {
            "blocked": {pr.analytic.branches[i].name: info for i, info in pr.cell.items()},
            "dense_collisions": {br.track.name: dev.collision.to_dict()
                                 for br in pr.branches for m, dev in br.deviations.items()
                                 if m == run.method and dev.collision is not None},
        }
    return out


def scene_lines(run: Any, pr: Any) -> list[str]:
    """Lines of the terminal summary for path ``pr``: which branches the cell blocks, the dense check."""
    scene = run.scene
    if scene is None:
        return ["cell: none (no collision checks)"]
    exist = [b for b in pr.analytic.branches if b.feasible.any()]  # in the limits at some point
    lines = [f"cell {scene.name!r} ({len(scene)} obstacles: {', '.join(scene.names)}): collisions at the accuracy "
             f"points on {len(pr.cell)} of the {len(exist)} in-limit branches (reported; the study keeps them)"]
    for i, info in pr.cell.items():
        b = pr.analytic.branches[i]
        lines.append(f"    {b.index} {b.name}: {len(info['points'])}/{len(b.feasible)} points "
                     f"({point_ranges(info['points'])}), {'; '.join(info['pairs'])}")
    runs = [br for br in pr.branches if br.deviations.get(run.method) is not None]
    hits = [(br, br.deviations[run.method].collision) for br in runs if br.deviations[run.method].collision]
    samples = runs[0].deviations[run.method].to_dict()["samples"] if runs else 0
    lines.append(f"dense collision check ({samples} samples per interpolated run, {len(runs)} runs): "
                 + ("; ".join(f"{br.track.name}: {hit}" for br, hit in hits) if hits else "no collision"))
    return lines
