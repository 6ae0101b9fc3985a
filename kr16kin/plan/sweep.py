"""Where the first joint cannot turn: an exact test of infeasible problems before any search.

The robot objects carried by the first joint alone (the KR 16-2's ``link_1``, the carousel) are
placed by that joint's value only. When one of them collides with an obstacle (or with the fixed
base) at ``A1 = a``, **every** configuration with ``A1 = a`` collides, whatever the other joints.
A joint range is an interval (no wrap-around), so every path from a start to a goal whose A1 values
lie on either side of ``a`` passes through ``A1 = a``: no collision-free path exists.

:func:`first_joint_blocks` finds such values on a grid of :data:`STEP` over the joint's range (the
prefilter's certain verdicts, coal's signed distance on the undecided pairs; a pair counts only when
closer than the clearance minus :data:`kr16kin.cell.broadphase.EPS`), once per checker.
:func:`blocked_between` names the first one between two A1 values. The test is sound, not complete:
a problem it passes may still be infeasible.
"""

from __future__ import annotations

import math
import weakref
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..cell.selfcollision import robot_geometry
from .certify import _carried

if TYPE_CHECKING:
    from ..cell.collision import Checker
    from ..chain.model import Arm

__all__ = ["STEP", "first_joint_blocks", "blocked_between"]

#: Grid step [rad] over the first joint's range.
STEP = math.radians(1.0)
_CACHE: weakref.WeakKeyDictionary[Checker, tuple[NDArray[np.float64], tuple[str, ...]]] = weakref.WeakKeyDictionary()


def first_joint_blocks(robot: Arm, checker: Checker) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """The grid values [rad] of the first joint at which every configuration collides, and the pair hit at each.

    Pairs are named ``"link_1 vs pillar"``. Empty when no object moves with the first joint alone.
    """
    hit = _CACHE.get(checker)
    if hit is not None:
        return hit

    carried = _carried(robot)
    pf = checker.prefilter
    n = carried.shape[0]
    first_only = carried[:, 0] & ~carried[:, 1:].any(axis=1)
    fixed = ~carried.any(axis=1)
    ks = np.array([k for k, (a, b) in enumerate(pf.pairs)
                   if (first_only[a] and (b >= n or fixed[b])) or (b < n and first_only[b] and fixed[a])],
                  dtype=np.int64)
    values: list[float] = []
    names: list[str] = []
    if len(ks) and not robot.joint_table.has_mimic:
        links = robot_geometry(robot).links
        obstacles = [o.name for o in checker.scene.objects]
        lo, hi = float(robot.lower[0]), float(robot.upper[0])
        for a1 in np.linspace(lo, hi, max(2, math.ceil((hi - lo) / STEP) + 1)):
            q = np.zeros(robot.dof)
            q[0] = a1
            _, codes, X = pf.pair_codes(q)
            sure = ks[codes[ks] == 1]
            if not len(sure):
                unsure = ks[codes[ks] == 2]
                d = checker.pair_distances(X, unsure) if len(unsure) else np.zeros(0)
                sure = unsure[d < pf.lo]
            if len(sure):
                a, b = pf.pairs[int(sure[0])]
                values.append(float(a1))
                names.append(f"{links[a]} vs {obstacles[b - n] if b >= n else links[b]}")
    out = (np.array(values), tuple(names))
    _CACHE[checker] = out
    return out


def blocked_between(robot: Arm, checker: Checker, a: float, b: float) -> str:
    """Why no path joins first-joint values ``a`` and ``b`` [rad] (one line), or ``""`` when this test finds none."""
    values, names = first_joint_blocks(robot, checker)
    lo, hi = min(a, b), max(a, b)
    inside = np.flatnonzero((values > lo) & (values < hi))
    if not len(inside):
        return ""
    k = int(inside[0])
    return (f"A1 would have to pass {math.degrees(values[k]):.1f} deg, where every configuration collides "
            f"({names[k]})")
