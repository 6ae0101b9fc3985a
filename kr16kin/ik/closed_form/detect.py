"""Which closed form an arm admits, proven by forward kinematics.

:func:`detect` reads the robot at ``q = 0`` (joint axes and points, tip pose, in the base
frame: :class:`~.family.ZeroGeometry`) and, family by family (:data:`FAMILIES`, OPW first):

1. ``derive`` checks the family's structure to ``TOL.geometry_loose`` (axes parallel,
   perpendicular, intersecting: the checks are listed in :mod:`.opw` and :mod:`.ur`) and
   builds the exact family model nearest the geometry (its parameters, never typed in);
2. check 8, for every family: that model's FK must reproduce the robot's (Pinocchio chain)
   on a sample of configurations; the measured difference is the family's
   :class:`~.family.Snap`;
3. a difference up to ``TOL.family_fk`` (1e-10) is an exact family: its closed-form
   branches are used as they are. Up to ``TOL.snap_fk`` the model was snapped (a vendor file
   rounding pi/2 to 1.5708): the closed form runs on the snapped model and every branch is
   refined by Newton steps on the exact model (``Family.refined``). Beyond, the family is
   refused with the measured error.

A family is never used on a model it does not reproduce. When none fits, the
:class:`~kr16kin.errors.KinematicsError` lists why each was refused. The checks take a few
milliseconds (``Family.check_time_s``).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ...errors import KinematicsError
from ...tolerances import TOL, Tolerances
from ..result import label_branches
from . import opw, parallel3, parallel123, spherical, ur
from .family import Family, FamilyType, Snap, ZeroGeometry

if TYPE_CHECKING:
    from ...chain.model import Arm

__all__ = ["FAMILIES", "detect", "kind_key", "zero_geometry", "fk_difference"]

#: The families tried, in order (the most special first: an OPW arm is a spherical-wrist arm too).
FAMILIES: tuple[FamilyType, ...] = (opw.FAMILY, ur.FAMILY, spherical.FAMILY, spherical.FAMILY_REVERSED,
                                    parallel3.FAMILY, parallel3.FAMILY_REVERSED, parallel123.FAMILY,
                                    parallel123.FAMILY_REVERSED)


def zero_geometry(robot: Arm) -> ZeroGeometry:
    """Joint points and unit axes ``(6, 3)`` in the base frame at q = 0 (:meth:`Robot.axis_lines`),
    and the tip link's pose."""
    if robot.dof != 6:
        raise KinematicsError(f"a closed-form family needs 6 joints, the chain has {robot.dof}")
    origins, axes = robot.axis_lines()
    return ZeroGeometry(origins, axes, robot.fk(np.zeros(robot.dof)) @ np.linalg.inv(robot.tool))


def _sample(robot: Arm) -> NDArray[np.float64]:
    """The check's configurations: seeded, across every joint's full turn, and q = 0."""
    Q = np.random.default_rng(0).uniform(-np.pi, np.pi, (16, robot.dof))
    Q[0] = 0.0
    return Q


def fk_difference(A: NDArray[np.float64], B: NDArray[np.float64]) -> Snap:
    """Max position distance [m] and rotation angle [rad] between pose batches ``A``, ``B``."""
    pos = float(np.linalg.norm(A[:, :3, 3] - B[:, :3, 3], axis=1).max())
    M = np.swapaxes(A[:, :3, :3], 1, 2) @ B[:, :3, :3]
    v = np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0], M[:, 1, 0] - M[:, 0, 1]], 1)
    ang = np.arctan2(0.5 * np.linalg.norm(v, axis=1), 0.5 * (np.trace(M, axis1=1, axis2=2) - 1.0))
    return Snap(pos, float(ang.max()))


def _branch_order(robot: Arm, fam: Family) -> NDArray[np.int_]:
    """Permutation putting raw branch ``order[i]`` in slot ``i`` = its :class:`Branch` index at a generic pose."""
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    q = lo + (hi - lo) * np.array([0.61, 0.37, 0.71, 0.43, 0.83, 0.29])
    Q, _ = fam.inverse((robot.fk(q) @ np.linalg.inv(robot.tool))[None])
    if np.isnan(Q[0]).any():
        return np.arange(8)
    idx = np.array([b.index for b in label_branches(robot, Q[0])])
    if sorted(idx) != list(range(8)):
        return np.arange(8)
    order = np.empty(8, int)
    order[idx] = np.arange(8)
    return order


def _try(robot: Arm, ftype: FamilyType, geometry: ZeroGeometry, Q: NDArray, T_ref: NDArray,
         tol: Tolerances) -> Family:
    params, B, E = ftype.derive(geometry, tol.geometry_loose)
    fam = Family(ftype, params, B, E)
    snap = fk_difference(fam.forward(Q), T_ref)
    err = max(snap.position, snap.orientation)
    if not err <= tol.snap_fk:
        raise KinematicsError(
            f"check 8 failed: the derived {ftype.kind.upper()} model does not reproduce the model's forward "
            f"kinematics (measured {snap.position:.3g} m / {snap.orientation:.3g} rad, tolerance {tol.snap_fk:g})")
    fam = Family(ftype, params, B, E, snap=snap, refined=err > tol.family_fk)
    return Family(ftype, params, B, E, _branch_order(robot, fam), snap, fam.refined)


def kind_key(robot: Arm) -> bytes:
    """The robot's kind: the bytes of everything IK depends on (joint placements and axes, the tip
    and tool transforms, the base placement, the limits). Two robots of one kind have the same
    family, continuum and solver set-up, which are therefore computed once per kind and process."""
    t = robot.joint_table
    parts = (t.placements, robot.joint_axes, robot.T_last_joint_tip, robot.tool, robot.T_world_base,
             robot.lower, robot.upper, t.source, t.scaling, t.offset)
    return b"".join(np.ascontiguousarray(p, dtype=float).tobytes() for p in parts)


#: Per-kind caches (this one, check 9's, the general solver's self-test, continuum arms) hold at most this many kinds.
KIND_CACHE = 256
#: :func:`detect`'s answers by (kind, tolerances, families tried): the Family, or the refusal's message and the
#: robot name in it.
_DETECTED: dict[tuple[bytes, Tolerances, tuple[FamilyType, ...]], Family | tuple[str, str]] = {}


def detect(robot: Arm, tol: Tolerances = TOL) -> Family:
    """The closed-form family of ``robot`` (module docstring), found once per robot kind (:func:`kind_key`).

    Raises:
        KinematicsError: no family fits; the message says why each was refused and suggests
            ``solver="general"``, ``solver="bees"`` or ``solver="numeric"``.
    """
    key = (kind_key(robot), tol, FAMILIES)
    hit = _DETECTED.get(key)
    if hit is None:
        if len(_DETECTED) >= KIND_CACHE:  # many kinds (a calibration's perturbed arms): start again
            _DETECTED.clear()
        try:
            hit = _DETECTED[key] = _detect(robot, tol)
        except KinematicsError as exc:
            _DETECTED[key] = (str(exc), robot.name)
            raise
    if isinstance(hit, Family):
        return hit
    message, name = hit
    raise KinematicsError(robot.name + message[len(name):] if message.startswith(name) else message)


def _detect(robot: Arm, tol: Tolerances) -> Family:
    if robot.mimic_joints:
        names = ", ".join(j.name for j in robot.mimic_joints)
        raise KinematicsError(f"{robot.name}: no closed-form IK for a chain with mimic joints ({names}); "
                              'use solver="general", solver="numeric" or solver="bees" instead.')
    t0 = time.perf_counter()
    geometry = zero_geometry(robot)
    Q = _sample(robot)
    T_ref = robot.fk_batch(Q) @ np.linalg.inv(robot.tool)
    reasons = []
    for ftype in FAMILIES:
        try:
            fam = _try(robot, ftype, geometry, Q, T_ref, tol)
        except KinematicsError as exc:
            reasons.append(f"{ftype.kind.upper()}: {exc}")
            continue
        object.__setattr__(fam, "check_time_s", time.perf_counter() - t0)
        return fam
    raise KinematicsError(
        f"{robot.name}: no closed-form IK family fits this arm; " + "; ".join(reasons)
        + '. Use solver="general" (every solution: the default of robot.ik for such arms), '
        'solver="numeric" or solver="bees" instead.')
