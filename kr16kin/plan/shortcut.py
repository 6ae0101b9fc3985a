"""Path shortening: greedy shortcuts checked by the planner's own edge validator.

From the first waypoint, connect straight to the farthest later waypoint whose edge is free
(the last waypoint first, then nearer ones), then repeat from there; finally move the end to any
goal state nearer to the waypoint before it, when that edge is free. A second round runs on the
path cut into pieces of at most :data:`SPLIT` [rad], so that shortcuts may start and end inside
the first round's segments. Deterministic: no random choice. Every kept edge was checked by :meth:`kr16kin.plan.validity.EdgeChecker.edge_free` at its
resolution.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .validity import EdgeChecker

__all__ = ["shortcut", "SPLIT"]

#: Longest piece [rad] of the second round's subdivided path.
SPLIT = 1.0


def _split(P: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    out = [P[:1]]
    for a, b in zip(P[:-1], P[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        piece = a + (b - a) * (np.arange(1, n + 1)[:, None] / n)
        piece[-1] = b  # the waypoint itself, not a + (b - a) rounded (a goal stays the exact goal)
        out.append(piece)
    return np.concatenate(out)


def _greedy(P: NDArray[np.float64], edges: EdgeChecker, deadline: float) -> NDArray[np.float64]:
    out = [P[0]]
    i = 0
    while i < len(P) - 1:
        j = i + 1
        if time.perf_counter() < deadline:
            for cand in range(len(P) - 1, i + 1, -1):
                if edges.edge_free(P[i], P[cand]):
                    j = cand
                    break
        out.append(P[j])
        i = j
    return np.array(out)


def _better_goal(P: NDArray[np.float64], goals: NDArray[np.float64], edges: EdgeChecker,
                 deadline: float) -> NDArray[np.float64]:
    """The path with its last edge moved to a goal state that makes it shorter, when one is free."""
    if len(goals) < 2 or len(P) < 2:
        return P
    a = P[-2]
    here = float(np.linalg.norm(P[-1] - a))
    d = np.linalg.norm(goals - a, axis=1)
    for k in np.argsort(d, kind="stable"):
        if d[k] >= here - 1e-12 or time.perf_counter() >= deadline:
            break
        if edges.edge_free(a, goals[k]):
            return np.concatenate([P[:-1], goals[k][None]])
    return P


def shortcut(P: NDArray[np.float64], goals: NDArray[np.float64], edges: EdgeChecker,
             deadline: float) -> NDArray[np.float64]:
    """A shorter path with the same first waypoint, ending at a goal state (see the module docstring).

    Args:
        P: ``(N, 6)`` a free path, ``P[-1]`` among ``goals``; goals: ``(K, 6)`` every goal state.
        edges: the validator; deadline: ``time.perf_counter()`` value after which no new shortcut is tried.
    """
    Q = _better_goal(_greedy(P, edges, deadline), goals, edges, deadline)
    return _better_goal(_greedy(_split(Q, SPLIT), edges, deadline), goals, edges, deadline)
