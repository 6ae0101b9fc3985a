"""Write ``urdf/kr16_2.urdf`` from the reference numbers and the inertial estimates below.

The kinematic chain (joint names, origins, axes, position and velocity limits) is the
ROS-Industrial ``kuka_kr16_support`` convention, copied number by number from
``shared/reference/kr16_2.md``. Everything else is this project's estimate:

* Masses: the KR 16-2 weighs about 235 kg; the fixed base is taken as 50 kg, the
  moving links as 185 kg, split by the size of their housings and the motors and
  gearboxes they carry (rotating column 70, lower arm 45, elbow housing with the
  A4-A6 motors 50, forearm 15, wrist 4, flange 1).
* Each link's mass is spread over a few solid primitives (boxes, cylinders) in its own
  frame at q = 0 (:data:`LINKS`); the link's centre of mass and inertia about it are the
  composite of the primitives (parallel-axis theorem). A composite of solid bodies is
  physically valid by construction: positive-definite inertia satisfying the triangle
  inequality. These primitives are an estimate of the mass distribution only, made before
  the real meshes were shipped, and are not written as geometry. Checked against the real
  shape (``tests/test_urdf.py``), the centre of mass lies inside the link's convex hull for
  every link but two: link_2's estimate puts its arm at y = +0.21 m (:data:`LINK_ARM_Y`) where
  the real arm lies at y = -0.077 .. -0.277 m (the estimated centre of mass is 0.29 m outside
  the hull), and link_6's flange disc sits 4 mm behind the real flange. They are kept, with
  FK, so that the dynamics stay comparable; re-estimating them is open.
* Geometry: the real shape of the robot, the ROS-Industrial ``kuka_kr16_support`` meshes
  shipped in ``urdf/meshes/`` (source commit and licence in ``urdf/meshes/README.md``),
  referenced by paths relative to the URDF, in each link's own frame (identity origins, as in
  ``kr16_2_macro.xacro``): ``<collision>`` the convex STL hull of each link
  (``meshes/collision/<link>.stl``, base_link included), ``<visual>`` the COLLADA mesh from
  KUKA's CAD (``meshes/visual/<link>.dae``). ``urdf/kr16_2.srdf`` (the self-collision pairs
  to skip) is written by ``tools/make_kr16_srdf.py`` from the real collision meshes.
* Effort limits: static gravity torque of the stretched arm with the rated 16 kg
  payload (A2 about 1000 N m, A3 about 250 N m) with a factor of about 2 for
  acceleration; wrist limits from the rated wrist moments with the same margin.

Run ``python tools/make_kr16_urdf.py`` (and ``tools/make_kr16_srdf.py`` if a mesh or a limit changes) after changing a number; ``tests/test_urdf.py``
checks that the committed file is what this script writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "urdf" / "kr16_2.urdf"
DEG = math.pi / 180.0
LINK_ARM_Y = 0.21  # [m] where the mass estimate puts link_2's arm (kept: the inertias are unchanged)
MESHES = "meshes"  # the mesh folder, relative to the URDF (urdf/meshes/)

ORANGE = ("kuka_orange", (0.96, 0.45, 0.05, 1.0))
GREY = ("kuka_grey", (0.25, 0.25, 0.27, 1.0))
STEEL = ("flange_steel", (0.75, 0.75, 0.78, 1.0))


@dataclass(frozen=True)
class Box:
    size: tuple[float, float, float]  # [m]
    centre: tuple[float, float, float]  # [m], in the link frame
    mass: float  # [kg]

    def inertia(self) -> np.ndarray:
        x, y, z = self.size
        m = self.mass / 12.0
        return np.diag([m * (y * y + z * z), m * (x * x + z * z), m * (x * x + y * y)])

    def xml(self) -> tuple[str, str]:
        return f'<box size="{_f(self.size)}"/>', "0 0 0"


@dataclass(frozen=True)
class Cyl:
    radius: float  # [m]
    length: float  # [m]
    centre: tuple[float, float, float]  # [m], in the link frame
    axis: str  # "x", "y" or "z"
    mass: float  # [kg]

    def inertia(self) -> np.ndarray:
        r, h, m = self.radius, self.length, self.mass
        along = 0.5 * m * r * r
        across = m * (3 * r * r + h * h) / 12.0
        d = {"x": 0, "y": 1, "z": 2}[self.axis]
        diag = [across] * 3
        diag[d] = along
        return np.diag(diag)

    def xml(self) -> tuple[str, str]:
        # URDF cylinders lie along their own z axis.
        rpy = {"x": f"0 {_g(math.pi / 2)} 0", "y": f"{_g(math.pi / 2)} 0 0", "z": "0 0 0"}[self.axis]
        return f'<cylinder radius="{_g(self.radius)}" length="{_g(self.length)}"/>', rpy


@dataclass(frozen=True)
class Link:
    name: str
    shapes: tuple
    material: tuple


@dataclass(frozen=True)
class Joint:
    name: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    axis: tuple[int, int, int]
    lower_deg: float
    upper_deg: float
    velocity_deg: float
    effort: float  # [N m], estimate (see module docstring)


LINKS = (
    Link("base_link", (Cyl(0.26, 0.24, (0.0, 0.0, 0.12), "z", 38.0),
                       Box((0.44, 0.44, 0.06), (0.0, 0.0, 0.03), 12.0)), GREY),
    Link("link_1", (Cyl(0.20, 0.30, (0.0, 0.0, -0.30), "z", 30.0),
                    Box((0.40, 0.34, 0.30), (0.12, 0.0, -0.06), 40.0)), ORANGE),
    Link("link_2", (Box((0.80, 0.16, 0.20), (0.34, LINK_ARM_Y, 0.0), 33.0),
                    Cyl(0.13, 0.24, (0.0, LINK_ARM_Y, 0.0), "y", 7.0),
                    Cyl(0.11, 0.22, (0.68, LINK_ARM_Y, 0.0), "y", 5.0)), ORANGE),
    Link("link_3", (Box((0.47, 0.26, 0.26), (-0.015, 0.0, 0.0), 40.0),
                    Cyl(0.12, 0.28, (0.0, 0.0, 0.0), "y", 10.0)), ORANGE),
    Link("link_4", (Cyl(0.075, 0.33, (-0.285, 0.0, 0.0), "x", 11.0),
                    Box((0.10, 0.16, 0.10), (-0.05, 0.0, 0.0), 4.0)), ORANGE),
    Link("link_5", (Cyl(0.06, 0.12, (0.0, 0.0, 0.0), "y", 2.5),
                    Cyl(0.055, 0.12, (0.06, 0.0, 0.0), "x", 1.5)), GREY),
    Link("link_6", (Cyl(0.0315, 0.033, (0.1415, 0.0, 0.0), "x", 1.0),), STEEL),
)

JOINTS = (
    Joint("joint_a1", "base_link", "link_1", (0.0, 0.0, 0.675), (0, 0, -1), -185, 185, 156, 1500.0),
    Joint("joint_a2", "link_1", "link_2", (0.26, 0.0, 0.0), (0, 1, 0), -155, 35, 156, 2000.0),
    Joint("joint_a3", "link_2", "link_3", (0.68, 0.0, 0.0), (0, 1, 0), -130, 154, 156, 800.0),
    Joint("joint_a4", "link_3", "link_4", (0.67, 0.0, -0.035), (-1, 0, 0), -350, 350, 330, 150.0),
    Joint("joint_a5", "link_4", "link_5", (0.0, 0.0, 0.0), (0, 1, 0), -130, 130, 330, 150.0),
    Joint("joint_a6", "link_5", "link_6", (0.0, 0.0, 0.0), (-1, 0, 0), -350, 350, 615, 80.0),
)


def _g(x: float) -> str:
    x = float(x)
    return str(int(x)) if x.is_integer() else repr(x)  # shortest exact round trip


def _f(v) -> str:
    return " ".join(_g(float(x)) for x in v)


def composite(shapes) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about it of a set of solid primitives."""
    mass = sum(s.mass for s in shapes)
    com = sum(s.mass * np.asarray(s.centre) for s in shapes) / mass
    inertia = np.zeros((3, 3))
    for s in shapes:
        d = np.asarray(s.centre) - com
        inertia += s.inertia() + s.mass * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def link_xml(link: Link) -> str:
    mass, com, inertia = composite(link.shapes)
    i = inertia
    lines = [f'  <link name="{link.name}">',
             "    <inertial>",
             f'      <origin xyz="{_f(np.round(com, 6))}" rpy="0 0 0"/>',
             f'      <mass value="{_g(mass)}"/>',
             f'      <inertia ixx="{i[0, 0]:.6f}" ixy="{i[0, 1]:.6f}" ixz="{i[0, 2]:.6f}" '
             f'iyy="{i[1, 1]:.6f}" iyz="{i[1, 2]:.6f}" izz="{i[2, 2]:.6f}"/>',
             "    </inertial>"]
    for kind, folder, ext in (("visual", "visual", "dae"), ("collision", "collision", "stl")):
        lines += [f"    <{kind}>",
                  '      <origin xyz="0 0 0" rpy="0 0 0"/>',
                  f'      <geometry><mesh filename="{MESHES}/{folder}/{link.name}.{ext}"/></geometry>']
        if kind == "visual":
            lines.append(f'      <material name="{link.material[0]}"/>')
        lines.append(f"    </{kind}>")
    lines.append("  </link>")
    return "\n".join(lines)


def joint_xml(j: Joint) -> str:
    return "\n".join([
        f'  <joint name="{j.name}" type="revolute">',
        f'    <origin xyz="{_f(j.xyz)}" rpy="0 0 0"/>',
        f'    <parent link="{j.parent}"/>',
        f'    <child link="{j.child}"/>',
        f'    <axis xyz="{_f(j.axis)}"/>',
        f'    <limit lower="{_g(j.lower_deg * DEG)}" upper="{_g(j.upper_deg * DEG)}" '
        f'effort="{_g(j.effort)}" velocity="{_g(j.velocity_deg * DEG)}"/>',
        "  </joint>"])


def urdf() -> str:
    materials = {link.material for link in LINKS}
    moving = sum(composite(link.shapes)[0] for link in LINKS[1:])
    parts = ['<?xml version="1.0"?>',
             "<!-- KUKA KR 16-2 for kr16kin. Generated by tools/make_kr16_urdf.py: edit that file, not this one.",
             "     Chain, limits and velocities: ROS-Industrial kuka_kr16_support convention (kr16_2_macro.xacro).",
             "     Geometry: the ROS-Industrial kuka_kr16_support meshes in meshes/ (source and licence: meshes/README.md).",
             "     Inertial parameters and effort limits: project estimates from primitive solids, see the",
             f"     generator's docstring. Moving mass {moving:g} kg + base {composite(LINKS[0].shapes)[0]:g} kg"
             " = about 235 kg (data sheet). -->",
             '<robot name="kuka_kr16_2">']
    for name, rgba in sorted(materials):
        parts.append(f'  <material name="{name}"><color rgba="{_f(rgba)}"/></material>')
    parts += [link_xml(link) for link in LINKS]
    parts += [joint_xml(j) for j in JOINTS]
    parts += ['  <link name="base"/>',
              '  <joint name="base_link-base" type="fixed">',
              '    <origin xyz="0 0 0" rpy="0 0 0"/>',
              '    <parent link="base_link"/>',
              '    <child link="base"/>',
              "  </joint>",
              '  <link name="tool0"/>',
              '  <joint name="joint_a6-tool0" type="fixed">',
              f'    <origin xyz="0.158 0 0" rpy="0 {_g(math.pi / 2)} 0"/>',
              '    <parent link="link_6"/>',
              '    <child link="tool0"/>',
              "  </joint>",
              "</robot>", ""]
    return "\n".join(parts)


def main() -> None:
    OUT.write_text(urdf())
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
