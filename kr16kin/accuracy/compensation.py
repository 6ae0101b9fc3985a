"""Error compensation: IK that puts the *real* arm's TCP on the target, every branch.

The real arm at joint readings ``q`` is predicted as ``robot.fk(q)`` (the nominal or a
calibrated :class:`~kr16kin.Robot`) plus, optionally, an error model's ``predict(q)``
(:mod:`kr16kin.accuracy.errormodel`, :mod:`kr16kin.accuracy.jointerrors`; position only). For a target pose
``T`` (position ``p``, rotation ``R``), :func:`compensated_ik` finds, for every branch, the
``q`` with ``robot.fk(q) = T_cmd(q)``, ``T_cmd(q)`` being ``T`` with position
``p - predict(q)``: the target corrected by the predicted error (the paper's use of its
Section-5 models, iterated to a fixed point).

Steps:

1. seeds: every solution of ``seed_robot.ik(T, solver)``; ``seed_robot`` is ``nominal`` when
   given (a calibrated arm no longer has the closed form's geometry exactly, so its closed
   form does not exist: seed from the nominal arm's branches), else ``robot``;
2. per seed, Newton steps on ``robot``: ``dq = J(q)^+ [p - predict(q) - p(q); log(R R(q)^T)]``
   (base-frame Jacobian of :meth:`Robot.jacobian`), the correction re-evaluated at each step,
   until the step error is below ``tol`` (a few steps: the error model varies slowly);
3. seeds converging to the same configuration are returned once (the best converged kept).

The result is an :class:`~kr16kin.ik.IKResult` (built by :func:`kr16kin.ik.make_result`, like
every solver's) whose ``target`` is the requested ``T`` and
whose ``position_residuals`` are those of the *predicted real* TCP (``fk + predict``);
``info["corrected_targets"]`` holds each solution's ``T_cmd``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import InputError, KinematicsError
from ..ik.registry import solve
from ..ik.result import ORIENTATION_TOL, POSITION_TOL, IKResult, make_result
from ..joints import unique_indices
from ..poses import as_pose
from ..chain.model import Arm
from .errormodel import ErrorModel

__all__ = ["compensated_ik"]

_SAME = 1e-7  # [rad] refined solutions closer than this (max over joints) are one


def _same_robot(a: Arm, b: Arm) -> bool:
    return a is b or (a.urdf_text == b.urdf_text and np.array_equal(a.tool, b.tool))


def compensated_ik(robot: Arm, target: Any, model: ErrorModel | None = None, *, solver: str = "analytic",
                   nominal: Arm | None = None, tol: float = 1e-12, max_iterations: int = 30,
                   position_tol: float = POSITION_TOL, orientation_tol: float = ORIENTATION_TOL,
                   **options: Any) -> IKResult:
    """IK of ``target`` for the arm predicted by ``robot`` (+ ``model``), every branch.

    Args:
        robot: the robot whose FK predicts the arm (nominal or calibrated).
        target: 4x4 pose of the TCP in the base frame.
        model: optional error model fitted against ``robot`` (``model.robot`` must be it).
        solver: the registered IK solver giving the seeds (default the closed form).
        nominal: the robot whose ``solver`` solutions seed the refinement (default ``robot``);
            pass the nominal arm when ``robot`` is calibrated.
        tol: norm of the 6D step error [m, rad] at which a branch has converged.
        max_iterations: Newton steps per branch.
        position_tol, orientation_tol: residuals under which a solution counts as a success.
        **options: passed to the seeding solver.

    Returns:
        The :class:`IKResult` (module docstring); empty with a message when the seed IK is.

    Raises:
        InputError: bad target, a model fitted against another robot, or a ``solver`` that cannot
            solve ``robot`` with no ``nominal`` given.
    """
    t0 = time.perf_counter()
    T = as_pose(target, "target")
    if model is not None and not _same_robot(model.robot, robot):
        raise InputError("compensated_ik: the error model was fitted against another robot; fit it on `robot` "
                         "(e.g. the calibrated one) or pass that robot")
    if not max_iterations >= 1:
        raise InputError(f"max_iterations must be >= 1, got {max_iterations}")
    seeder = nominal or robot
    try:
        seeds = solve(seeder, T, solver, **options)
    except KinematicsError as exc:
        raise InputError(f"compensated_ik: solver {solver!r} cannot solve this robot ({exc}); pass the nominal "
                         "robot as nominal= to seed every branch from its closed form") from None
    name = f"compensated:{solver}"
    if len(seeds) == 0:
        return make_result(robot, T, np.zeros((0, 6)), solver=name, t_start=t0,
                           message=f"seed IK found no solution: {seeds.message}",
                           info={"corrected_targets": np.zeros((0, 4, 4))})
    p_t, R_t = T[:3, 3], T[:3, :3]

    def correction(q: NDArray) -> NDArray:
        return model.predict(q)[0] if model is not None else np.zeros(3)

    sols, iters, errs = [], [], []
    for q0 in seeds.solutions:
        q = q0.copy()
        for it in range(1, max_iterations + 1):
            F = robot.fk(q)
            e6 = np.concatenate([p_t - correction(q) - F[:3, 3], pin.log3(R_t @ F[:3, :3].T)])
            if np.linalg.norm(e6) <= tol:
                break
            q = q + np.linalg.lstsq(robot.jacobian(q), e6, rcond=1e-10)[0]
        sols.append(q)
        iters.append(it)
        errs.append(float(np.linalg.norm(e6)))
    Q = np.array(sols)
    order = np.argsort(errs, kind="stable")  # seeds converging to one configuration: keep the best
    keep = sorted(int(order[i]) for i in unique_indices(Q[order], _SAME))
    Q = Q[keep]
    E = model.predict(Q) if model is not None else np.zeros((len(Q), 3))
    Tc = np.repeat(T[None], len(Q), axis=0)
    Tc[:, :3, 3] = p_t - E
    info = {"corrected_targets": Tc, "predicted_errors": E, "iterations": [iters[k] for k in keep],
            "max_iterations": int(max(iters[k] for k in keep)), "seeds": len(seeds), "seed_solver": seeds.solver,
            "refined_on": robot.name}
    return make_result(robot, T, Q, solver=name, t_start=t0, position_tol=position_tol,
                       orientation_tol=orientation_tol, info=info, position_offsets=E)
