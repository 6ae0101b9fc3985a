"""The constants of the one labelling rule (:mod:`kr16kin.ik.result`), computed once per robot.

At q = 0, in the robot's base frame through Pinocchio: the wrist point (where axis 5 passes
nearest axis 4, kept in link-4 coordinates: a point of the arm, not of the URDF's layout),
the ``front`` direction (the wrist point's direction from the A1 axis, in joint-1
coordinates) and ``phi``, the A3 angle [rad] of the stretched arm (joint 2, joint 3 and the
wrist point collinear, seen along A3). Kept here, apart from :mod:`.result` and
:mod:`.chain_kernels`, which both read them.
"""

from __future__ import annotations

import weakref
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..jit import per_robot

if TYPE_CHECKING:
    from ..chain.model import Arm

__all__: list[str] = []


class _BranchGeometry:
    """Constants of :func:`kr16kin.ik.result.label_branches` for one robot, computed once from its model."""

    def __init__(self, robot: Arm) -> None:
        m = robot.model
        d = m.createData()
        q0 = np.zeros(robot.dof)
        pin.forwardKinematics(m, d, q0)
        ids = robot.joint_ids
        oM1, oM2, oM3, oM4, oM5 = (d.oMi[i] for i in ids[:5])
        ax = robot.joint_axes
        # The wrist point: where axis 5 passes nearest axis 4 (the wrist centre of an OPW arm,
        # the A4/A5 intersection of a UR arm), kept in link-4 coordinates: a point of the arm,
        # not of the URDF's layout (joint 5's origin may sit anywhere on its axis).
        a4 = ax[3]
        t5, a5 = oM4.actInv(oM5.translation), oM4.rotation.T @ oM5.rotation @ ax[4]
        n = np.cross(a4, a5)
        nn = float(n @ n)
        self.wrist = t5 + (float(np.cross(t5, a4) @ n) / nn) * a5 if nn > 1e-18 else t5
        W = oM4.act(self.wrist)
        a1 = ax[0]
        w1 = oM1.actInv(W)  # wrist point in joint-1 frame
        f = w1 - a1 * (a1 @ w1)
        self.a1 = a1
        self.lower, self.upper = robot.lower, robot.upper
        self.forward = f / np.linalg.norm(f) if np.linalg.norm(f) > 1e-9 else _perp(a1)
        # Elbow: signed angle about axis 3 from the wrist point (seen from joint 3) to the
        # direction joint 2 -> joint 3, both in joint-3 coordinates at q3 = 0.
        a3 = ax[2]
        u = oM3.actInv(W)
        v = oM3.rotation.T @ (oM3.translation - oM2.translation)
        u, v = u - a3 * (a3 @ u), v - a3 * (a3 @ v)
        self.phi = float(np.arctan2(a3 @ np.cross(u, v), u @ v)) if np.linalg.norm(v) > 1e-9 else 0.0


def _perp(a: NDArray) -> NDArray:
    t = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
    p = t - a * (a @ t)
    return p / np.linalg.norm(p)


#: robot -> its labelling constants; weak on the robot.
@per_robot
def _geometry(robot: Arm) -> _BranchGeometry:
    return _BranchGeometry(robot)


#: The memo of :func:`_geometry` (weakly keyed by the robot).
_GEOMETRY: weakref.WeakKeyDictionary[Arm, _BranchGeometry] = _geometry.cache  # type: ignore[attr-defined]
