"""What the meshcat view animates and draws along a motion: key frames, lines, a plan's time law.

* :func:`animate`: meshcat key frames of one robot copy (its visual and collision nodes placed
  by Pinocchio's FK at each sample, ``t`` [s] -> frame ``30 t``).
* :func:`polyline`: a path of world points as a 1-px line plus a thin tube of cylinders.
* :func:`plan_motion`: the configurations to animate along a planned path
  (:class:`kr16kin.plan.PlanResult`, its ``(N, 6)`` waypoints, or a timed
  :class:`kr16kin.motion.segments.SegmentedTrajectory`, or samples ``t``, ``q`` of any timed motion)
  and when the arm is at each waypoint.
  Waypoints are joined by straight joint segments (the segments the planner checked): given
  arrival ``times``, each segment is run at constant joint speed; without them, at the speed of
  the joint that needs longest at its velocity limit. A timed trajectory keeps its own time law.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as tf
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from .trajectory import as_trajectory, sample_frames

__all__ = ["FPS", "PlanMotion", "animate", "plan_motion", "polyline"]

FPS = 30.0  # meshcat's frame rate: the key frame of time t [s] is frame FPS * t


def animate(vis: Any, viz: Any, t: NDArray[np.float64], Q: NDArray[np.float64], idx: NDArray[np.intp], *,
            loop: bool) -> None:
    """Key frames of the robot copy ``viz`` (a ``MeshcatVisualizer``) at the samples ``idx`` of ``(t, Q)``."""
    model = viz.model
    anim = meshcat.animation.Animation(default_framerate=int(FPS))
    kinds = [(viz.visual_model, viz.visual_data, pin.GeometryType.VISUAL)]
    if viz.collision_model is not None:
        kinds.append((viz.collision_model, viz.collision_data, pin.GeometryType.COLLISION))
    for i in idx:
        pin.forwardKinematics(model, viz.data, Q[i])
        with anim.at_frame(vis, float((t[i] - t[0]) * FPS)) as frame:
            for geom, gdata, kind in kinds:
                pin.updateGeometryPlacements(model, viz.data, geom, gdata)
                for k, g in enumerate(geom.geometryObjects):
                    frame[viz.getViewerNodeName(g, kind)].set_transform(gdata.oMg[k].homogeneous)
    vis.set_animation(anim, play=False, repetitions=10**6 if loop else 1)  # three.js: 0 also plays once


def polyline(node: Any, world: NDArray[np.float64], colour: int, radius: float) -> None:
    """``world`` ``(K, 3)`` [m] under the meshcat ``node``: a 1-px line plus a tube of at most 200 cylinders."""
    node["line"].set_object(mg.Line(mg.PointsGeometry(world.T.astype(np.float32)), mg.LineBasicMaterial(color=colour)))
    keep = world[sample_frames(len(world), 201)]
    for i, (a, b) in enumerate(zip(keep[:-1], keep[1:])):
        d = b - a
        n = float(np.linalg.norm(d))
        if n < 1e-9:
            continue
        y = np.array([0.0, 1.0, 0.0])
        axis = np.cross(y, d / n)
        s = float(np.linalg.norm(axis))
        ang = float(np.arctan2(s, y @ (d / n)))
        R = tf.rotation_matrix(ang, axis / s) if s > 1e-9 else (np.eye(4) if d[1] > 0 else tf.rotation_matrix(np.pi, [1, 0, 0]))
        node[f"seg{i}"].set_object(mg.Cylinder(n, radius), mg.MeshLambertMaterial(color=colour))
        node[f"seg{i}"].set_transform(tf.translation_matrix((a + b) / 2) @ R)


@dataclass(frozen=True)
class PlanMotion:
    """A plan to animate: samples ``t`` ``(M,)`` [s], ``q`` ``(M, 6)`` [rad]; ``waypoints`` ``(N, 6)`` and
    ``t_knots`` ``(N,)`` when the arm is at each (none for plain samples); ``timed``: the time law came
    with the plan."""

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    waypoints: NDArray[np.float64]
    t_knots: NDArray[np.float64]
    timed: bool


def plan_motion(robot: Any, plan: Any, times: ArrayLike | None = None, max_frames: int = 400) -> PlanMotion:
    """The samples to animate along ``plan`` (module docstring): ``max_frames`` evenly spaced times
    plus every waypoint's time.

    Raises:
        InputError: a plan that is not ok (its reason), waypoints of the wrong shape or fewer than 2,
            ``times`` of the wrong length or not increasing, or ``times`` with a timed trajectory.
    """
    if hasattr(plan, "ok") and hasattr(plan, "path"):
        if not plan.ok:
            raise InputError(f"the plan has no path to show: {plan.reason}")
        plan = plan.path
    if hasattr(plan, "t") and hasattr(plan, "q"):  # samples of a timed motion: shown as they are
        if times is not None:
            raise InputError("times= is for waypoints; this trajectory is timed already")
        t, Q = as_trajectory(plan, robot.dof)
        return PlanMotion(t - t[0], Q, Q[:0], t[:0], True)
    timed = hasattr(plan, "t_knots") and hasattr(plan, "waypoints") and hasattr(plan, "evaluate")
    if timed:
        if times is not None:
            raise InputError("times= is for waypoints; this trajectory is timed already")
        P, tk = np.asarray(plan.waypoints, dtype=float), np.asarray(plan.t_knots, dtype=float)
    else:
        P = np.asarray(plan, dtype=float)
        if P.ndim != 2 or len(P) < 2:
            raise InputError(f"a plan needs (N >= 2, {robot.dof}) waypoints [rad], got shape {P.shape}")
        if times is None:
            v = np.asarray(robot.velocity_limits, dtype=float)
            tk = np.concatenate([[0.0], np.cumsum((np.abs(np.diff(P, axis=0)) / v).max(axis=1))])
        else:
            tk = np.asarray(times, dtype=float)
        tk, P = as_trajectory(P, robot.dof, tk)  # shapes, finite, strictly increasing
    t = np.union1d(np.linspace(tk[0], tk[-1], max(int(max_frames), 2)), tk)
    if timed:
        Q = plan.evaluate(t)[0]
    else:
        Q = np.column_stack([np.interp(t, tk, P[:, j]) for j in range(P.shape[1])])  # straight segments
    return PlanMotion(t, Q, P, tk, timed)
