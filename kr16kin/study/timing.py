"""The demo's timing and program section: cycle time per branch, torques, a KRL program per branch.

For every branch that follows the whole path (all accuracy points feasible, continuous):

1. the paper's timing, the interpolation scaled to the joint speed limits
   (:func:`kr16kin.motion.timing.velocity_scaled`: its duration, its peak ratios to the
   acceleration and torque limits, and the uniform slow-down that would make it respect them);
2. the time-optimal timing under velocity, acceleration and torque limits with the payload
   (:func:`kr16kin.motion.timing.time_optimal`) on the same geometric curve, its gain, which
   limits bind, and its computation time;
3. the time-optimal trajectory's dense verification: FK of ``samples`` samples against the path
   (:func:`kr16kin.motion.verify.verify_trajectory`) and RNEA torques against the effort limits;
4. a KRL module (:func:`kr16kin.export.krl.build_program`): ``LIN`` through the points of a line,
   ``CIRC`` through those of an arc, the branch's Status/Turn at each.

A branch that does not follow the whole path is listed with the reason (its first infeasible point).
With a ``scene``, a branch that collides at an accuracy point (``blocked``) or along its
time-optimal trajectory (every sample checked) still gets its program, with the collision
(where, with what) in ``cell_collision`` and as a warning in the program's header: a program is
meant for a controller, and this one would hit the cell.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..dynamics import Payload, TorqueStats, joint_torques, torque_stats
from ..errors import InfeasibleTimingError
from ..export.krl import KrlProgram, build_program
from ..motion.interpolation import SampledTrajectory
from ..motion.paths import Arc, CartesianPath
from ..motion.timing import TimeOptimalTrajectory, VelocityScaled, time_optimal, velocity_scaled
from ..motion.tracking import Tracking
from ..motion.verify import Deviation, verify_trajectory
from ..robot import Robot
from ..cell.scene import Scene
from .cell import point_ranges

__all__ = ["BranchTiming", "PathTiming", "time_path"]


@dataclass
class BranchTiming:
    """One branch's timing on one path (``reason`` says why it was not timed, ``""`` when it was)."""

    index: int
    name: str
    reason: str = ""
    velocity_scaled: VelocityScaled | None = None
    time_optimal: TimeOptimalTrajectory | None = None
    deviation: Deviation | None = None
    samples: SampledTrajectory | None = None
    torques: NDArray[np.float64] | None = None
    torque_stats: TorqueStats | None = None
    program: KrlProgram | None = None
    cell_collision: str = ""  # where the branch collides in the cell ("" free, or no cell)

    @property
    def gain(self) -> float | None:
        """1 - time-optimal / velocity-scaled (feasible) duration."""
        if self.time_optimal is None or self.velocity_scaled is None:
            return None
        return 1.0 - self.time_optimal.duration / self.velocity_scaled.trajectory.duration

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"index": self.index, "name": self.name, "reason": self.reason}
        if self.time_optimal is not None and self.velocity_scaled is not None:
            d.update(velocity_scaled=self.velocity_scaled.to_dict(), time_optimal=self.time_optimal.to_dict(),
                     gain=self.gain, deviation=self.deviation.to_dict() if self.deviation else None,
                     torques=self.torque_stats.to_dict() if self.torque_stats else None,
                     program=self.program.name if self.program else None,
                     cell_collision=self.cell_collision or None)
        return d


@dataclass
class PathTiming:
    """The section for one path: ``branches`` (all 8), the payload, ``time_s`` wall time."""

    path: str
    branches: list[BranchTiming] = field(default_factory=list)
    payload: Payload | None = None
    time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"payload": self.payload.to_dict() if self.payload else None, "time_s": self.time_s,
                "branches": [b.to_dict() for b in self.branches]}


def time_path(robot: Robot, name: str, path: CartesianPath, tracking: Tracking, *, payload: Payload | None = None,
              samples: int = 1000, progress: Callable[[str], None] = print, scene: Scene | None = None,
              blocked: Mapping[int, Mapping[str, Any]] | None = None) -> PathTiming:
    """Steps 1-4 of the module docstring for every branch of ``tracking`` (``path``'s accuracy points).

    ``scene``: the cell the programs must be free in; ``blocked``: per branch index the accuracy
    points that collide in it (:meth:`kr16kin.study.cell.CellVerdicts.blocked`).
    """
    t0 = time.perf_counter()
    out = PathTiming(name, payload=payload)
    progress(f"[{name}] time-optimal timing (TOPP-RA, torque limits) and KRL program per branch")
    motion = "circ" if isinstance(path, Arc) else "lin"
    for bt in tracking.branches:
        bt_out = BranchTiming(bt.index, bt.name)
        out.branches.append(bt_out)
        if not bt.complete:
            bad = [k for k, r in enumerate(bt.reasons) if r]
            bt_out.reason = (f"infeasible at point {bad[0]}: {bt.reasons[bad[0]]}" if bad
                             else f"not continuous (joint jumps at points {list(bt.jumps)})")
            continue
        try:
            bt_out.velocity_scaled = velocity_scaled(robot, bt.q, u_knots=tracking.s, payload=payload)
            bt_out.time_optimal = to = time_optimal(robot, bt.q, u_knots=tracking.s, payload=payload)
        except InfeasibleTimingError as exc:
            bt_out.reason = str(exc)
            continue
        bt_out.deviation = verify_trajectory(robot, path, to, samples, knot_targets=tracking.targets, scene=scene)
        bt_out.samples = to.sample(samples)
        s = bt_out.samples
        bt_out.torques = joint_torques(robot, s.q, s.qd, s.qdd, payload)
        bt_out.torque_stats = torque_stats(bt_out.torques, robot.effort_limits)
        vs = bt_out.velocity_scaled
        info = (blocked or {}).get(bt.index)
        cell = repr(scene.name) if scene is not None else "the cell"
        if info:
            bt_out.cell_collision = (f"collides in {cell} at accuracy {point_ranges(info['points'])} "
                                     f"({'; '.join(info['pairs'])})")
        elif bt_out.deviation.collision is not None:
            bt_out.cell_collision = f"the time-optimal trajectory collides in {cell}: {bt_out.deviation.collision}"
        warning = ((f" WARNING: {bt_out.cell_collision}; do not run it in this cell",) if bt_out.cell_collision
                   else ())
        bt_out.program = build_program(
            robot, bt.q, motion=motion, name=f"{name}_branch{bt.index}", style="expert",  # $TOOL from the .dat
            comments=(f" kr16kin: {name}, branch {bt.index} {bt.name}, {len(bt.q)} accuracy points",
                      (f" cycle time along the path: time-optimal {to.duration:.3f} s (payload "
                       f"{payload.mass if payload else 0:g} kg), velocity-scaled {vs.trajectory.duration:.3f} s"),
                      *warning))
    out.time_s = time.perf_counter() - t0
    return out
