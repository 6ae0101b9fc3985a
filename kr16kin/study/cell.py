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

:func:`scene_summary` and :func:`scene_lines` give the demo's ``summary.json`` and terminal
summary their cell part (which branches collision blocks, and the dense check).
"""

from __future__ import annotations

from importlib import resources
from typing import Any

from ..scene import Scene

__all__ = ["demo_cell", "scene_summary", "scene_lines"]


def demo_cell() -> Scene:
    """The demo's :class:`kr16kin.scene.Scene` (read from the packaged ``cell.toml``)."""
    with resources.as_file(resources.files("kr16kin.study") / "cell.toml") as p:
        return Scene.load(p)


def scene_summary(run: Any) -> dict[str, Any] | None:
    """The cell part of ``summary.json``: obstacles, mount, and per path the branches collision blocks."""
    scene = run.scene
    if scene is None:
        return None
    out: dict[str, Any] = {"name": scene.name, "obstacles": scene.names, "mount_m": scene.mount.tolist(), "paths": {}}
    for pr in run.paths.values():
        out["paths"][pr.name] = {
            "blocked": {b.name: _blocked(b) for b in pr.analytic.branches if _blocked(b)},
            "dense_collisions": {br.track.name: dev.collision.to_dict()
                                 for br in pr.branches for m, dev in br.deviations.items()
                                 if m == run.method and dev.collision is not None},
        }
    return out


def _blocked(track: Any) -> dict[str, Any]:
    """The accuracy points where ``track`` collides, and with what."""
    pts = [k for k, r in enumerate(track.reasons) if r.startswith("collision: ")]
    if not pts:
        return {}
    return {"points": pts, "pairs": sorted({track.reasons[k][len("collision: "):] for k in pts})}


def scene_lines(run: Any, pr: Any) -> list[str]:
    """Lines of the terminal summary for path ``pr``: which branches the cell blocks, the dense check."""
    scene = run.scene
    if scene is None:
        return ["cell: none (no collision checks)"]
    exist = [b for b in pr.analytic.branches  # in the limits somewhere: feasible, or blocked only by collision
             if any(f or r.startswith("collision: ") for f, r in zip(b.feasible, b.reasons))]
    blocked = [b for b in pr.analytic.branches if _blocked(b)]
    lines = [f"cell {scene.name!r} ({len(scene)} obstacles: {', '.join(scene.names)}): collision blocks "
             f"{len(blocked)} of the {len(exist)} in-limit branches at one or more points"]
    for b in blocked:
        info = _blocked(b)
        lines.append(f"    {b.index} {b.name}: {len(info['points'])}/{len(b.reasons)} points, "
                     f"{'; '.join(info['pairs'])}")
    runs = [br for br in pr.branches if br.deviations.get(run.method) is not None]
    hits = [(br, br.deviations[run.method].collision) for br in runs if br.deviations[run.method].collision]
    samples = runs[0].deviations[run.method].to_dict()["samples"] if runs else 0
    lines.append(f"dense collision check ({samples} samples per interpolated run, {len(runs)} runs): "
                 + ("; ".join(f"{br.track.name}: {hit}" for br, hit in hits) if hits else "no collision"))
    return lines
