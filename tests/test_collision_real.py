"""Collision verdicts on the KR 16-2's real shape, against coal called directly on the meshes.

The reference in this file loads the ROS-Industrial collision STLs with ``coal.MeshLoader``,
takes their convex hulls (``buildConvexHull``), places them with Pinocchio's forward
kinematics of the link frames (a model built here from the URDF text, not through kr16kin)
and asks ``coal.collide`` / ``coal.distance`` pair by pair. kr16kin's answers must miss no
contact, and may only raise false alarms within the clearance.

Two robots: the bundled URDF, and a user's URDF written here from ``kr16_2_macro.xacro``
(ROS layout, ``package://kuka_kr16_support/meshes/kr16_2/collision/...``) loaded with
``package_dirs``.
"""

from __future__ import annotations

import math
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from kr16kin import Robot
from kr16kin.cell.scene import Box, Scene, Sphere

ROOT = Path(__file__).resolve().parent.parent
MESHES = ROOT / "urdf" / "meshes"
LINKS = ["base_link", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6"]


def _hulls() -> dict[str, object]:
    out = {}
    for name in LINKS:
        bvh = coal.MeshLoader().load(str(MESHES / "collision" / f"{name}.stl"), np.ones(3))
        bvh.buildConvexHull(True, "Qt")
        out[name] = bvh.convex
    return out


HULLS = _hulls()
VERTS = {n: np.array(h.points()) for n, h in HULLS.items()}


def _xacro_urdf() -> str:
    """The xacro macro expanded by hand: ${prefix} empty, ${radians(x)} evaluated."""
    text = (MESHES / "kr16_2_macro.xacro").read_text()
    body = text[text.index(">", text.index("<xacro:macro")) + 1:text.index("</xacro:macro>")]
    body = body.replace("${prefix}", "")
    body = re.sub(r"\$\{radians\(([-0-9.]+)\)\}", lambda m: repr(math.radians(float(m.group(1)))), body)
    return f'<?xml version="1.0"?>\n<robot name="kuka_kr16_2">{body}</robot>\n'


@pytest.fixture(scope="module")
def user_robot(tmp_path_factory) -> Robot:
    """A ROS workspace: src/kuka_kr16_support/{meshes/kr16_2/collision, package.xml}, the URDF elsewhere."""
    tmp = tmp_path_factory.mktemp("ws")
    pkg = tmp / "src" / "kuka_kr16_support"
    (pkg / "meshes" / "kr16_2").mkdir(parents=True)
    shutil.copytree(MESHES / "collision", pkg / "meshes" / "kr16_2" / "collision")
    shutil.copytree(MESHES / "visual", pkg / "meshes" / "kr16_2" / "visual")
    shutil.copy(MESHES / "package.xml", pkg / "package.xml")
    urdf = tmp / "robot" / "kr16_2.urdf"
    urdf.parent.mkdir()
    urdf.write_text(_xacro_urdf())
    shutil.copy(ROOT / "urdf" / "kr16_2.srdf", urdf.with_suffix(".srdf"))  # the same self-collision matrix
    return Robot.from_urdf(urdf, base="base", tip="tool0", package_dirs=[str(tmp / "src")])


@pytest.fixture(scope="module")
def bundled() -> Robot:
    return Robot.kr16()


class Reference:
    """Pinocchio FK of the link frames (a model of its own) and coal on the STL hulls."""

    def __init__(self, robot: Robot) -> None:
        self.model = pin.buildModelFromXML(robot.urdf_text)
        self.data = self.model.createData()
        self.frames = {n: self.model.getFrameId(n) for n in LINKS}
        root = ET.parse(ROOT / "urdf" / "kr16_2.srdf").getroot()
        off = {frozenset((e.get("link1"), e.get("link2"))) for e in root.iter("disable_collisions")}
        self.self_pairs = [(a, b) for i, a in enumerate(LINKS) for b in LINKS[i + 1:] if frozenset((a, b)) not in off]

    def placements(self, q: np.ndarray) -> dict[str, coal.Transform3s]:
        pin.framesForwardKinematics(self.model, self.data, q)
        return {n: coal.Transform3s(self.data.oMf[f].rotation, self.data.oMf[f].translation)
                for n, f in self.frames.items()}

    @staticmethod
    def collide(g1, t1, g2, t2, margin: float = 0.0) -> bool:
        req = coal.CollisionRequest()
        req.security_margin = margin
        return bool(coal.collide(g1, t1, g2, t2, req, coal.CollisionResult()))

    @staticmethod
    def dist(g1, t1, g2, t2) -> float:
        return float(coal.distance(g1, t1, g2, t2, coal.DistanceRequest(), coal.DistanceResult()))


def _obstacles(rng, tf: dict[str, coal.Transform3s], k: int) -> list:
    """``k`` spheres and rotated boxes placed near random links' hull vertices (base_link included)."""
    out = []
    for i in range(k):
        link = LINKS[rng.integers(len(LINKS))]
        T = tf[link]
        v = T.getRotation() @ VERTS[link][rng.integers(len(VERTS[link]))] + T.getTranslation()
        out_dir = v - (T.getRotation() @ VERTS[link].mean(axis=0) + T.getTranslation())
        u = out_dir / np.linalg.norm(out_dir) + 0.7 * rng.normal(size=3)
        u /= np.linalg.norm(u)
        if i % 2 == 0:
            r = rng.uniform(0.005, 0.08)
            out.append(Sphere(r, _pose(np.eye(3), v + u * (r + rng.uniform(-0.04, 0.04))), f"o{i}"))
        else:
            h = rng.uniform(0.005, 0.08, 3)
            R = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
            out.append(Box(2 * h, _pose(R, v + u * (h.max() * rng.uniform(0.5, 1.6))), f"o{i}"))
    return out


def _pose(R, p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _ref_geometry(o):
    if isinstance(o, Sphere):
        return coal.Sphere(o.radius)
    return coal.Box(*o.size)


def _below_base(o) -> bool:
    """The documented support rule: an obstacle wholly at or below z = 0 is not checked against base_link."""
    if isinstance(o, Sphere):
        return o.pose[2, 3] + o.radius <= 0
    return o.pose[2, 3] + np.abs(o.pose[2, :3]) @ (np.asarray(o.size) / 2) <= 0


@pytest.mark.parametrize("which", ["bundled", "user_urdf"])
def test_obstacles_near_the_real_links_zero_missed(which, request):
    """500 configurations x 20 obstacles (spheres, rotated boxes) near the hulls: kr16kin's
    scene pairs equal coal's on the STL hulls (zero missed contacts, zero false alarms)."""
    robot = request.getfixturevalue("bundled" if which == "bundled" else "user_robot")
    ref = Reference(robot)
    rng = np.random.default_rng(26)
    n_cases = n_contacts = 0
    for _ in range(500):
        q = rng.uniform(robot.lower, robot.upper)
        tf = ref.placements(q)
        obs = _obstacles(rng, tf, 20)
        want = set()
        for o in obs:
            g, t = _ref_geometry(o), coal.Transform3s(o.pose[:3, :3], o.pose[:3, 3])
            for link in LINKS:
                if link == "base_link" and _below_base(o):
                    continue
                if ref.collide(HULLS[link], tf[link], g, t):
                    want.add((link, o.name))
        got = {p for p in robot.collisions(q, Scene(obs)) if p[1].startswith("o")}
        assert got == want, (q, want - got, got - want)
        n_cases += len(obs)
        n_contacts += len({p[1] for p in want})
    assert n_cases == 10_000
    assert 2000 < n_contacts < 8000  # the cases are near contact, both ways


@pytest.mark.parametrize("which", ["bundled", "user_urdf"])
def test_self_collision_against_coal_on_the_hulls(which, request):
    """20 000 random configurations and 6000 next to a joint limit, batched: the verdict equals
    coal's over the SRDF's enabled pairs of STL hulls."""
    robot = request.getfixturevalue("bundled" if which == "bundled" else "user_robot")
    ref = Reference(robot)
    rng = np.random.default_rng(27)
    lo, hi = robot.lower, robot.upper
    Q = [rng.uniform(lo, hi, (20_000, 6))]
    for j in range(6):
        for end, sgn in ((lo[j], 1), (hi[j], -1)):
            B = rng.uniform(lo, hi, (500, 6))
            B[:, j] = end + sgn * rng.uniform(0, 1e-3, 500)
            Q.append(B)
    Q = np.concatenate(Q)
    want = np.zeros(len(Q), dtype=bool)
    for i, q in enumerate(Q):
        tf = ref.placements(q)
        want[i] = any(ref.collide(HULLS[a], tf[a], HULLS[b], tf[b]) for a, b in ref.self_pairs)
    got = robot.in_collision(Q)
    assert np.array_equal(got, want), (np.flatnonzero(got & ~want)[:5], np.flatnonzero(want & ~got)[:5])
    assert want.sum() > 100
    for i in np.flatnonzero(want)[:50]:  # and the pairs named
        tf = ref.placements(Q[i])
        pairs = {(a, b) for a, b in ref.self_pairs if ref.collide(HULLS[a], tf[a], HULLS[b], tf[b])}
        assert set(robot.collisions(Q[i])) == pairs


def test_clearance_no_miss_and_false_alarms_only_within_it(bundled):
    """clearance = 10 mm: every obstacle pair closer than 10 mm (coal.distance on the hulls) is
    reported, and every reported pair is closer than 10 mm (+1 um)."""
    ref = Reference(bundled)
    rng = np.random.default_rng(28)
    c = 0.01
    n_alarm = 0
    for _ in range(300):
        q = rng.uniform(bundled.lower, bundled.upper)
        tf = ref.placements(q)
        obs = _obstacles(rng, tf, 10)
        got = {p for p in bundled.collisions(q, Scene(obs), clearance=c) if p[1].startswith("o")}
        for o in obs:
            g, t = _ref_geometry(o), coal.Transform3s(o.pose[:3, :3], o.pose[:3, 3])
            for link in LINKS:
                if link == "base_link" and _below_base(o):
                    continue
                d = ref.dist(HULLS[link], tf[link], g, t)
                if (link, o.name) in got:
                    assert d < c + 1e-6, (link, o.name, d)
                    n_alarm += d > 0
                else:
                    assert d >= c - 1e-6, (link, o.name, d)
    assert n_alarm > 100  # pairs free at clearance 0 but within 10 mm were reported


def test_distance_is_coal_minimum_and_agrees_with_the_verdict(bundled):
    """robot.distance equals the minimum of coal.distance over the checked pairs (signed), never
    more; distance <= 0 exactly when in_collision says so."""
    ref = Reference(bundled)
    rng = np.random.default_rng(29)
    for _ in range(200):
        q = rng.uniform(bundled.lower, bundled.upper)
        tf = ref.placements(q)
        obs = _obstacles(rng, tf, 4)
        s = Scene(obs)
        dmin = np.inf
        for o in obs:
            g, t = _ref_geometry(o), coal.Transform3s(o.pose[:3, :3], o.pose[:3, 3])
            for link in LINKS:
                if not (link == "base_link" and _below_base(o)):
                    dmin = min(dmin, ref.dist(HULLS[link], tf[link], g, t))
        for a, b in ref.self_pairs:
            dmin = min(dmin, ref.dist(HULLS[a], tf[a], HULLS[b], tf[b]))
        d = bundled.distance(q, s)
        assert d.distance <= dmin + 1e-6 and d.distance >= dmin - 1e-4, (d, dmin)
        assert (d.distance <= 0) == bool(bundled.in_collision(q, s)), (d, q)


def test_obstacle_inside_the_base_is_reported_and_a_floor_is_not(bundled):
    pillar = Box((0.05, 0.05, 0.1), _pose(np.eye(3), [0.0, 0.0, 0.2]), "pillar")  # inside the base's hull
    floor = Box((4, 4, 0.1), _pose(np.eye(3), [0, 0, -0.05]), "floor")  # top at z = 0, under the base
    s = Scene([pillar, floor])
    q = np.radians([0, -90, 90, 0, 0, 0])
    assert bundled.collisions(q, s) == [("base_link", "pillar")]
    assert ref_touch_floor_free(bundled, q, floor)
    poke = Box((0.1, 0.1, 0.1), _pose(np.eye(3), [0.0, 0.0, 0.0]), "poke")  # reaches 50 mm into the base
    assert ("base_link", "poke") in bundled.collisions(q, Scene([poke]))


def ref_touch_floor_free(robot, q, floor) -> bool:
    return robot.collisions(q, Scene([floor])) == []


def test_exact_mesh_option_misses_an_obstacle_wholly_inside(tmp_path):
    """collision_meshes='exact' checks the triangle surface: a small sphere wholly inside link_2's
    hull touches no triangle (the documented difference); the default hull reports it."""
    hull = Robot.kr16()
    exact = Robot.from_urdf(Path(str(hull.urdf_path)), base="base", tip="tool0", collision_meshes="exact")
    ref = Reference(hull)
    q = np.zeros(6)
    tf = ref.placements(q)
    centre = tf["link_2"].getRotation() @ VERTS["link_2"].mean(axis=0) + tf["link_2"].getTranslation()
    s = Scene([Sphere(0.01, _pose(np.eye(3), centre), "inside")])
    assert ("link_2", "inside") in hull.collisions(q, s)
    assert ("link_2", "inside") not in exact.collisions(q, s)


def test_a_cell_of_10000_obstacles_answers_and_agrees_with_coal(bundled):
    """10 000 spheres around the arm: in_collision (single and batch) answers through the broad
    phase and equals coal's verdict over every link hull x sphere (base_link included)."""
    import time

    ref = Reference(bundled)
    rng = np.random.default_rng(30)
    C = rng.uniform([-10.0, -10.0, 0.0], [10.0, 10.0, 5.0], (10_000, 3))
    R = rng.uniform(0.005, 0.03, 10_000)
    s = Scene([Sphere(r, _pose(np.eye(3), c), f"s{i}") for i, (c, r) in enumerate(zip(C, R))])
    Q = rng.uniform(bundled.lower, bundled.upper, (8, 6))
    t = time.perf_counter()
    batch = bundled.in_collision(Q, s)
    single = [bundled.in_collision(q, s) for q in Q]
    assert time.perf_counter() - t < 120
    self_hit = bundled.in_collision(Q)
    for q, b, one, sh in zip(Q, batch, single, self_hit):
        tf = ref.placements(q)
        want = sh or any(ref.collide(HULLS[link], tf[link], coal.Sphere(r), coal.Transform3s(np.eye(3), c))
                         for link in LINKS for c, r in zip(C, R)
                         if np.linalg.norm(c - tf[link].getTranslation()) < 1.0 + r)  # every hull lies within 0.79 m of its frame
        assert b == one == want
    assert batch.any() and not batch.all()
