"""kr16kin.cell.collision against independent geometry: hand-computed distances from the URDF's numbers,
direct coal queries on a geometry model built here (Pinocchio's own SRDF reader for the pairs)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
from arms import opw_urdf
from conftest import random_q
from test_scene import CUBE_STL

from kr16kin import Robot
from kr16kin.cell.collision import checker, first_collision_along
from kr16kin.errors import CollisionGeometryError, InputError
from kr16kin.poses import pose
from kr16kin.robot import bundled_urdf
from kr16kin.cell.scene import Box, Cylinder, Mesh, Scene, Sphere
from kr16kin.cell.selfcollision import read_srdf, robot_geometry
from kr16kin.study.cell import demo_cell
from kr16kin.study.demo import HOME

URDF = Path(str(bundled_urdf()))
SRDF = URDF.with_suffix(".srdf")


def _stl_vertices(link: str) -> np.ndarray:
    """The vertices of ``link``'s collision STL, read from the binary file with numpy (50-byte records)."""
    raw = (URDF.parent / "meshes" / "collision" / f"{link}.stl").read_bytes()
    n = int.from_bytes(raw[80:84], "little")
    rec = np.frombuffer(raw[84:84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    return rec["v"].reshape(-1, 3).astype(float)


def _hull(link: str):
    bvh = coal.MeshLoader().load(str(URDF.parent / "meshes" / "collision" / f"{link}.stl"), np.ones(3))
    bvh.buildConvexHull(True, "Qt")
    return bvh.convex


#: Link frame origins at q = 0, summed by hand from the joint origins (all rotations identity).
ORIGIN_Q0 = {"link_2": np.array([0.26, 0, 0.675]), "link_6": np.array([0.26 + 0.68 + 0.67, 0, 0.675 - 0.035])}


# ---------------------------------------------------------------- an oracle built here


class Oracle:
    """Pinocchio geometry of the URDF (each STL replaced by its coal hull), pairs: all, minus the
    SRDF's (Pinocchio's reader), plus every object (the fixed base too, unless the obstacle lies
    wholly below z = 0: the documented support rule) against every obstacle placed by hand; each
    pair queried by coal.collide afresh."""

    def __init__(self, robot: Robot, scene: Scene | None = None, margin: float = 0.0) -> None:
        self.m = robot.model
        g = pin.buildGeomFromUrdf(self.m, str(URDF), pin.GeometryType.COLLISION, package_dirs=[str(URDF.parent)])
        for o in g.geometryObjects:
            o.geometry = _hull(self.m.frames[o.parentFrame].name)
        g.addAllCollisionPairs()
        pin.removeCollisionPairsFromXML(self.m, g, SRDF.read_text())
        n = g.ngeoms
        scene = scene or Scene()
        for o in scene:
            T = np.linalg.inv(scene.mount) @ o.pose  # base = world for the bundled URDF
            g.addGeometryObject(pin.GeometryObject(o.name, 0, 0, pin.SE3(T), o.geometry()))
        for i in range(n):
            for k, o in enumerate(scene):
                T = np.linalg.inv(scene.mount) @ o.pose
                top = np.max((T @ np.c_[_corners(o), np.ones(8)].T)[2])
                if g.geometryObjects[i].parentJoint > 0 or top > 0:
                    g.addCollisionPair(pin.CollisionPair(i, n + k))
        self.g, self.margin = g, margin
        self.names = [self.m.frames[o.parentFrame].name if i < n else o.name
                      for i, o in enumerate(g.geometryObjects)]

    def hits(self, q: np.ndarray) -> set[tuple[str, str]]:
        d, gd = self.m.createData(), self.g.createData()
        pin.updateGeometryPlacements(self.m, d, self.g, gd, q)
        out = set()
        for cp in self.g.collisionPairs:
            a, b = cp.first, cp.second
            req = coal.CollisionRequest()
            req.security_margin = self.margin
            if coal.collide(self.g.geometryObjects[a].geometry, gd.oMg[a], self.g.geometryObjects[b].geometry,
                            gd.oMg[b], req, coal.CollisionResult()):
                out.add((self.names[a], self.names[b]))
        return out


def _corners(o) -> np.ndarray:
    """Corners of a box bounding the obstacle in its own frame (enough for the support rule here)."""
    if isinstance(o, Box):
        h = np.asarray(o.size) / 2
    elif isinstance(o, Sphere):
        h = np.full(3, o.radius)
    elif isinstance(o, Cylinder):
        h = np.array([o.radius, o.radius, o.length / 2])
    else:
        V = np.array(o.geometry().points() if o.convex else o.geometry().vertices())
        lo, hi = V.min(0), V.max(0)
        return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h


# ---------------------------------------------------------------- hand-computed distances


def _flange_end_x() -> float:
    """The flange face: the largest x of link_6's STL vertices (its frame's x axis), at q = 0."""
    V = _stl_vertices("link_6")
    face = V[np.isclose(V[:, 0], V[:, 0].max(), atol=1e-6)]
    assert np.hypot(face[:, 1], face[:, 2]).max() > 0.03  # a flat disc of over 30 mm radius ends the link
    return ORIGIN_Q0["link_6"][0] + float(V[:, 0].max())


@pytest.mark.parametrize("d", [0.004, 1e-4, -1e-4, -0.003])
def test_sphere_beyond_the_flange_at_hand_computed_distance(kr16, d):
    """A sphere on the flange axis, its surface d beyond the real flange face (from the STL's bytes)."""
    r = 0.02
    s = Scene([Sphere(r, pose([_flange_end_x() + r + d, 0, ORIGIN_Q0["link_6"][2]]), "ball")])
    c = kr16.distance(np.zeros(6), s)
    assert c.pair == ("link_6", "ball")
    assert abs(c.distance - d) < 1e-6
    assert kr16.in_collision(np.zeros(6), s) is (d < 0)
    assert kr16.collisions(np.zeros(6), s) == ([("link_6", "ball")] if d < 0 else [])
    if d > 0:  # a clearance counts nearer-than-clearance as colliding (single and batch alike)
        from kr16kin.cell.collision import in_collision

        assert in_collision(kr16, np.zeros(6), s, clearance=d + 1e-5) is True
        assert in_collision(kr16, np.zeros(6), s, clearance=d - 1e-5) is False
        assert in_collision(kr16, np.zeros((40, 6)), s, clearance=d + 1e-5).all()
        assert kr16.collisions(np.zeros(6), s, clearance=d + 1e-5) == [("link_6", "ball")]


def test_mount_moves_the_obstacles(kr16):
    """The same sphere in a cell whose frame is the base shifted by (1, 2, 0) and turned 90 deg."""
    mount = pose([1.0, 2.0, 0.0], rpy=[0, 0, np.pi / 2])
    p_base = np.array([_flange_end_x() + 0.02 + 0.002, 0, 0.64])
    p_cell = (mount @ np.append(p_base, 1))[:3]
    c = kr16.distance(np.zeros(6), Scene([Sphere(0.02, pose(p_cell), "ball")], mount))
    assert abs(c.distance - 0.002) < 1e-6


# ---------------------------------------------------------------- self-collision


def test_home_is_free_and_a_folded_arm_collides(kr16):
    assert not kr16.in_collision(HOME)
    assert kr16.distance(HOME).distance > 0.05
    folded = np.radians([0, 0, 154, 0, 90, 0])  # upper arm forward, forearm folded back onto the column
    assert kr16.in_collision(folded)
    hits = kr16.collisions(folded)
    assert ("link_1", "link_4") in hits
    assert set(hits) <= Oracle(kr16).hits(folded) and Oracle(kr16).hits(folded) <= set(hits)


def test_each_joint_sweeps_its_range_from_home_as_the_real_shape_says(kr16):
    """Each joint swept over its range from HOME: the verdicts equal coal's on the hulls. The real
    shape does touch itself at the end of some ranges (the old primitives were sized not to)."""
    o = Oracle(kr16)
    for i in range(6):
        Q = np.tile(HOME, (181, 1))
        Q[:, i] = np.linspace(kr16.lower[i], kr16.upper[i], 181)
        np.testing.assert_array_equal(kr16.in_collision(Q), [bool(o.hits(q)) for q in Q], err_msg=f"A{i + 1}")


def test_srdf_pairs_are_what_pinocchio_reads(kr16):
    """The pairs kr16kin checks are the ones pinocchio.removeCollisionPairsFromXML leaves."""
    o = Oracle(kr16)
    pin_pairs = {frozenset((o.names[cp.first], o.names[cp.second])) for cp in o.g.collisionPairs}
    c = checker(kr16)
    assert {frozenset(p) for p in c.pairs} == pin_pairs
    g = pin.buildGeomFromUrdf(kr16.model, str(URDF), pin.GeometryType.COLLISION, package_dirs=[str(URDF.parent)])
    g.addAllCollisionPairs()
    pin.removeCollisionPairs(kr16.model, g, str(SRDF))  # the file-path reader too
    assert {frozenset((o.names[cp.first], o.names[cp.second])) for cp in g.collisionPairs} == pin_pairs
    adjacent = {frozenset((p.link1, p.link2)) for p in read_srdf(SRDF) if p.reason == "Adjacent"}
    assert adjacent == {frozenset(("base_link", "link_1"))} | {frozenset((f"link_{i}", f"link_{i + 1}"))
                                                              for i in range(1, 6)}


def test_disabled_pairs_reproducible_from_the_seed(kr16):
    from kr16kin.cell.selfcollision import disabled_pairs

    a = disabled_pairs(kr16, samples=1500, seed=7)
    assert a == disabled_pairs(kr16, samples=1500, seed=7)
    assert {p.reason for p in a} <= {"Adjacent", "Never", "Always"}
    with pytest.raises(InputError, match="samples"):
        disabled_pairs(kr16, samples=0)


def test_no_collision_geometry_is_a_clear_error(tmp_path):
    # A description without <collision> elements, as many vendor files are.

    root = ET.fromstring(opw_urdf("kr6_r700"))
    for link in root.iter("link"):
        for c in link.findall("collision"):
            link.remove(c)
    f = tmp_path / "bare.urdf"
    f.write_text(ET.tostring(root, encoding="unicode"))
    r = Robot.from_urdf(f)
    with pytest.raises(CollisionGeometryError, match="no <collision> elements"):
        r.in_collision(np.zeros(6))


def test_use_srdf_refuses_unknown_links(tmp_path):
    from kr16kin.cell.selfcollision import use_srdf

    r = Robot.kr16()
    with pytest.raises(InputError, match="wrist"):
        use_srdf(r, '<robot name="x"><disable_collisions link1="wrist" link2="link_1"/></robot>')
    g = use_srdf(r, SRDF)
    assert g.source == str(SRDF) and robot_geometry(r) is g


# ---------------------------------------------------------------- batches, scenes, the oracle


def _all_kinds_scene(tmp_path: Path) -> Scene:
    (tmp_path / "cube.stl").write_text(CUBE_STL)
    return demo_cell().with_objects(
        Sphere(0.25, pose([2.3, 2.6, 1.6]), "ball"),
        Cylinder(0.15, 0.6, pose([1.0, 2.9, 1.4], rpy=[0.5, 0.2, 0.0]), "drum"),
        Box((0.3, 0.2, 0.5), pose([1.1, 1.2, 1.0], rpy=[0.3, -0.4, 0.8]), "crate"),
        Mesh(tmp_path / "cube.stl", pose([0.9, 1.5, 0.2]), 0.3, "bin"))


def test_batch_equals_single_equals_direct_coal(kr16, tmp_path):
    s = _all_kinds_scene(tmp_path)
    Q = random_q(kr16, 600, seed=3)
    batch = kr16.in_collision(Q, s)
    single = np.array([kr16.in_collision(q, s) for q in Q])
    o = Oracle(kr16, s)
    direct = [o.hits(q) for q in Q]
    np.testing.assert_array_equal(batch, single)
    np.testing.assert_array_equal(single, [bool(h) for h in direct])
    assert 0.2 < batch.mean() < 0.9  # both answers occur
    for q, h in zip(Q[:150], direct):
        assert set(kr16.collisions(q, s)) == h


def test_prefilter_verdicts_agree_with_coal(kr16, tmp_path):
    """The sphere prefilter's certain answers, with and without a clearance, against the oracle."""
    full = _all_kinds_scene(tmp_path)
    primitives = Scene(tuple(o for o in full if not isinstance(o, Mesh)), full.mount)
    Q = random_q(kr16, 800, seed=4)
    for s, clearance in ((primitives, 0.0), (primitives, 0.03), (full, 0.0), (None, 0.0)):
        c = checker(kr16, s, clearance)
        codes = c.prefilter.classify(Q)
        assert (codes == 1).mean() > (0.2 if s is not None else 0.0)
        o = Oracle(kr16, s, clearance)
        for k in np.flatnonzero(codes != 2)[::3]:
            assert bool(o.hits(Q[k])) is bool(codes[k] == 1), (clearance, k)
    assert (checker(kr16).prefilter.classify(Q) == 0).mean() > 0.5  # self-collision alone: mostly settled


def test_prefilter_frames_are_pinocchio_frames(kr16):
    c = checker(kr16)
    from kr16kin.cell.broadphase_kernel import _frames

    R, p = np.empty((7, 3, 3)), np.empty((7, 3))
    d = kr16.model.createData()
    for q in random_q(kr16, 20, seed=5):
        _frames(c.prefilter.W, q, R, p)
        pin.forwardKinematics(kr16.model, d, q)
        for j in range(1, 7):
            np.testing.assert_allclose(R[j], d.oMi[j].rotation, atol=1e-14)
            np.testing.assert_allclose(p[j], d.oMi[j].translation, atol=1e-14)


def test_convex_mesh_cube_equals_the_box(kr16, tmp_path):
    (tmp_path / "cube.stl").write_text(CUBE_STL)
    T = pose([0.5, -0.6, 0.2], rpy=[0.1, 0.2, 0.3])
    corner = T @ pose([-0.2, -0.2, -0.2])  # the STL cube spans [0, 1]^3: scaled 0.4, shifted to centre it
    Q = random_q(kr16, 400, seed=6)
    box = kr16.in_collision(Q, Scene([Box((0.4, 0.4, 0.4), T, "c")]))
    mesh = kr16.in_collision(Q, Scene([Mesh(tmp_path / "cube.stl", corner, 0.4, "c", convex=True)]))
    assert box.any()
    np.testing.assert_array_equal(box, mesh)


def test_bad_arguments(kr16):
    with pytest.raises(InputError, match="scene must be"):
        kr16.in_collision(HOME, "cell.toml")
    with pytest.raises(InputError, match="clearance"):
        checker(kr16, None, -0.1)
    with pytest.raises(InputError, match="clearance"):
        kr16.in_collision(HOME, None, clearance=True)
    with pytest.raises(InputError, match=r"size\[0\] of box 'huge' must be a number in \(0, 1000\]"):
        kr16.in_collision(HOME, Scene([Box((1e150, 1, 1), name="huge")]))
    with pytest.raises(InputError, match=r"shape \(6,\)"):
        kr16.collisions(np.zeros((2, 6)))
    with pytest.raises(InputError, match="finite"):
        kr16.in_collision([0, 0, np.nan, 0, 0, 0])


def test_first_collision_along_samples(kr16):
    s = demo_cell()
    t = np.linspace(0, 2, 201)
    Q = np.tile(HOME, (201, 1))
    Q[:, 0] = np.linspace(-1.0, 2.5, 201)  # A1 sweeps the link arm into the pillar
    hit = first_collision_along(kr16, t, Q, s)
    o = Oracle(kr16, s)
    k = next(i for i, q in enumerate(Q) if o.hits(q))
    assert hit.index == k and hit.time == t[k] and hit.pair in o.hits(Q[k])
    assert first_collision_along(kr16, t[:10], Q[:10], s) is None or o.hits(Q[hit.index])
    with pytest.raises(InputError, match="times"):
        first_collision_along(kr16, t[:5], Q, s)


def test_ik_collision_flags_wrap_the_result_and_agree_with_coal(kr16):
    """registry.with_collisions (the one place IK results get their flags) returns a new result and leaves the
    solver's untouched; each flag agrees with coal queried directly on the hulls (the Oracle above)."""
    from kr16kin.ik.registry import with_collisions

    scene = Scene((Box((0.3, 0.3, 0.3), pose=pose((0.6, 0.0, 1.45))),))
    T = kr16.fk(np.array([0.0, -1.2, 1.0, 0.0, 0.8, 0.0]))
    raw = kr16.ik(T)
    before = raw.solutions.copy()
    flagged = with_collisions(kr16, raw, scene)
    free = with_collisions(kr16, raw, scene, collision_free=True)
    assert raw.collisions is None and np.array_equal(raw.solutions, before)  # not rewritten
    oracle = Oracle(kr16, scene)
    hits = [oracle.hits(q) for q in raw.solutions]
    assert 0 < sum(bool(h) for h in hits) < len(hits)  # the case tests both verdicts
    for h, c in zip(hits, flagged.collisions):
        assert (c is None) == (not h) and (c is None or c in h)
    assert len(free) == sum(not h for h in hits) and all(c is None for c in free.collisions)
    assert kr16.ik(T, scene=scene).collisions == flagged.collisions  # robot.ik goes the same way
