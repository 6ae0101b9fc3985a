"""Test arms other than the bundled KR 16-2: URDFs generated from published OPW parameter
sets, example-robot-data's Universal Robots, and chains of the wrong length.

OPW parameter sets (a1, a2, b, c1, c2, c3, c4, joint offsets, sign corrections) are those
published with the ``opw_kinematics`` library (``opw_parameters_examples.h``: ABB IRB 2400/10,
KUKA KR 6 R700 sixx, Staubli TX40; the TX40 is the one with a lateral offset ``b != 0`` and
``a1 = a2 = 0``). The TX40's joint offsets are marked there as a guess (``-pi/2`` on A3);
here they are zero, Staubli's zero being the arm straight up (the OPW zero): with the guess,
the data sheet's A3 range would fold the forearm (``c2 = c3``) back onto the A2 axis. :func:`opw_urdf` turns one into a URDF
by the paper's chain (Brandstötter et al. 2014), through the library's :func:`kr16kin.dh.opw_urdf`::

    Rz(t1) . Tr(a1, b, c1) . Ry(t2) . Tr(0, 0, c2) . Ry(t3) . Tr(a2, 0, c3) . Rz(t4) . Ry(t5) . Rz(t6) . Tr(0, 0, c4)

with ``t = sign_corrections * q - offsets`` (``q`` the URDF's joint values): each joint's
origin carries its ``-offset`` rotation and its axis the sign correction. :func:`opw_forward`
is that formula in numpy, to check the generated file against.

Joint limits are the manufacturers' published axis ranges (data sheets, rounded to the
degree), in the URDF's convention; they only bound the random configurations of the tests.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path
from typing import Any

import numpy as np

from kr16kin import Robot

D = np.pi / 180

#: Published OPW parameter sets (opw_kinematics) and axis ranges [deg] from the data sheets.
OPW_ARMS: dict[str, dict[str, Any]] = {
    "irb2400": dict(
        a1=0.100, a2=-0.135, b=0.000, c1=0.615, c2=0.705, c3=0.755, c4=0.085,
        offsets=(0.0, 0.0, -np.pi / 2, 0.0, 0.0, 0.0), signs=(1, 1, 1, 1, 1, 1),
        limits_deg=((-180, 180), (-100, 110), (-60, 65), (-200, 200), (-120, 120), (-400, 400)),
    ),
    "kr6_r700": dict(
        a1=0.025, a2=-0.035, b=0.000, c1=0.400, c2=0.315, c3=0.365, c4=0.080,
        offsets=(0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0), signs=(-1, 1, 1, -1, 1, -1),
        limits_deg=((-170, 170), (-190, 45), (-120, 156), (-185, 185), (-120, 120), (-350, 350)),
    ),
    "tx40": dict(
        a1=0.000, a2=0.000, b=0.035, c1=0.320, c2=0.225, c3=0.225, c4=0.065,
        offsets=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), signs=(1, 1, 1, 1, 1, 1),
        limits_deg=((-180, 180), (-125, 125), (-138, 138), (-270, 270), (-120, 133), (-270, 270)),
    ),
}

#: example-robot-data files of the Universal Robots (6.0.0 installs data only).
UR_FILES = {"ur3": "ur3_robot.urdf", "ur5": "ur5_robot.urdf", "ur10": "ur10_robot.urdf"}

#: Published UR DH tables (Universal Robots): d1, a2, a3, d4, d5, d6 [m] (a2, a3 listed negative).
UR_DH = {
    "ur3": (0.1519, -0.24365, -0.21325, 0.11235, 0.08535, 0.0819),
    "ur5": (0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823),
    "ur10": (0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922),
}

#: Every arm of the cross-arm tests and the closed-form family it must be detected as.
FAMILY = {"kr16": "opw", "irb2400": "opw", "kr6_r700": "opw", "tx40": "opw", "ur3": "ur", "ur5": "ur", "ur10": "ur"}
ARMS = list(FAMILY)


def erd_file(name: str) -> Path:
    """A file of the installed example-robot-data, found through the distribution's file list.

    Raises:
        FileNotFoundError: no such file in the distribution.
    """
    dist = importlib.metadata.distribution("example-robot-data")
    for f in dist.files or ():
        if f.name == name:
            return Path(dist.locate_file(f))
    raise FileNotFoundError(f"example-robot-data has no file {name!r}")


def _rpy(T: np.ndarray) -> tuple[float, float, float]:
    from scipy.spatial.transform import Rotation

    return tuple(Rotation.from_matrix(T).as_euler("xyz"))  # URDF rpy: R = Rz(y) Ry(p) Rx(r)


def _joint(name: str, parent: str, child: str, xyz: Any, rpy: Any, axis: Any, lim: tuple[float, float] | None) -> str:
    f = lambda v: " ".join(repr(float(x)) for x in v)  # noqa: E731
    kind = "revolute" if lim is not None else "fixed"
    out = (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
           f'    <origin xyz="{f(xyz)}" rpy="{f(rpy)}"/>\n')
    if lim is not None:
        out += (f'    <axis xyz="{f(axis)}"/>\n'
                f'    <limit lower="{lim[0]!r}" upper="{lim[1]!r}" effort="100" velocity="3"/>\n')
    return out + "  </joint>\n"


def _link(name: str, mass: float | None = 1.0) -> str:
    if mass is None:
        return f'  <link name="{name}"/>\n'
    return (f'  <link name="{name}">\n    <inertial>\n      <mass value="{mass}"/>\n'
            '      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>\n'
            '    </inertial>\n  </link>\n')


def opw_urdf(name: str, mount: tuple[Any, Any] | None = None) -> str:
    """URDF text of the OPW arm ``name`` of :data:`OPW_ARMS` (:func:`kr16kin.dh.opw_urdf`, the
    library's builder: ``base_link``, ``link_1..6``, ``tool0``, the paper's end frame); with
    ``mount = (xyz, rpy)`` a root ``world`` link holding ``base_link`` at that placement."""
    from kr16kin.dh import opw_urdf as build

    p = OPW_ARMS[name]
    lim = np.array(p["limits_deg"], float) * D
    text = build(*(p[k] for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")), offsets=p["offsets"], signs=p["signs"],
                 lower=lim[:, 0], upper=lim[:, 1], name=name)
    if mount is not None:
        head, rest = text.split("  <link name=\"base_link\">", 1)
        text = (head + _link("world", None) + _joint("world_mount", "world", "base_link", mount[0], mount[1], None, None)
                + "  <link name=\"base_link\">" + rest)
    return text


def opw_forward(name: str, q: np.ndarray) -> np.ndarray:
    """The published OPW forward kinematics of arm ``name`` at URDF joint values ``q`` (``(N, 6)``)."""
    p = OPW_ARMS[name]
    t = np.atleast_2d(q) * np.asarray(p["signs"], float) - np.asarray(p["offsets"])
    k, psi3 = np.hypot(p["a2"], p["c3"]), np.arctan2(p["a2"], p["c3"])
    cx1 = p["c2"] * np.sin(t[:, 1]) + k * np.sin(t[:, 1] + t[:, 2] + psi3) + p["a1"]
    cz1 = p["c2"] * np.cos(t[:, 1]) + k * np.cos(t[:, 1] + t[:, 2] + psi3)
    c1, s1 = np.cos(t[:, 0]), np.sin(t[:, 0])
    C = np.stack([cx1 * c1 - p["b"] * s1, cx1 * s1 + p["b"] * c1, cz1 + p["c1"]], axis=1)
    R = _rz(t[:, 0]) @ _ry(t[:, 1] + t[:, 2]) @ _rz(t[:, 3]) @ _ry(t[:, 4]) @ _rz(t[:, 5])
    T = np.zeros((len(t), 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = C + p["c4"] * R[:, :, 2]
    T[:, 3, 3] = 1.0
    return T


def _rz(t: np.ndarray) -> np.ndarray:
    c, s, z, o = np.cos(t), np.sin(t), np.zeros_like(t), np.ones_like(t)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _ry(t: np.ndarray) -> np.ndarray:
    c, s, z, o = np.cos(t), np.sin(t), np.zeros_like(t), np.ones_like(t)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def chain_urdf(n: int, name: str = "chain") -> str:
    """A serial chain of ``n`` revolute joints (alternating axes) ending in ``tool0``."""
    text = f'<?xml version="1.0"?>\n<robot name="{name}{n}">\n' + _link("base_link")
    parent = "base_link"
    for i in range(n):
        ax = (0, 0, 1) if i % 2 == 0 else (0, 1, 0)
        text += _link(f"link_{i + 1}")
        text += _joint(f"joint_{i + 1}", parent, f"link_{i + 1}", (0, 0, 0.2), (0, 0, 0), ax, (-2.0, 2.0))
        parent = f"link_{i + 1}"
    text += _link("tool0", None) + _joint("flange", parent, "tool0", (0, 0, 0.1), (0, 0, 0), None, None)
    return text + "</robot>\n"


def arm_urdf(name: str, directory: Path) -> Path:
    """Path of arm ``name``'s URDF: the bundled KR 16-2, a generated OPW arm written into
    ``directory``, or an example-robot-data file."""
    if name == "kr16":
        from kr16kin.robot import bundled_urdf

        return Path(str(bundled_urdf()))
    if name in OPW_ARMS:
        path = Path(directory) / f"{name}.urdf"
        if not path.exists():
            path.write_text(opw_urdf(name))
        return path
    return erd_file(UR_FILES[name])


def load_arm(name: str, directory: Path) -> Robot:
    """The :class:`Robot` of arm ``name`` (see :func:`arm_urdf`)."""
    if name == "kr16":
        return Robot.kr16()
    return Robot.from_urdf(arm_urdf(name, directory))
