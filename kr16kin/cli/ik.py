"""``kr16kin ik``: every IK solution of one TCP pose, with branch, KUKA S/T, residuals, limits.

The target is X Y Z [m] A B C [rad], or with ``--kuka`` [mm, deg]; ``--seed`` takes the same
angle unit as the target and must lie inside the joint limits. Exit code 0 when the pose has
a solution, 1 when it has none (the reason is printed), as ``kr16kin view ik``.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from .common import (
    add_base_frame_arg,
    base_frame,
    add_pose_args,
    add_robot_args,
    joint_values,
    json_document,
    kuka_dict,
    load_robot,
    prepare,
    print_json,
    target_pose,
    tool_dict,
)
from .exits import Exit, reading
from .scene_option import add_scene_arg, clearance_m, collision_text, load_scene


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ik", help="inverse kinematics: every solution for a TCP pose X Y Z A B C")
    add_pose_args(p)
    p.add_argument("--solver", metavar="NAME",
                   help="IK solver (kr16kin.ik.available(); default: the arm's closed form if it has one, else "
                        "general: every solution either way)")
    p.add_argument("--seed", nargs=6, type=float, metavar="A",
                   help="seed A1..A6 in the target's angle unit (rad; deg with --kuka), inside the joint limits: "
                        "sorts solutions by distance, fixes free joints at singularities")
    p.add_argument("--raw", action="store_true", help="the raw geometric branches (limits=False)")
    add_base_frame_arg(p)
    add_robot_args(p)
    add_scene_arg(p)
    p.add_argument("--collision-free", action="store_true", help="keep only collision-free solutions (with --scene)")
    p.add_argument("--json", action="store_true", help="print JSON (format kr16kin.ik)")
    p.set_defaults(func=ik)


def solutions_json(r: Any) -> list[dict[str, Any]]:
    """The solutions of an :class:`~kr16kin.ik.IKResult` with units in the keys."""
    return [{"q_rad": s.q.tolist(), "q_deg": np.degrees(s.q).tolist(), "branch": s.branch.name,
             "status": s.branch.status, "turn": s.branch.turn, "position_residual_m": s.position_residual,
             "orientation_residual_rad": s.orientation_residual, "within_limits": bool(s.within_limits),
             "singular": bool(s.singular),
             **({} if r.collisions is None else {"collision": list(s.collision) if s.collision else None})}
            for s in r]


#: Solver diagnostics named with their units: the BA's fitness (Eq. 31, plus ``(0.5 m/rad theta)^2`` for
#: poses) is in m^2; LM's error is the norm of the SE(3) log ``(v [m], w [rad])``, 1 m counted as 1 rad.
INFO_KEYS = {"fitness": "fitness_m2", "error_norm": "error_norm_m_rad"}


def solver_info(info: dict[str, Any]) -> dict[str, Any]:
    """A solver's scalar diagnostics; counts (integers) are named ``n_<name>`` (``n_evaluations``),
    values get their unit (:data:`INFO_KEYS`)."""
    out: dict[str, Any] = {}
    for k, v in info.items():
        if isinstance(v, bool) or isinstance(v, (str, type(None))):
            out[k] = v
        elif isinstance(v, (int, np.integer)):
            out[k if k.startswith("n_") else f"n_{k}"] = int(v)
        elif isinstance(v, (float, np.floating)):
            out[INFO_KEYS.get(k, k)] = float(v)
    return out


def ik(args: argparse.Namespace) -> int:
    robot = load_robot(args)
    T = target_pose(args)
    seed = None if args.seed is None else joint_values(robot, args.seed, deg=args.kuka, option="--seed",
                                                        check_limits=True)
    options: dict[str, Any] = {"limits": False} if args.raw else {}
    if args.scene:
        with reading(args.scene, "cell file"):
            scene = load_scene(args)
    else:
        scene = None
    if scene is not None or args.collision_free:
        options.update(scene=scene, collision_free=args.collision_free, clearance=clearance_m(args))
    base = base_frame(args)
    prepare(robot, (args.solver,), scene)
    r = robot.ik(T, solver=args.solver, q_seed=seed, base_frame=base, **options)
    code = Exit.OK if r.success else Exit.NO_RESULT
    if args.json:
        info = solver_info(r.info)
        print_json(json_document("ik", {
            "robot": robot.name, "tool": tool_dict(robot), "base_frame": None if base is None else kuka_dict(base),
            "solver": r.solver, "success": bool(r.success),
            "message": r.message, "time_s": r.time_s, "target": {"pose_m": T.tolist(), "kuka": kuka_dict(T)},
            "seed_rad": None if seed is None else seed.tolist(), "solutions": solutions_json(r), "info": info}))
        return code
    print(f"solver {r.solver}: {len(r)} solution(s) in {r.time_s * 1e6:.0f} us"
          + ("" if args.raw or r.solver not in ("analytic", "general")
             else " (in-limit, every winding; --raw for the geometric branches)"))
    if len(r) == 0 or r.message:
        print(r.message)
    if len(r):
        head = "  ".join(f"{f'A{i} deg':>9}" for i in range(1, 7))
        print(f" #  {head}  {'branch':<18}{'S/T':<10}{'pos m':>8}  {'ori rad':>8}  limits  singular"
              + ("  collision" if r.collisions is not None else ""))
        for i, s in enumerate(r):
            qs = "  ".join(f"{x:9.4f}" for x in np.degrees(s.q))
            print(f"{i:2d}  {qs}  {s.branch.name:<18}{f'S={s.branch.status} T={s.branch.turn}':<10}"
                  f"{s.position_residual:8.1e}  {s.orientation_residual:8.1e}  "
                  f"{'in' if s.within_limits else 'OUT':<6}  {'yes' if s.singular else 'no':<8}"
                  + (f"  {collision_text(s.collision)}" if r.collisions is not None else ""))
        print("KUKA S: bit 0 back, bit 1 up, bit 2 flip; T: bit i-1 set when Ai < 0")
    return code
