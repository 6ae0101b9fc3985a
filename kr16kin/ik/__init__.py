"""Inverse kinematics: one interface, several solvers behind it.

``robot.ik(target, solver="analytic", **options)`` (which is :func:`solve` on that robot)
returns an :class:`IKResult`;
:func:`available` lists the registered solvers (entry-point group ``kr16kin.ik_solvers``);
:func:`solve_batch` (``robot.ik_batch``) solves ``(N, 4, 4)`` targets in closed form, all branches at once.
"""

from __future__ import annotations

from .result import Branch, IKResult, IKSolution, IKSolver, elbow_angle, label_branches, make_result, wrap_angle
from .registry import GROUP, available, get, solve, solve_batch, solver_for

__all__ = [
    "Branch",
    "IKResult",
    "IKSolution",
    "IKSolver",
    "GROUP",
    "available",
    "get",
    "solver_for",
    "solve",
    "solve_batch",
    "label_branches",
    "elbow_angle",
    "make_result",
    "wrap_angle",
]
