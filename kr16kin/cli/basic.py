"""``kr16kin info`` and ``kr16kin fk``."""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from ..poses import to_kuka
from .common import add_robot_args, load_robot, matrix_str, print_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="the robot: chain, limits, masses, zero-pose flange")
    add_robot_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=info)

    p = sub.add_parser("fk", help="forward kinematics: the flange pose for joint values A1..A6")
    p.add_argument("q", nargs=6, type=float, metavar="A", help="joint values A1 .. A6 [rad, or deg with --deg]")
    p.add_argument("--deg", action="store_true", help="joint values in degrees")
    add_robot_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=fk)


def info_dict(robot) -> dict:
    T0 = robot.fk(np.zeros(robot.dof))
    masses = list(robot.link_masses.values())
    return {
        "name": robot.name,
        "urdf": str(robot.urdf_path) if robot.urdf_path else None,
        "base": robot.base_link,
        "tip": robot.tip_link,
        "joints": [
            {"name": j.name, "type": j.type, "child": j.child, "lower_deg": float(np.degrees(lo)),
             "upper_deg": float(np.degrees(up)), "velocity_deg_s": float(np.degrees(v)), "effort_Nm": float(e),
             "mass_kg": m}
            for j, lo, up, v, e, m in zip(robot.chain, robot.lower, robot.upper, robot.velocity_limits,
                                          robot.effort_limits, masses)
        ],
        "moving_mass_kg": float(pin.computeTotalMass(robot.model)),
        "zero_pose_flange": T0.tolist(),
        "zero_pose_kuka": to_kuka(T0).tolist(),
        "ik_family": family_dict(robot),
    }


def family_dict(robot) -> dict:
    """The closed-form family :func:`kr16kin.ik.closed_form.detect.detect` finds and its derived parameters,
    or why none fits (``kind`` None)."""
    from ..errors import KinematicsError
    from ..ik.closed_form.detect import detect

    try:
        fam = detect(robot)
    except KinematicsError as exc:
        return {"kind": None, "reason": str(exc)}
    return {**fam.as_dict(), "summary": fam.describe()}


def info(args: argparse.Namespace) -> int:
    robot = load_robot(args)
    d = info_dict(robot)
    if args.json:
        print_json(d)
        return 0
    print(f"robot      {d['name']}   ({d['urdf'] or 'bundled'})")
    print(f"chain      {d['base']} -> {d['tip']}, {robot.dof} revolute joints")
    w = max(12, 2 + max(len(j["name"]) for j in d["joints"]))  # other arms' joint names are longer
    print(f"{'joint':<{w}}{'type':<12}{'lower deg':>10}{'upper deg':>10}{'deg/s':>8}{'N m':>8}{'kg':>8}  link")
    for j in d["joints"]:
        print(f"{j['name']:<{w}}{j['type']:<12}{j['lower_deg']:>10.1f}{j['upper_deg']:>10.1f}"
              f"{j['velocity_deg_s']:>8.0f}{j['effort_Nm']:>8.0f}{j['mass_kg']:>8.2f}  {j['child']}")
    print(f"moving mass {d['moving_mass_kg']:.2f} kg (pinocchio.computeTotalMass)")
    k = d["zero_pose_kuka"]
    print("flange at q = 0:")
    print(matrix_str(np.array(d["zero_pose_flange"])))
    print(f"  KUKA  X {k[0]:.3f}  Y {k[1]:.3f}  Z {k[2]:.3f} mm   A {k[3]:.3f}  B {k[4]:.3f}  C {k[5]:.3f} deg")
    fam = d["ik_family"]
    if fam["kind"] is None:
        print(f"IK family  none (solver=\"analytic\" refuses this arm): {fam['reason']}")
        return 0
    label = {"opw": "opw (ortho-parallel base, spherical wrist)", "ur": "ur (axes 2-4 parallel, offset wrist)"}
    print(f"IK family  {label.get(fam['kind'], fam['kind'])}, parameters derived from the model:")
    for key, v in fam["params"].items():
        if isinstance(v, list):  # offsets [rad] or sign corrections
            shown = " ".join(f"{x:.6g}" for x in v) + ("  [rad]" if key == "offsets" else "")
        else:
            shown = f"{v:.6g}  [m]"
        print(f"  {key:<17}{shown}")
    print(f"  {fam['summary']}")
    return 0


def fk(args: argparse.Namespace) -> int:
    robot = load_robot(args)
    q = np.radians(args.q) if args.deg else np.array(args.q)
    T = robot.fk(q)
    k = to_kuka(T)
    lim = robot.within_limits(q)
    if args.json:
        print_json({"q_rad": q.tolist(), "pose": T.tolist(),
                    "kuka": dict(zip(["X_mm", "Y_mm", "Z_mm", "A_deg", "B_deg", "C_deg"], k.tolist())),
                    "within_limits": lim})
        return 0
    print(f"q [deg]  {'  '.join(f'{x:.4f}' for x in np.degrees(q))}" + ("" if lim else "   (outside joint limits)"))
    print(f"{robot.tip_link} in {robot.base_link}:")
    print(matrix_str(T))
    print(f"KUKA  X {k[0]:.3f}  Y {k[1]:.3f}  Z {k[2]:.3f} mm   A {k[3]:.4f}  B {k[4]:.4f}  C {k[5]:.4f} deg")
    return 0
