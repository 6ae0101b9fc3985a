"""What the planner returns: :class:`PlanResult`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ..ik.result import Branch

__all__ = ["PlanResult"]


@dataclass(frozen=True)
class PlanResult:
    """A planned collision-free move, or why there is none.

    Attributes:
        ok: a path was found and re-checked densely.
        path: ``(N, 6)`` joint waypoints [rad], straight joint-space segments between them; ``path[0]``
            is the start and ``path[-1]`` one of the goal states. ``(0, 6)`` when not ``ok``.
        reason: why not, when not ``ok`` (one line); ``""`` otherwise.
        planning_time: wall time of the whole call [s] (goal states, planning, simplification, re-check).
        goal_branch: the IK branch and winding (KUKA S and T) of the goal state reached, or None.
        goal_index: which goal state was reached (an index into ``goals``), -1 when not ``ok``.
        goals: ``(K, 6)`` every goal state the planner was given (the free in-limit IK solutions of a pose goal).
        planner: the OMPL planner's name; ``info``: counts (states and edges checked, waypoints before
            simplification, ...).
    """

    ok: bool
    path: NDArray[np.float64]
    reason: str
    planning_time: float
    goal_branch: Branch | None = None
    goal_index: int = -1
    goals: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))
    planner: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def length(self) -> float:
        """Joint-space length of the path [rad] (sum of the segments' Euclidean norms); 0 when not ``ok``."""
        if len(self.path) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.path, axis=0), axis=1).sum())

    def __str__(self) -> str:
        if not self.ok:
            return f"no plan ({self.planning_time:.3f} s): {self.reason}"
        branch = f", goal {self.goal_branch}" if self.goal_branch is not None else ""
        return (f"plan: {len(self.path)} waypoints, {self.length:.3f} rad in joint space, "
                f"{self.planning_time:.3f} s{branch}")
