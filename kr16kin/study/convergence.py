"""The convergence study: the deviation of one branch as the accuracy points grow (Figs. 7-8).

The paper notes that "using more accuracy points will increase the precision of tracking".
:func:`convergence` tracks one branch of a path (:func:`kr16kin.motion.tracking.track_path`)
with 5, 11, 21, 41, 81 accuracy points, interpolates it with each method
(:class:`kr16kin.motion.interpolation.JointTrajectory`) and verifies it by dense FK
(:func:`kr16kin.motion.verify.verify_trajectory`): max and RMS position and orientation
deviation [m, rad] per (count, method).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Sequence

from numpy.typing import ArrayLike

from ..errors import InputError
from ..motion.interpolation import METHODS, JointTrajectory
from ..motion.tracking import track_path
from ..motion.verify import verify_trajectory

if TYPE_CHECKING:
    from ..motion.paths import CartesianPath
    from ..robot import Robot

__all__ = ["convergence", "COUNTS"]

#: Accuracy-point counts of the convergence study.
COUNTS = (5, 11, 21, 41, 81)


def convergence(robot: Robot, path: CartesianPath, branch: int, *, counts: Sequence[int] = COUNTS,
                methods: Sequence[str] = METHODS, solver: str = "analytic", samples: int = 1000,
                q_start: ArrayLike | None = None, **options: Any) -> list[dict[str, Any]]:
    """Deviation of branch ``branch`` tracked with each count of accuracy points, per method.

    Returns:
        One row per (count, method): ``n``, ``method``, ``complete`` (all points feasible,
        continuous), and when complete ``max_position_m``, ``rms_position_m``,
        ``max_orientation_rad``, ``rms_orientation_rad``, ``max_knot_position_m``, ``duration_s``.

    Raises:
        InputError: a count below 2, a branch outside 0..7, an unknown method.
    """
    if not 0 <= int(branch) < 8:
        raise InputError(f"branch must be in 0..7, got {branch!r}")
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise InputError(f"unknown interpolation method(s) {bad}; expected some of {METHODS}")
    rows = []
    for n in counts:
        tr = track_path(robot, path, n, solver=solver, q_start=q_start, **options).branches[int(branch)]
        for m in methods:
            row: dict[str, Any] = {"n": int(n), "method": m, "complete": tr.complete}
            if tr.complete:
                jt = JointTrajectory(tr.q, m, velocity_limits=robot.velocity_limits)  # type: ignore[arg-type]
                row.update(verify_trajectory(robot, path, jt, samples).to_dict())
                row["duration_s"] = jt.duration
            rows.append(row)
    return rows
