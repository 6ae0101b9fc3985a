"""The general 6R solver (``solver="general"``): every solution of any 6R arm.

``solver`` (:class:`GeneralSolver`, the registered entry point), ``elimination`` (the
Raghavan-Roth elimination, built numerically from the robot's joint table), ``kernels`` (its
compiled form, with the Newton refinement of :mod:`kr16kin.ik.refine`), ``linalg`` (the small
dense linear algebra the kernels call), ``branches`` (the labels and the windings expanded in Python).
"""

from .solver import CROSS_CHECKS, MAX_SOLUTIONS, REFINE_TOL, SELF_TEST_POSES, GeneralBranch, GeneralSolver

__all__ = ["GeneralSolver", "GeneralBranch", "MAX_SOLUTIONS", "REFINE_TOL", "SELF_TEST_POSES", "CROSS_CHECKS"]
