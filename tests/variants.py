"""URDF variants of one arm, written the ways other people write them.

An arm is its :class:`Geometry`: the six joint axis lines (a point and a direction each, the
direction giving the positive sense), the joint frames at ``q = 0``, the tip frame at ``q = 0``
and the limits, all in the canonical base frame. :func:`urdf` writes a URDF of it for a
chosen set of joint frames: any frame whose origin lies on joint ``i``'s axis line serves
as the child link of joint ``i`` (the URDF joint's ``origin`` is the previous frame to that
one, its ``axis`` the direction in it), and the arm's kinematics do not change. The
variants (:func:`variants`):

* ``canonical``: the canonical joint frames, written by this module (the baseline);
* ``ros_industrial``: each joint origin moved along its own axis to where the next joint
  hangs off it, joint 6 at the flange (the ROS-Industrial ``ur_description`` layout, in which
  the UR wrist point and joint 6's origin differ by ``d6``);
* ``shifted``: each joint origin moved along its own axis by a seeded random distance;
* ``dh``: the frames at the (modified) DH points: origin on axis ``i`` where the common normal
  to axis ``i + 1`` meets it, z along the axis, x along the common normal;
* ``split``: the chain split across extra fixed joints (one between every two joints, one
  before joint 1, two after joint 6), each at a seeded random placement;
* ``rotated_base``: the base link turned and moved (A1 no longer along its z), targets mapped
  by :attr:`Variant.T_canonical_variant`;
* ``rounded``: the ``dh`` file with every number rounded to 4 decimals (pi/2 -> 1.5708): a
  slightly different arm (:attr:`Variant.exact` False);
* ``mimic``: a parallelogram-style chain, A3 written in absolute form: a joint on the A3 line
  mimicking joint 2 with multiplier -1 (so the URDF's A3 value is ``q3 + q2``); the solutions
  map by :attr:`Variant.to_canonical`.

The canonical arms (:data:`ARMS`): the bundled KR 16-2, a UR5 built from Universal Robots'
published DH table (joint ``i`` at DH frame ``i - 1``, the layout of the DH parameters), and
the Staubli TX40 (an OPW arm with ``b != 0``, :mod:`arms`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np
from arms import OPW_ARMS, opw_urdf

from kr16kin import Robot

#: UR5 standard DH table (Universal Robots): d, a, alpha per joint [m, rad].
UR5_DH = {"d": (0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823), "a": (0.0, -0.425, -0.39225, 0.0, 0.0, 0.0),
          "alpha": (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)}
#: The canonical arms of the variant tests.
ARMS = ("kr16", "ur5", "tx40")


@dataclass(frozen=True)
class Geometry:
    """An arm at ``q = 0`` in its canonical base frame.

    Attributes:
        frames: ``(6, 4, 4)`` the child link frame of each joint (origin on the joint's axis).
        axes_local: ``(6, 3)`` unit joint axes in those frames (the URDF's ``axis``).
        tip: ``(4, 4)`` the tip frame.
        limits: ``(6, 2)`` [rad].
        name: the arm's name.
    """

    frames: np.ndarray
    axes_local: np.ndarray
    tip: np.ndarray
    limits: np.ndarray
    name: str

    @property
    def points(self) -> np.ndarray:
        return self.frames[:, :3, 3]

    @property
    def axes(self) -> np.ndarray:
        return np.einsum("nij,nj->ni", self.frames[:, :3, :3], self.axes_local)


@dataclass(frozen=True)
class Variant:
    """One URDF of an arm, and how its poses and joint values map onto the canonical arm's.

    Attributes:
        name: the variant's name (module docstring).
        text: the URDF.
        base, tip: links to load it with.
        T_canonical_variant: ``(4, 4)`` the variant's base frame in the canonical base frame:
            a canonical TCP target ``T`` is ``inv(T_canonical_variant) @ T`` for the variant.
        exact: the same kinematics as the canonical arm (False: rounded constants).
        to_canonical: joint values of the variant -> the canonical arm's (``(N, 6)``).
        mimic: the URDF has mimic joints.
    """

    name: str
    text: str
    base: str = "base_link"
    tip: str = "tool0"
    T_canonical_variant: np.ndarray = field(default_factory=lambda: np.eye(4))
    exact: bool = True
    to_canonical: Callable[[np.ndarray], np.ndarray] = field(default=lambda q: q)
    mimic: bool = False

    def load(self, directory: Path) -> Robot:
        path = Path(directory) / f"{self.name}.urdf"
        path.write_text(self.text)
        return Robot.from_urdf(path, base=self.base, tip=self.tip)


# ----------------------------------------------------------------------------- geometry


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def geometry_of(robot: Robot) -> Geometry:
    """The :class:`Geometry` of a loaded robot (its joint frames at q = 0 through Pinocchio)."""
    import pinocchio as pin

    d = robot.model.createData()
    pin.forwardKinematics(robot.model, d, np.zeros(robot.model.nq))
    Tb = robot.T_base_world
    frames = np.array([Tb @ d.oMi[i].homogeneous for i in robot.joint_ids])
    axes = np.asarray(robot.joint_axes)
    tip = robot.fk(np.zeros(6)) @ np.linalg.inv(robot.tool)
    return Geometry(frames, axes, tip, np.column_stack([robot.lower, robot.upper]), robot.name)


def ur5_geometry() -> Geometry:
    """The UR5 from its published standard DH table: joint ``i`` rotates about z of DH frame
    ``i - 1``, whose pose at q = 0 is its child link frame; the tip is DH frame 6 (the flange)."""
    F = [np.eye(4)]
    for d, a, al in zip(UR5_DH["d"], UR5_DH["a"], UR5_DH["alpha"]):
        step = _pose(np.eye(3), np.array([a, 0.0, d])) @ _pose(_rot(np.array([1.0, 0, 0]), al), np.zeros(3))
        F.append(F[-1] @ step)
    lim = np.tile([-2 * np.pi, 2 * np.pi], (6, 1))
    lim[2] = (-np.pi, np.pi)
    return Geometry(np.array(F[:6]), np.tile([0.0, 0.0, 1.0], (6, 1)), F[6], lim, "ur5_dh")


def canonical(name: str, directory: Path) -> tuple[Robot, Geometry]:
    """The canonical robot of arm ``name`` (:data:`ARMS`) and its geometry."""
    if name == "kr16":
        robot = Robot.kr16()
    elif name == "ur5":
        path = Path(directory) / "ur5_dh.urdf"
        path.write_text(urdf(ur5_geometry(), ur5_geometry().frames))
        robot = Robot.from_urdf(path, base="base_link", tip="tool0")
    else:
        path = Path(directory) / f"{name}.urdf"
        path.write_text(opw_urdf(name))
        robot = Robot.from_urdf(path)
    return robot, geometry_of(robot)


# ----------------------------------------------------------------------------- writing URDF


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (roll 0 at pitch = +-pi/2)."""
    c = float(np.hypot(R[0, 0], R[1, 0]))
    pitch = float(np.arctan2(-R[2, 0], c))
    if c > 1e-12:
        return float(np.arctan2(R[2, 1], R[2, 2])), pitch, float(np.arctan2(R[1, 0], R[0, 0]))
    return 0.0, pitch, float(np.arctan2(-R[0, 1], R[1, 1]))


def _num(x: float, digits: int | None) -> str:
    return repr(float(x)) if digits is None else f"{round(float(x), digits):.{digits}f}".rstrip("0").rstrip(".")


def _origin(T: np.ndarray, digits: int | None) -> str:
    xyz = " ".join(_num(v, digits) for v in T[:3, 3])
    rpy = " ".join(_num(v, digits) for v in _rpy(T[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def _link(name: str) -> str:
    return (f'  <link name="{name}">\n    <inertial>\n      <mass value="1.0"/>\n'
            '      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>\n    </inertial>\n  </link>\n')


def urdf(g: Geometry, frames: np.ndarray, *, base: np.ndarray | None = None, digits: int | None = None,
         splits: list[np.ndarray] | None = None, mimic_a3: bool = False) -> str:
    """A URDF of ``g`` whose joint ``i`` child link frame at q = 0 is ``frames[i]`` (origin on axis ``i``).

    Args:
        g: the arm.
        frames: ``(6, 4, 4)`` joint frames in the canonical base frame.
        base: the base link's frame in the canonical base frame (default identity).
        digits: round every number written to this many decimals.
        splits: per joint, an extra fixed placement inserted before it (``(4, 4)`` relative to the
            parent frame); entries 6 and 7 are two fixed joints between joint 6 and the tip.
        mimic_a3: write A3 in absolute form behind a joint mimicking joint 2 (module docstring).
    """
    B = np.eye(4) if base is None else base
    axes_world = g.axes
    text = f'<?xml version="1.0"?>\n<robot name="{g.name}">\n' + _link("base_link")
    parent, parent_T = "base_link", B
    for i in range(6):
        F = frames[i]
        a = F[:3, :3].T @ axes_world[i]
        rel = np.linalg.inv(parent_T) @ F
        if splits is not None:
            S = splits[i]
            text += _link(f"fixed_{i}") + (f'  <joint name="split_{i}" type="fixed">\n    <parent link="{parent}"/>\n'
                                           f'    <child link="fixed_{i}"/>\n    {_origin(S, digits)}\n  </joint>\n')
            parent, rel = f"fixed_{i}", np.linalg.inv(S) @ rel
        if mimic_a3 and i == 2:  # A3 in absolute form: a joint on the A3 line turning by -q2 first
            text += _link("link_3_parallel") + (
                f'  <joint name="joint_3_parallel" type="revolute">\n    <parent link="{parent}"/>\n'
                f'    <child link="link_3_parallel"/>\n    {_origin(rel, digits)}\n'
                f'    <axis xyz="{" ".join(_num(v, digits) for v in a)}"/>\n'
                '    <limit lower="-6.3" upper="6.3" effort="100" velocity="3"/>\n'
                '    <mimic joint="joint_2" multiplier="-1" offset="0"/>\n  </joint>\n')
            parent, rel = "link_3_parallel", np.eye(4)
        lo, hi = g.limits[i]
        if mimic_a3 and i == 2:
            lo, hi = g.limits[2] + g.limits[1]
        text += _link(f"link_{i + 1}") + (
            f'  <joint name="joint_{i + 1}" type="revolute">\n    <parent link="{parent}"/>\n'
            f'    <child link="link_{i + 1}"/>\n    {_origin(rel, digits)}\n'
            f'    <axis xyz="{" ".join(_num(v, digits) for v in a)}"/>\n'
            f'    <limit lower="{float(lo)!r}" upper="{float(hi)!r}" effort="100" velocity="3"/>\n  </joint>\n')
        parent, parent_T = f"link_{i + 1}", F
    rel = np.linalg.inv(parent_T) @ g.tip
    if splits is not None:
        text += _link("flange") + (f'  <joint name="flange_joint" type="fixed">\n    <parent link="{parent}"/>\n'
                                   f'    <child link="flange"/>\n    {_origin(splits[6], digits)}\n  </joint>\n')
        parent, rel = "flange", np.linalg.inv(splits[6]) @ rel
    text += '  <link name="tool0"/>\n' + (f'  <joint name="tool0_joint" type="fixed">\n    <parent link="{parent}"/>\n'
                                          f'    <child link="tool0"/>\n    {_origin(rel, digits)}\n  </joint>\n')
    return text + "</robot>\n"


# ----------------------------------------------------------------------------- the frames of each layout


def _foot(p: np.ndarray, o: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The point of the line ``o + t z`` nearest ``p``."""
    return o + ((p - o) @ z) * z


def _moved(g: Geometry, origins: np.ndarray) -> np.ndarray:
    """The canonical frames with their origins moved to ``origins`` (each on its own axis)."""
    F = g.frames.copy()
    for i in range(6):
        assert np.linalg.norm(np.cross(origins[i] - g.points[i], g.axes[i])) < 1e-9, "not on the axis"
        F[i, :3, 3] = origins[i]
    return F


def ros_industrial_frames(g: Geometry) -> np.ndarray:
    """Each origin at the foot of the next joint's origin on its axis; joint 6 at the flange."""
    P, Z = g.points, g.axes
    nxt = [P[1], P[2], P[3], P[4], P[5], g.tip[:3, 3]]
    return _moved(g, np.array([_foot(nxt[i], P[i], Z[i]) for i in range(6)]))


def shifted_frames(g: Geometry, seed: int = 7) -> np.ndarray:
    t = np.random.default_rng(seed).uniform(-0.3, 0.3, 6)
    return _moved(g, g.points + t[:, None] * g.axes)


def dh_frames(g: Geometry) -> np.ndarray:
    """Modified DH frames: origin on axis i at its common normal with axis i + 1, z the axis, x the normal."""
    P, Z = g.points, g.axes
    F = np.empty((6, 4, 4))
    for i in range(6):
        z = Z[i]
        if i < 5:
            n = np.cross(z, Z[i + 1])
            w = P[i + 1] - P[i]
            if np.linalg.norm(n) < 1e-9:  # parallel: the normal through the next origin
                o = _foot(P[i + 1], P[i], z)
                x = P[i + 1] - o
            else:
                n = n / np.linalg.norm(n)
                # o = P[i] + s z, on the common normal: solve for s
                A = np.column_stack([z, -Z[i + 1], n])
                s, _, _ = np.linalg.solve(A, w)
                o = P[i] + s * z
                x = n
        else:
            o = _foot(g.tip[:3, 3], P[i], z)
            x = g.tip[:3, 0] - (g.tip[:3, 0] @ z) * z
        if np.linalg.norm(x) < 1e-9:  # axes intersect on the origin: any perpendicular
            x = np.cross(z, [1.0, 0, 0]) if abs(z[0]) < 0.9 else np.cross(z, [0, 1.0, 0])
        x = x - (x @ z) * z
        x = x / np.linalg.norm(x)
        F[i] = _pose(np.column_stack([x, np.cross(z, x), z]), o)
    return F


def _random_pose(rng: np.random.Generator, scale: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return _pose(Rotation.random(random_state=rng).as_matrix(), rng.uniform(-scale, scale, 3))


def variants(g: Geometry) -> list[Variant]:
    """Every variant of the arm ``g`` (module docstring)."""
    rng = np.random.default_rng(11)
    M = _pose(_rot(np.array([0.3, -0.5, 0.8]), 2.1), np.array([0.4, -0.3, 1.2]))  # variant base in canonical base
    splits = [_random_pose(rng, 0.2) for _ in range(7)]
    dh = dh_frames(g)

    def from_mimic(q: np.ndarray) -> np.ndarray:
        q = np.array(q, dtype=float, copy=True)
        q[..., 2] -= q[..., 1]
        return q

    out = [
        Variant("canonical", urdf(g, g.frames)),
        Variant("ros_industrial", urdf(g, ros_industrial_frames(g))),
        Variant("shifted", urdf(g, shifted_frames(g))),
        Variant("dh", urdf(g, dh)),
        Variant("split", urdf(g, g.frames, splits=splits)),
        Variant("rotated_base", urdf(g, g.frames, base=M), T_canonical_variant=M),
        Variant("rounded", urdf(g, dh, digits=4), exact=False),
        Variant("mimic", urdf(g, g.frames, mimic_a3=True), to_canonical=from_mimic, mimic=True),
    ]
    return [replace(v, text=v.text.replace(f'name="{g.name}"', f'name="{g.name}_{v.name}"', 1)) for v in out]


__all__ = ["ARMS", "Geometry", "Variant", "canonical", "geometry_of", "urdf", "variants", "OPW_ARMS"]
