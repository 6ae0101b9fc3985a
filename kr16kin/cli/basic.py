"""``kr16kin info`` and ``kr16kin fk``."""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from ..errors import KinematicsError
from .common import (add_base_frame_arg, add_robot_args, base_frame, joint_values, json_document, kuka_dict,
                     load_robot, matrix_str, prepare, print_json, tool_dict)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="the robot: chain, limits, masses, zero-pose flange")
    add_robot_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=info)

    p = sub.add_parser("fk", help="forward kinematics: the flange pose for joint values A1..A6")
    p.add_argument("q", nargs=6, type=float, metavar="A", help="joint values A1 .. A6 [rad, or deg with --deg]")
    p.add_argument("--deg", action="store_true", help="joint values in degrees")
    add_base_frame_arg(p)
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
        "tool": tool_dict(robot),
        "zero_pose_m": T0.tolist(),
        "zero_pose_kuka": kuka_dict(T0),
        "ik_family": family_dict(robot),
    }


def family_dict(robot) -> dict:
    """The closed-form family :func:`kr16kin.ik.closed_form.detect.detect` finds and its derived parameters,
    or why none fits (``kind`` None)."""
    from ..ik.closed_form.detect import detect  # the closed forms load here, not at every command's startup

    try:
        fam = detect(robot)
    except KinematicsError as exc:
        return {"kind": None, "reason": str(exc)}
    d = fam.as_dict()
    out = {"kind": fam.kind, "params": {_param_key(k): list(v) if isinstance(v, tuple) else v
                                        for k, v in d["params"].items()}}
    if fam.kind == "opw":
        out["T_base_family_m"] = fam.T_base_family.tolist()
        out["T_family_tip_m"] = fam.T_family_tip.tolist()
    out.update({k: d[k] for k in ("refined", "snap_position_m", "snap_orientation_rad", "check_time_s")})
    out["summary"] = fam.describe()
    return out


def _param_key(name: str) -> str:
    """A family parameter's JSON key with its unit: lengths [m], ``offsets`` [rad], sign factors bare."""
    if name == "offsets":
        return "offsets_rad"
    if "sign" in name:
        return name
    return f"{name}_m"


def info(args: argparse.Namespace) -> int:
    robot = load_robot(args)
    prepare(robot, ())
    d = info_dict(robot)
    if args.json:
        print_json(json_document("info", d))
        return 0
    print(f"robot      {d['name']}   ({d['urdf'] or 'bundled'})")
    print(f"chain      {d['base']} -> {d['tip']}, {robot.dof} revolute joints")
    w = max(12, 2 + max(len(j["name"]) for j in d["joints"]))  # other arms' joint names are longer
    print(f"{'joint':<{w}}{'type':<12}{'lower deg':>10}{'upper deg':>10}{'deg/s':>8}{'N m':>8}{'kg':>8}  link")
    for j in d["joints"]:
        print(f"{j['name']:<{w}}{j['type']:<12}{j['lower_deg']:>10.1f}{j['upper_deg']:>10.1f}"
              f"{j['velocity_deg_s']:>8.0f}{j['effort_Nm']:>8.0f}{j['mass_kg']:>8.2f}  {j['child']}")
    print(f"moving mass {d['moving_mass_kg']:.2f} kg (pinocchio.computeTotalMass)")
    k = list(d["zero_pose_kuka"].values())
    print(("TCP (tool " + _kuka_str(d["tool"]) + ")") if d["tool"] else "flange", "at q = 0:")
    print(matrix_str(np.array(d["zero_pose_m"])))
    print(f"  KUKA  X {k[0]:.3f}  Y {k[1]:.3f}  Z {k[2]:.3f} mm   A {k[3]:.3f}  B {k[4]:.3f}  C {k[5]:.3f} deg")
    fam = d["ik_family"]
    if fam["kind"] is None:
        print(f"IK family  none (kr16kin ik uses the general 6R solver; --solver analytic refuses this arm): "
              f"{fam['reason']}")
        return 0
    label = {"opw": "opw (ortho-parallel base, spherical wrist)", "ur": "ur (axes 2-4 parallel, offset wrist)"}
    print(f"IK family  {label.get(fam['kind'], fam['kind'])}, parameters derived from the model:")
    for key, v in fam["params"].items():
        if isinstance(v, list):  # offsets [rad] or sign corrections
            shown = " ".join(f"{x:.6g}" for x in v) + ("  [rad]" if key.endswith("_rad") else "")
        else:
            shown = f"{v:.6g}  [m]"
        print(f"  {key.removesuffix('_m').removesuffix('_rad'):<17}{shown}")
    print(f"  {fam['summary']}")
    return 0


def _kuka_str(k: dict[str, float]) -> str:
    return "  ".join(f"{key[0]} {v:.3f}" for key, v in k.items()).replace("  A", " mm   A", 1) + " deg"


def fk(args: argparse.Namespace) -> int:
    robot = load_robot(args)
    q = joint_values(robot, args.q, deg=args.deg, option="A1..A6")
    prepare(robot, ())
    base = base_frame(args)
    T = robot.fk(q, base_frame=base)
    k = kuka_dict(T)
    lim = bool(robot.within_limits(q))
    if args.json:
        print_json(json_document("fk", {"robot": robot.name, "tool": tool_dict(robot),
                                        "base_frame": None if base is None else kuka_dict(base), "q_rad": q.tolist(),
                                        "q_deg": np.degrees(q).tolist(), "pose_m": T.tolist(), "kuka": k,
                                        "within_limits": lim}))
        return 0
    print(f"q [deg]  {'  '.join(f'{x:.4f}' for x in np.degrees(q))}" + ("" if lim else "   (outside joint limits)"))
    tcp = f"TCP (tool {_kuka_str(tool_dict(robot))})" if tool_dict(robot) else robot.tip_link
    print(f"{tcp} in {robot.base_link if base is None else 'the --base-frame'}:")
    print(matrix_str(T))
    print(f"KUKA  X {k['X_mm']:.3f}  Y {k['Y_mm']:.3f}  Z {k['Z_mm']:.3f} mm   "
          f"A {k['A_deg']:.4f}  B {k['B_deg']:.4f}  C {k['C_deg']:.4f} deg")
    return 0
