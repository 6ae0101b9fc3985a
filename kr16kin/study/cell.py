"""The demo's cell, and what every branch of the study meets in it (:class:`CellVerdicts`).

``cell.toml`` beside this module (package data), millimetres and degrees, cell frame at a
floor corner and the robot mounted at (1500, 2000) mm turned 90 deg: a floor, a table under the
demo paths, a pillar beside the robot, a fence behind it and a fixture on the table (5
obstacles). Which branch meets what is not written here: it is measured.

:func:`cell_verdicts` checks every branch of the demo's (collision-free) study against the cell
with a clearance (:data:`DEMO_CLEARANCE`, 20 mm: closer than that to an obstacle, or in a checked
self-collision pair, counts as a collision): at each accuracy point where the branch is in the
limits, and at every sample of its interpolated run (the dense check); and each branch's minimum
clearance along the path, the collision module's distance query (signed, negative when
penetrating) at the same configurations, with its pair and where it is reached. The summary
(:func:`scene_summary`, :func:`scene_lines`) and the cell figure
(:func:`kr16kin.viz.cell_figure.fig_cell`) both tell the story from this one object
(:meth:`BranchVerdict.label`). The cell reports; it does not remove branches from the study.
Every collision query of the study goes through :func:`_collision_options`, the one place
that names the collision API's clearance keyword.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from typing import Any

import numpy as np

from ..cell.collision import distance, first_collision, in_collision, pair_label
from ..errors import InputError
from ..motion.tracking import Tracking
from ..robot import Robot
from ..cell.scene import Scene

__all__ = ["BranchVerdict", "CellVerdicts", "DEMO_CLEARANCE", "cell_verdicts", "demo_cell", "point_ranges",
           "scene_summary", "scene_lines"]

#: [m] the demo's clearance: closer than this to an obstacle (or in a checked self pair) is a collision.
DEMO_CLEARANCE = 0.020


def _collision_options(clearance: float) -> dict[str, float]:
    """The keyword arguments that ask the collision queries for ``clearance`` [m]."""
    return {"clearance": float(clearance)}


def _first_pair(robot: Robot, q: Any, scene: Scene, opts: dict[str, float]) -> str:
    """The label of the first colliding pair at ``q`` (one the batched query flagged)."""
    pair = first_collision(robot, q, scene, **opts)
    if pair is None:
        raise RuntimeError("the batched and the single collision query disagree")  # a bug, never a verdict
    return pair_label(pair)


def demo_cell() -> Scene:
    """The demo's :class:`kr16kin.cell.scene.Scene` (read from the packaged ``cell.toml``)."""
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


@dataclass(frozen=True)
class BranchVerdict:
    """What one branch meets in the cell along one path.

    Attributes:
        index, name: the branch.
        points: accuracy points where it is in the joint limits (checked there).
        colliding_points: those closer than the clearance; ``pairs``: what collides there (first pair per point).
        dense_samples: samples of its interpolated run checked (0: no run); ``dense_first``: the
            first of them closer than the clearance (``(time [s], pair, sample index)``) or None; ``dense_count``: how many.
        min_clearance: [m] the smallest distance over all those configurations (negative: penetration),
            ``min_pair`` the pair, ``min_where`` where (``"point 7"`` or ``"t = 1.234 s"``).
    """

    index: int
    name: str
    points: tuple[int, ...]
    colliding_points: tuple[int, ...]
    pairs: tuple[str, ...]
    dense_samples: int
    dense_first: tuple[float, str, int] | None
    dense_count: int
    min_clearance: float
    min_pair: str
    min_where: str

    @property
    def collides(self) -> bool:
        """Closer than the clearance at an accuracy point or along its run."""
        return bool(self.colliding_points) or self.dense_first is not None

    def label(self) -> str:
        """One line: collides with what where, or free; the minimum clearance [mm] and its pair."""
        what = []
        if self.colliding_points:
            what.append(f"{', '.join(self.pairs)} at {point_ranges(list(self.colliding_points))} "
                        f"({len(self.colliding_points)} of {len(self.points)} in the limits)")
        if self.dense_first is not None:
            t, pair, _ = self.dense_first
            what.append(f"its whole run ({pair})" if self.dense_count == self.dense_samples else
                        f"its run from t = {t:.2f} s ({pair}, {self.dense_count} of {self.dense_samples} samples)")
        head = f"{self.index} {self.name}: " + (f"collides: {'; '.join(what)}" if what else "free")
        return f"{head}; min clearance {self.min_clearance * 1e3:.0f} mm ({self.min_pair}, {self.min_where})"

    def to_dict(self) -> dict[str, Any]:
        first = None if self.dense_first is None else dict(zip(("time_s", "pair", "index"), self.dense_first))
        return {"index": self.index, "name": self.name, "collides": self.collides, "points": list(self.points),
                "colliding": {"points": list(self.colliding_points), "pairs": list(self.pairs)},
                "dense": {"samples": self.dense_samples, "count": self.dense_count, "first": first},
                "min_clearance_m": self.min_clearance, "min_clearance_pair": self.min_pair,
                "min_clearance_where": self.min_where, "label": self.label()}


@dataclass(frozen=True)
class CellVerdicts:
    """Every in-limit branch's :class:`BranchVerdict` on one path, with the cell and the clearance [m]."""

    path: str
    scene: str
    clearance: float
    branches: tuple[BranchVerdict, ...]

    def colliding(self) -> list[BranchVerdict]:
        return [v for v in self.branches if v.collides]

    def get(self, index: int) -> BranchVerdict | None:
        return next((v for v in self.branches if v.index == index), None)

    def blocked(self) -> dict[int, dict[str, Any]]:
        """Per colliding branch index, its colliding accuracy points and pairs (what the KRL writer warns of)."""
        return {v.index: {"points": list(v.colliding_points), "pairs": list(v.pairs)}
                for v in self.branches if v.colliding_points}

    def to_dict(self) -> dict[str, Any]:
        return {"clearance_m": self.clearance, "colliding": [v.name for v in self.colliding()],
                "free": [v.name for v in self.branches if not v.collides],
                "branches": {v.name: v.to_dict() for v in self.branches}}

    def lines(self) -> list[str]:
        """The story, from the verdicts: how many collide, then one line per branch."""
        n = len(self.colliding())
        head = (f"cell {self.scene!r}, clearance {self.clearance * 1e3:g} mm: {n} of the {len(self.branches)} "
                f"in-limit branches collide on {self.path} (reported; the study keeps them)")
        return [head] + [f"    {v.label()}" for v in self.branches]


def cell_verdicts(robot: Robot, scene: Scene, tracking: Tracking, runs: Mapping[int, Any] | None = None, *,
                  clearance: float = DEMO_CLEARANCE, path: str = "") -> CellVerdicts:
    """Every branch of ``tracking`` that is in the limits somewhere, checked in ``scene`` (module docstring).

    Args:
        runs: per branch index, its interpolated run sampled (``t`` ``(M,)`` [s], ``q`` ``(M, 6)``),
            checked densely; branches without one are checked at the accuracy points only.
        clearance: [m] closer than this counts as colliding.

    Raises:
        InputError: ``clearance`` negative or not finite.
    """
    if not np.isfinite(clearance) or clearance < 0:
        raise InputError(f"clearance must be a finite distance >= 0 [m], got {clearance!r}")
    opts = _collision_options(clearance)
    samples = dict(runs or {})
    out = []
    for b in tracking.branches:
        k = np.flatnonzero(b.feasible)
        if not len(k):
            continue
        Q = b.q[k]
        hit = k[np.atleast_1d(in_collision(robot, Q, scene, **opts))]
        pairs = sorted({_first_pair(robot, b.q[i], scene, opts) for i in hit})
        sm = samples.get(b.index)
        dense_first, count, times = None, 0, []
        if sm is not None and len(sm.t):
            flags = np.atleast_1d(in_collision(robot, sm.q, scene, **opts))
            count, times = int(flags.sum()), list(sm.t)
            if count:
                j = int(np.argmax(flags))
                dense_first = (float(sm.t[j]), _first_pair(robot, sm.q[j], scene, opts), j)
            Q = np.vstack([Q, sm.q])
        d = [distance(robot, q, scene) for q in Q]
        m = int(np.argmin([c.distance for c in d]))
        where = f"point {int(k[m])}" if m < len(k) else f"t = {times[m - len(k)]:.3f} s"
        out.append(BranchVerdict(b.index, b.name, tuple(int(i) for i in k), tuple(int(i) for i in hit),
                                 tuple(pairs), 0 if sm is None else len(sm.t), dense_first, count,
                                 float(d[m].distance), pair_label(d[m].pair), where))
    return CellVerdicts(path, scene.name, float(clearance), tuple(out))


def scene_summary(run: Any) -> dict[str, Any] | None:
    """The cell part of ``summary.json``: obstacles, mount, and per path the verdicts (:meth:`CellVerdicts.to_dict`)."""
    scene = run.scene
    if scene is None:
        return None
    return {"name": scene.name, "obstacles": scene.names, "mount_m": scene.mount.tolist(),
            "clearance_m": run.clearance,
            "paths": {pr.name: pr.cell.to_dict() for pr in run.paths.values() if pr.cell is not None}}


def scene_lines(run: Any, pr: Any) -> list[str]:
    """Lines of the terminal summary for path ``pr``: the story of its verdicts."""
    if run.scene is None or pr.cell is None:
        return ["cell: none (no collision checks)"]
    return pr.cell.lines()
