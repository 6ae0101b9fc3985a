"""Goal states of a planning problem: joint goals as they are, pose goals as every IK solution.

A goal is 6 joint values [rad], a 4x4 pose of the TCP in the base frame (or a
``pinocchio.SE3``), or a list of either (or a ``(K, 6)`` / ``(K, 4, 4)`` array). A pose contributes every in-limit solution that
:meth:`kr16kin.Robot.ik` returns (every branch and every winding of A4/A6 and any other joint
whose range exceeds a turn), minus the ones that collide: the planner then reaches whichever
is nearest to connect (a multi-goal problem, not one branch chosen beforehand).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..cell.collision import pair_label
from ..errors import InputError
from ..ik.registry import solve
from ..ik.result import Branch, label_branches
from ..joints import check_q

if TYPE_CHECKING:
    from ..chain.model import Arm
    from .validity import EdgeChecker

__all__ = ["GoalSet", "goal_states", "check_in_limits"]

_LIMIT_SLACK = 1e-9  # [rad] joint values this far past a limit count as at it


@dataclass(frozen=True)
class GoalSet:
    """The free goal states of a problem, or why there is none.

    Attributes:
        states: ``(K, 6)`` [rad]; ``branches``: the branch (and winding) of each.
        reason: why ``K == 0`` ("" otherwise).
    """

    states: NDArray[np.float64]
    branches: tuple[Branch | None, ...]
    reason: str = ""


def check_in_limits(robot: Arm, q: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    """``q`` clipped onto the limits when within :data:`_LIMIT_SLACK` of them.

    Raises:
        InputError: a joint value outside the limits (named, with the limits in degrees).
    """
    lo, hi = robot.lower, robot.upper
    bad = np.flatnonzero((q < lo - _LIMIT_SLACK) | (q > hi + _LIMIT_SLACK))
    if len(bad):
        i = int(bad[0])
        raise InputError(f"{what}: A{i + 1} = {np.degrees(q[i]):.3f} deg is outside its limits "
                         f"[{np.degrees(lo[i]):.3f}, {np.degrees(hi[i]):.3f}] deg")
    return np.clip(q, lo, hi)


def _items(goal: Any) -> list[Any]:
    """The goal as a list of items, each a (6,) joint vector or a 4x4 pose (``(K, 6)`` and ``(K, 4, 4)`` arrays split)."""
    if isinstance(goal, np.ndarray) and (goal.ndim == 3 or (goal.ndim == 2 and goal.shape != (4, 4))):
        return list(goal)
    if isinstance(goal, (list, tuple)) and goal and not np.isscalar(goal[0]):
        return list(goal)
    return [goal]


def _branch_of(robot: Arm, q: NDArray[np.float64]) -> Branch | None:
    try:
        return label_branches(robot, q[None])[0]
    except Exception:  # noqa: BLE001 - an arm without the branch geometry: no label, not an error
        return None


def goal_states(robot: Arm, goal: Any, edges: EdgeChecker) -> GoalSet:
    """Every free goal state of ``goal`` (see the module docstring).

    Raises:
        InputError: a goal item that is neither 6 joint values nor a 4x4 pose, or joint values
            outside the limits.
    """
    items = _items(goal)
    if not items:
        raise InputError("goal must be 6 joint values, a 4x4 pose, or a non-empty list of them; got an empty list")
    states: list[NDArray[np.float64]] = []
    branches: list[Branch | None] = []
    why: Counter[str] = Counter()
    unreachable: list[str] = []  # one note per goal item without a free state
    for k, item in enumerate(items):
        what = "goal" if len(items) == 1 else f"goal[{k}]"
        if hasattr(item, "homogeneous"):
            item = np.asarray(item.homogeneous)
        a = np.asarray(item, dtype=float) if not isinstance(item, str) else np.zeros(0)
        if a.shape == (robot.dof,):
            q = check_in_limits(robot, check_q(a, robot.dof, what), what)
            pair = edges.first_pair(q)
            if pair is None:
                states.append(q)
                branches.append(_branch_of(robot, q))
            else:
                unreachable.append(f"{what} in collision ({pair_label(pair)})")
        elif a.shape == (4, 4):
            res = solve(robot, a)
            sols = res.solutions[np.asarray(res.within_limits, dtype=bool)] if len(res.solutions) else res.solutions
            bs = [b for b, w in zip(res.branches, res.within_limits) if w]
            if len(sols) == 0:
                unreachable.append(f"{what} unreachable ({res.message or 'no in-limit IK solution'})")
                continue
            free = 0
            for q, b in zip(sols, bs):
                pair = edges.first_pair(q)
                if pair is None:
                    states.append(np.asarray(q, dtype=float))
                    branches.append(b)
                    free += 1
                else:
                    why[pair_label(pair)] += 1
            if not free:
                unreachable.append(f"{what} collides on every one of its {len(sols)} in-limit IK solutions")
        else:
            raise InputError(f"{what} must be 6 joint values [rad] or a 4x4 pose, got an array of shape {a.shape}")
    if states:
        return GoalSet(np.array(states), tuple(branches))
    parts = unreachable + ([", ".join(f"{k}: {n}" for k, n in why.most_common())] if why else [])
    return GoalSet(np.zeros((0, robot.dof)), (), "no free goal state: " + "; ".join(parts))
