"""Arms given as IK-Geo writes them (axes ``H`` (6, 3), offsets ``P`` (7, 3), product of exponentials
with every link frame aligned with the base at q = 0), written out as URDF for Pinocchio, and
random arms of each subproblem family."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kr16kin import Robot


def hp_urdf(H: np.ndarray, P: np.ndarray, name: str = "hp_arm", limit: float = np.pi) -> str:
    """URDF text of the arm ``(H, P)``: joint ``i`` at offset ``P[i]`` from joint ``i - 1`` (the base
    for ``i = 0``), axis ``H[i]``, limits ``+-limit``; ``tool0`` at ``P[6]`` from joint 6."""
    f = lambda v: " ".join(repr(float(x)) for x in v)  # noqa: E731
    link = ('  <link name="{}">\n    <inertial>\n      <mass value="1"/>\n      <inertia ixx="0.01" ixy="0" '
            'ixz="0" iyy="0.01" iyz="0" izz="0.01"/>\n    </inertial>\n  </link>\n')
    text = f'<?xml version="1.0"?>\n<robot name="{name}">\n' + link.format("base_link")
    parent = "base_link"
    for i in range(6):
        child = f"link_{i + 1}"
        text += link.format(child)
        text += (f'  <joint name="joint_{i + 1}" type="revolute">\n    <parent link="{parent}"/>\n'
                 f'    <child link="{child}"/>\n    <origin xyz="{f(P[i])}" rpy="0 0 0"/>\n'
                 f'    <axis xyz="{f(H[i])}"/>\n    <limit lower="{-limit!r}" upper="{limit!r}" effort="100" '
                 'velocity="3"/>\n  </joint>\n')
        parent = child
    text += ('  <link name="tool0"/>\n  <joint name="flange" type="fixed">\n'
             f'    <parent link="{parent}"/>\n    <child link="tool0"/>\n    <origin xyz="{f(P[6])}" rpy="0 0 0"/>\n'
             '  </joint>\n')
    return text + "</robot>\n"


def hp_robot(H: np.ndarray, P: np.ndarray, directory: Path, name: str = "hp_arm", limit: float = np.pi) -> Robot:
    """The :class:`Robot` of ``(H, P)`` (:func:`hp_urdf`), written into ``directory``."""
    path = Path(directory) / f"{name}.urdf"
    path.write_text(hp_urdf(H, P, name, limit))
    return Robot.from_urdf(path, base="base_link", tip="tool0")


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_hp(kind: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random arm of family ``kind``: ``"spherical"`` (axes 4-6 meet, the rest general),
    ``"spherical_2_parallel"`` (and axes 2, 3 parallel), ``"spherical_2_intersecting"`` (and
    axes 1, 2 meet), ``"spherical_12_parallel"`` (and axes 1, 2 parallel), ``"spherical_23_intersecting"`` (and axes 2, 3
    meet), ``"general"`` (nothing special); ``"reversed"``,
    ``"reversed_2_parallel"``, ``"reversed_2_intersecting"``, ``"reversed_56_parallel"``, ``"reversed_45_intersecting"``: the same with
    the chain reversed (axes 1-3 meet; axes 4, 5 parallel; axes 5, 6 meet; axes 5, 6 parallel; axes 4, 5 meet); ``"parallel3"`` (axes 2-4 parallel), ``"parallel3_reversed"`` (axes 3-5);
    ``"parallel123"`` (axes 1-3 parallel, axes 5, 6 meet), ``"parallel123_reversed"`` (axes 4-6 parallel,
    axes 1, 2 meet)."""
    H = _unit(rng.normal(size=(6, 3)))
    P = rng.uniform(-0.5, 0.5, (7, 3))
    if kind == "parallel3":
        H[2] = H[3] = H[1]
        return H, P
    if kind == "parallel3_reversed":
        H[3] = H[4] = H[2]
        return H, P
    if kind == "parallel123":  # axes 2, 3 along +-axis 1; axis 6 through a point of axis 5
        H[1:3] = H[0] * rng.choice([-1.0, 1.0], 2)[:, None]
        P[5] = rng.uniform(-0.5, 0.5) * H[4]
        return H, P
    if kind == "parallel123_reversed":  # axes 5, 6 along +-axis 4; axis 2 through a point of axis 1
        H[4:6] = H[3] * rng.choice([-1.0, 1.0], 2)[:, None]
        P[1] = rng.uniform(-0.5, 0.5) * H[0]
        return H, P
    if kind.startswith("reversed"):
        P[1] = P[2] = 0.0
        if kind == "reversed_2_parallel":
            H[4] = H[3]
        if kind == "reversed_2_intersecting":
            P[5] = 0.0
        if kind == "reversed_56_parallel":
            H[5] = H[4]
        if kind == "reversed_45_intersecting":
            P[4] = 0.0
        return H, P
    if kind != "general":
        P[4] = P[5] = 0.0
    if kind == "spherical_2_parallel":
        H[2] = H[1]
    if kind == "spherical_2_intersecting":
        P[1] = 0.0
    if kind == "spherical_12_parallel":
        H[1] = H[0]
    if kind == "spherical_23_intersecting":
        P[2] = 0.0
    return H, P
