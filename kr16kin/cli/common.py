"""Helpers shared by the command modules: the robot, poses, seeds, tool frames, JSON documents.

Options that several commands share are added by one function each (``add_robot_args``,
``add_tool_arg``, ``add_output_args``), so that a new command gets the same words, units
and checks. Units on the command line: metres and radians, or millimetres and degrees
where an option says so (``--kuka``, ``--tool``); a seed takes the target's units.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from importlib import resources
from typing import Any

import numpy as np

from ..errors import InputError
from ..poses import from_kuka, to_kuka
from ..robot import Robot
from ..study.warmup import steps_for, warm_up
from .exits import reading
from .limits import input_file

#: Version of every JSON document the command line writes (``"format_version"``).
FORMAT_VERSION = 1

KUKA_KEYS = ("X_mm", "Y_mm", "Z_mm", "A_deg", "B_deg", "C_deg")

#: Largest translation [mm] and angle [deg] a pose, tool or base frame of the command line may have:
#: 1 km and 100 turns (past them a value is a unit mistake, and the solvers' arithmetic overflows).
MAX_POSE_MM = 1e6
MAX_POSE_DEG = 36000.0


def checked_kuka(values: Sequence[float], option: str, given: str = "X Y Z mm, A B C deg") -> np.ndarray:
    """KUKA XYZABC values (mm, deg) if finite and within :data:`MAX_POSE_MM` / :data:`MAX_POSE_DEG`.

    Raises:
        InputError: naming ``option`` and the first value out of range.
    """
    v = np.asarray(values, dtype=float)
    with np.errstate(all="ignore"):
        ok = np.isfinite(v) & (np.abs(v) <= np.r_[[MAX_POSE_MM] * 3, [MAX_POSE_DEG] * 3])
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise InputError(f"{option} needs 6 finite numbers ({given}), {'XYZABC'[i]} within "
                         f"{'1 km' if i < 3 else '100 turns'}; got {' '.join(map(str, values))}")
    return v


def add_robot_args(p: argparse.ArgumentParser, *, tool: bool = True) -> None:
    """``--urdf F --base L --tip L`` (which robot; default the bundled KR 16-2) and ``--tool``."""
    p.add_argument("--urdf", metavar="FILE", help="URDF file (default: the bundled KUKA KR 16-2)")
    p.add_argument("--base", metavar="LINK", help="base link of the chain (default: found automatically)")
    p.add_argument("--tip", metavar="LINK", help="tip link of the chain (default: found automatically)")
    if tool:
        add_tool_arg(p)


def add_tool_arg(p: argparse.ArgumentParser) -> None:
    """``--tool X Y Z A B C``: the tool centre point in the tip frame (KUKA ``$TOOL``, mm and deg)."""
    p.add_argument("--tool", nargs=6, type=float, metavar=("X", "Y", "Z", "A", "B", "C"),
                   help="tool frame in the tip (flange) frame, KUKA $TOOL: X Y Z [mm], A B C [deg] "
                        "(default: none, the TCP is the tip link)")


def add_output_args(p: argparse.ArgumentParser) -> None:
    """``--no-clobber``: refuse existing outputs (by default they are replaced, and said so)."""
    p.add_argument("--no-clobber", action="store_true",
                   help="refuse to replace existing output files (default: replace them and say so)")


def tool_pose(args: argparse.Namespace) -> np.ndarray | None:
    """The ``--tool`` transform (4x4, metres), or ``None``.

    Raises:
        InputError: a non-finite value.
    """
    values = getattr(args, "tool", None)
    if values is None:
        return None
    return from_kuka(checked_kuka(values, "--tool"))


def add_base_frame_arg(p: argparse.ArgumentParser) -> None:
    """``--base-frame X Y Z A B C``: a workpiece base (KUKA ``$BASE``) in the robot's base frame, mm and deg."""
    p.add_argument("--base-frame", nargs=6, type=float, metavar="V",
                   help="workpiece base ($BASE) in the robot's base frame, X Y Z mm A B C deg: poses are in it")


def base_frame(args: argparse.Namespace) -> Any:
    """The ``--base-frame`` as a 4x4 pose [m], or None."""
    v = getattr(args, "base_frame", None)
    return from_kuka(checked_kuka(v, "--base-frame")) if v else None


def load_robot(args: argparse.Namespace) -> Robot:
    """The robot of ``--urdf/--base/--tip`` with the ``--tool`` frame.

    Raises:
        InputFileError: the URDF cannot be read or used (exit code 3).
    """
    tool = tool_pose(args)
    if args.urdf:
        input_file(args.urdf, what="URDF")
        with reading(args.urdf, "URDF"):
            return Robot.from_urdf(args.urdf, base=args.base, tip=args.tip, tool=tool)
    if args.base or args.tip:
        return Robot.from_urdf(_bundled(), base=args.base, tip=args.tip, tool=tool)
    return Robot.kr16(tool=tool)


def _bundled() -> str:
    return str(resources.files("kr16kin.urdf") / "kr16_2.urdf")


def add_pose_args(p: argparse.ArgumentParser) -> None:
    """The target pose ``X Y Z A B C`` and ``--kuka``."""
    p.add_argument("pose", nargs=6, type=float, metavar="V",
                   help="X Y Z [m] and A B C [rad] (R = Rz(A) Ry(B) Rx(C)); mm and deg with --kuka")
    p.add_argument("--kuka", action="store_true", help="KUKA XYZABC: millimetres and degrees (the seed too)")


def target_pose(args: argparse.Namespace) -> np.ndarray:
    """The 4x4 target [m] of ``pose`` (``--kuka``: mm, deg; otherwise m, rad).

    Raises:
        InputError: a non-finite value.
    """
    v = np.asarray(args.pose, dtype=float)
    if not np.all(np.isfinite(v)):
        raise InputError(f"the pose needs 6 finite numbers, got {' '.join(map(str, args.pose))}")
    if args.kuka:
        return from_kuka(checked_kuka(v, "the pose"))
    with np.errstate(all="ignore"):
        kuka = np.concatenate([1000.0 * v[:3], np.degrees(v[3:])])
    return from_kuka(checked_kuka(kuka, "the pose", "X Y Z m, A B C rad; mm and deg with --kuka"))


def joint_values(robot: Robot, values: Sequence[float], *, deg: bool, option: str,
                 check_limits: bool = False) -> np.ndarray:
    """Joint values of an option in radians, validated (``deg``: given in degrees).

    Raises:
        InputError: a non-finite value, or (``check_limits``) a value outside the joint limits,
            reported in the option's own unit.
    """
    v = np.asarray(values, dtype=float)
    unit = "deg" if deg else "rad"
    if not np.all(np.isfinite(v)):
        raise InputError(f"{option} needs {robot.dof} finite joint values [{unit}], got {' '.join(map(str, values))}")
    q = np.radians(v) if deg else v
    if check_limits:
        conv = np.degrees if deg else (lambda x: x)
        for i, (x, lo, hi) in enumerate(zip(q, robot.lower, robot.upper)):
            if not lo - 1e-9 <= x <= hi + 1e-9:
                hint = "" if deg else " (the seed is in radians; with --kuka it is in degrees)"
                raise InputError(f"{option}: A{i + 1} = {v[i]:g} {unit} is outside the joint limits "
                                 f"[{conv(lo):.4g}, {conv(hi):.4g}] {unit}{hint}")
    return q


def kuka_dict(T: np.ndarray) -> dict[str, float]:
    """KUKA XYZABC of a pose, with units in the keys."""
    return dict(zip(KUKA_KEYS, (float(x) for x in to_kuka(T))))


def tool_dict(robot: Robot) -> dict[str, float] | None:
    """The robot's tool frame as KUKA XYZABC (``None`` without one)."""
    return None if np.array_equal(robot.tool, np.eye(4)) else kuka_dict(robot.tool)


def json_document(kind: str, body: dict[str, Any]) -> dict[str, Any]:
    """A JSON document of the command line: ``{"format": "kr16kin.<kind>", "format_version": 1, ...}``."""
    return {"format": f"kr16kin.{kind}", "format_version": FORMAT_VERSION, **body}


def matrix_str(T: np.ndarray) -> str:
    return "\n".join("  [" + "  ".join(f"{x: .6f}" for x in row) + "]" for row in T)


def print_json(obj: Any) -> None:
    print(json.dumps(obj, indent=2))


def prepare(robot: Robot | None, solvers: Sequence[str] = ("analytic",), scene: Any = None) -> None:
    """Compile (or load) the kernels a command needs before its timed work, with the first-use notice."""
    warm_up(steps_for(robot, solvers, scene=scene))
