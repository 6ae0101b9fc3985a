"""Verification of interpolated joint trajectories by dense forward kinematics.

The paper (Section 7, Figs. 7-8) drives the arm with the interpolated joint functions and
compares the flange path with the desired one, noting that "using more accuracy points will
increase the precision of tracking". Here:

* :func:`path_deviation`: FK (``robot.fk_batch``) of sampled configurations against a
  :class:`kr16kin.motion.paths.CartesianPath`: the *position deviation* of each sample is its distance to the
  nearest point of the path (:meth:`CartesianPath.closest`), the *orientation deviation* the rotation
  angle between the TCP rotation and the path's rotation at that nearest point.
* :func:`verify_trajectory`: the same for a :class:`kr16kin.motion.interpolation.JointTrajectory`
  sampled at ``samples`` (>= 1000 by default) times, plus the TCP error at the knots
  (what a least-squares fit that misses its knots costs in Cartesian terms); with a
  ``scene``, collision of every sample with it and with the robot itself (the first time
  and pair, :func:`kr16kin.cell.collision.first_collision_along`), between the accuracy points too.

The convergence study (tracking again with more accuracy points) is
:func:`kr16kin.study.convergence.convergence`: verification does not call back into tracking.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..cell.collision import first_collision_along
from ..joints import check_q
from ..poses import orientation_distance
from .interpolation import JointTrajectory

if TYPE_CHECKING:
    from ..cell.scene import Scene
    from ..chain.model import Arm
    from .paths import CartesianPath

__all__ = ["Deviation", "path_deviation", "verify_trajectory"]


@dataclass(frozen=True)
class Deviation:
    """Deviation of sampled TCP poses from a path.

    Attributes:
        tcp: ``(M, 3)`` TCP positions [m]; ``s``: ``(M,)`` parameters of the nearest path points.
        position: ``(M,)`` distance to the path [m]; ``orientation``: ``(M,)`` [rad].
        knot_position: ``(P,)`` TCP distance to each accuracy point at its knot time [m] (empty if n/a).
        collision: with a scene, the first colliding sample (:class:`kr16kin.cell.collision.TrajectoryCollision`:
            time, pair) or None when every sample is free; None too when not checked (``checked_collision``).
    """

    tcp: NDArray[np.float64]
    s: NDArray[np.float64]
    position: NDArray[np.float64]
    orientation: NDArray[np.float64]
    knot_position: NDArray[np.float64]
    collision: Any = None
    checked_collision: bool = False

    @property
    def max_position(self) -> float:
        return float(self.position.max())

    @property
    def rms_position(self) -> float:
        return float(np.sqrt(np.mean(self.position**2)))

    @property
    def max_orientation(self) -> float:
        return float(self.orientation.max())

    @property
    def rms_orientation(self) -> float:
        return float(np.sqrt(np.mean(self.orientation**2)))

    def to_dict(self) -> dict[str, Any]:
        return {"max_position_m": self.max_position, "rms_position_m": self.rms_position,
                "max_orientation_rad": self.max_orientation, "rms_orientation_rad": self.rms_orientation,
                "max_knot_position_m": float(self.knot_position.max()) if len(self.knot_position) else None,
                "samples": len(self.position),
                **({"collision": self.collision.to_dict() if self.collision else None} if self.checked_collision
                   else {})}


def path_deviation(robot: Arm, path: CartesianPath, q: ArrayLike) -> Deviation:
    """Deviation from ``path`` of the TCP at configurations ``q`` ``(M, 6)``.

    Raises:
        InputError: ``q`` malformed.
    """
    Q = np.atleast_2d(check_q(q, robot.dof))
    T = robot.fk_batch(Q)
    s, dist = path.closest(T[:, :3, 3])
    ori = np.atleast_1d(orientation_distance(T, path.poses(s)))
    return Deviation(T[:, :3, 3].copy(), s, dist, ori, np.zeros(0))


def verify_trajectory(robot: Arm, path: CartesianPath, trajectory: JointTrajectory, samples: int = 1000,
                      knot_targets: ArrayLike | None = None, scene: Scene | None = None) -> Deviation:
    """Dense FK of ``trajectory`` (``samples`` equally spaced times) against ``path``.

    Args:
        knot_targets: ``(P, 4, 4)`` the accuracy points the knots were solved for (default: the
            path's poses at the knots' ``u``, valid when the knots are the path's accuracy points).
        scene: also check every sample for collision with it and with itself
            (:func:`kr16kin.cell.collision.first_collision_along`): ``Deviation.collision``.

    Raises:
        InputError: ``samples < 2``.
    """
    sm = trajectory.sample(samples)
    dev = path_deviation(robot, path, sm.q)
    q_knots = trajectory.evaluate(trajectory.t_knots)[0]
    targets = path.poses(trajectory.u_knots) if knot_targets is None else np.asarray(knot_targets, dtype=float)
    knot = np.linalg.norm(robot.fk_batch(q_knots)[:, :3, 3] - targets[:, :3, 3], axis=1)
    hit = None
    if scene is not None:
        hit = first_collision_along(robot, sm.t, sm.q, scene)
    return Deviation(dev.tcp, dev.s, dev.position, dev.orientation, knot, hit, scene is not None)
