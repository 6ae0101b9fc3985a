"""The self-collision pairs skipped (urdf/kr16_2.srdf, and those derived for a user's URDF) against an
independent search: the collision STLs loaded here with coal directly (their convex hulls), placed by
Pinocchio's FK of the link frames, each exempt pair's distance re-minimised with its own samples
(another seed, the pair's joint box by chain order) and scipy's L-BFGS-B from the closest."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from itertools import product
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize

from kr16kin import Robot
from kr16kin.errors import InputError
from kr16kin.robot import bundled_urdf
from kr16kin.cell.selfcollision import disabled_pairs, robot_geometry

URDF = Path(str(bundled_urdf()))
SRDF = URDF.with_suffix(".srdf")
MESHES = URDF.parent / "meshes" / "collision"
LINKS = ["base_link", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6"]
MARGIN = 0.010  # [m] the margin the SRDF states


def _srdf_pairs(text: str) -> dict[frozenset[str], str]:
    return {frozenset((e.get("link1"), e.get("link2"))): e.get("reason")
            for e in ET.fromstring(text).iter("disable_collisions")}


class Oracle:
    """Distance between two links' shapes at q: pinocchio FK of the link frames, coal.distance."""

    def __init__(self, shapes: dict[str, list[tuple[object, np.ndarray]]]) -> None:
        self.model = pin.buildModelFromUrdf(str(URDF))
        self.data = self.model.createData()
        self.shapes = shapes
        self.lower, self.upper = self.model.lowerPositionLimit, self.model.upperPositionLimit

    def distance(self, a: str, b: str, q: np.ndarray) -> float:
        m, d = self.model, self.data
        pin.framesForwardKinematics(m, d, q)
        best = np.inf
        for ga, Pa in self.shapes[a]:
            Ma = d.oMf[m.getFrameId(a)].homogeneous @ Pa
            for gb, Pb in self.shapes[b]:
                Mb = d.oMf[m.getFrameId(b)].homogeneous @ Pb
                best = min(best, coal.distance(ga, coal.Transform3s(Ma[:3, :3], Ma[:3, 3]), gb,
                                               coal.Transform3s(Mb[:3, :3], Mb[:3, 3]), coal.DistanceRequest(),
                                               coal.DistanceResult()))
        return float(best)

    def reminimise(self, a: str, b: str, n: int = 1500, seed: int = 12345) -> tuple[float, np.ndarray]:
        """Own sampling of the joints between the two links (chain order), then L-BFGS-B from the 3 closest."""
        i, j = sorted((LINKS.index(a), LINKS.index(b)))
        js = list(range(i, j))  # q indices of the joints between them
        lo, hi = self.lower[js], self.upper[js]
        rng = np.random.default_rng(seed)
        X = np.vstack([np.array(list(product(*zip(lo, hi)))), rng.uniform(lo, hi, (n, len(js)))])
        pin_at = rng.random(X.shape)
        X = np.where(pin_at < 0.04, lo, np.where(pin_at > 0.96, hi, X))

        def f(x: np.ndarray) -> float:
            q = np.zeros(self.model.nq)
            q[js] = np.clip(x, lo, hi)
            return self.distance(a, b, q)

        d = np.array([f(x) for x in X])
        best, where = float(d.min()), X[d.argmin()]
        for k in np.argsort(d)[:3]:
            r = minimize(f, X[k], method="L-BFGS-B", bounds=list(zip(lo, hi)), options={"eps": 1e-5, "maxfun": 300})
            if r.fun < best:
                best, where = float(r.fun), r.x
        return best, where


def _stl_hulls() -> dict[str, list[tuple[object, np.ndarray]]]:
    loader, out = coal.MeshLoader(), {}
    for name in LINKS:
        bvh = loader.load(str(MESHES / f"{name}.stl"), np.ones(3))
        bvh.buildConvexHull(True, "Qt")
        out[name] = [(bvh.convex, np.eye(4))]
    return out


@pytest.fixture(scope="module")
def oracle() -> Oracle:
    return Oracle(_stl_hulls())


def test_every_exempt_pair_of_the_shipped_srdf_stays_above_the_margin(oracle):
    pairs = _srdf_pairs(SRDF.read_text())
    assert f"{MARGIN * 1e3:g} mm" in SRDF.read_text()  # the margin it states is the one checked here
    adjacent = {frozenset(("base_link", "link_1"))} | {frozenset((f"link_{i}", f"link_{i + 1}")) for i in range(1, 6)}
    assert {p for p, why in pairs.items() if why == "Adjacent"} == adjacent
    never = [tuple(sorted(p)) for p, why in pairs.items() if why != "Adjacent"]
    assert set(pairs.values()) == {"Adjacent", "Never"} and len(never) >= 3
    for a, b in never:
        d, q = oracle.reminimise(a, b)
        assert d > MARGIN, (a, b, d, np.rad2deg(q))


def test_base_link_and_link_3_touch_and_are_checked(oracle):
    q = np.deg2rad([-158.0, 35.0, 136.0, 0.0, 0.0, 0.0])
    d = oracle.distance("base_link", "link_3", q)
    assert -0.035 < d < -0.020  # about 29 mm deep on the hulls of the real meshes
    m = oracle.model
    res = coal.CollisionResult()
    pin.framesForwardKinematics(m, oracle.data, q)
    (ga, _), (gb, _) = oracle.shapes["base_link"][0], oracle.shapes["link_3"][0]
    Ma, Mb = (oracle.data.oMf[m.getFrameId(n)] for n in ("base_link", "link_3"))
    assert coal.collide(ga, coal.Transform3s(Ma.rotation, Ma.translation), gb,
                        coal.Transform3s(Mb.rotation, Mb.translation), coal.CollisionRequest(), res)
    assert frozenset(("base_link", "link_3")) not in _srdf_pairs(SRDF.read_text())
    # Pinocchio's own SRDF reader leaves the pair checked too
    g = pin.GeometryModel()
    for n in ("base_link", "link_3"):
        f = m.frames[m.getFrameId(n)]
        g.addGeometryObject(pin.GeometryObject(n, f.parentJoint, m.getFrameId(n), f.placement,
                                               oracle.shapes[n][0][0]))
    g.addAllCollisionPairs()
    pin.removeCollisionPairsFromXML(m, g, SRDF.read_text())
    assert len(g.collisionPairs) == 1


def _user_urdf(tmp_path: Path, collision: str) -> Path:
    """The bundled kinematics with new <collision> elements: ``mesh`` (relative paths) or ``box`` (each STL's AABB)."""
    root = ET.parse(URDF).getroot()
    loader = coal.MeshLoader()
    for link in root.iter("link"):
        for el in link.findall("collision") + link.findall("visual"):
            link.remove(el)
        name = link.get("name")
        if name not in LINKS:
            continue
        c = ET.SubElement(link, "collision")
        if collision == "mesh":
            ET.SubElement(c, "origin", xyz="0 0 0", rpy="0 0 0")
            ET.SubElement(ET.SubElement(c, "geometry"), "mesh", filename=f"meshes/collision/{name}.stl")
        else:
            v = np.asarray(loader.load(str(MESHES / f"{name}.stl"), np.ones(3)).vertices())
            lo, hi = v.min(axis=0), v.max(axis=0)
            ET.SubElement(c, "origin", xyz=" ".join(repr(float(x)) for x in (lo + hi) / 2), rpy="0 0 0")
            ET.SubElement(ET.SubElement(c, "geometry"), "box", size=" ".join(repr(float(x)) for x in hi - lo))
    (tmp_path / "meshes").symlink_to(URDF.parent / "meshes")
    out = tmp_path / "arm.urdf"
    out.write_text(ET.tostring(root, encoding="unicode"))
    return out


def test_pairs_derived_for_a_mesh_urdf_hold_independently(tmp_path, oracle):
    r = Robot.from_urdf(_user_urdf(tmp_path, "mesh"), base="base", tip="tool0")
    pairs = disabled_pairs(r, samples=2000, seed=3)
    keys = {frozenset((p.link1, p.link2)) for p in pairs}
    assert frozenset(("base_link", "link_3")) not in keys
    for p in pairs:
        if p.reason == "Never":
            assert p.min_distance > MARGIN
            d, q = oracle.reminimise(p.link1, p.link2, n=600, seed=5)
            assert d > MARGIN, (p, d, np.rad2deg(q))
    # the shipped file (1e6 samples per pair) and this cheap derivation agree on these meshes
    assert keys == set(_srdf_pairs(SRDF.read_text()))


def test_pairs_derived_at_load_for_a_primitive_urdf(tmp_path):
    path = _user_urdf(tmp_path, "box")
    r = Robot.from_urdf(path, base="base", tip="tool0")
    g = robot_geometry(r)  # no arm.srdf beside it: derived on first use
    assert g.source.startswith("derived")
    boxes = Oracle({n: [] for n in LINKS})
    geom = pin.buildGeomFromUrdf(boxes.model, str(path), pin.GeometryType.COLLISION)
    for o in geom.geometryObjects:
        name = boxes.model.frames[o.parentFrame].name
        boxes.shapes[name].append((o.geometry, o.placement.homogeneous))
    never = [p for p in g.disabled if p.reason == "Never"]
    assert never and all(p.min_distance > MARGIN for p in never)
    for p in never:
        d, q = boxes.reminimise(p.link1, p.link2, n=600, seed=9)
        assert d > MARGIN, (p, d, np.rad2deg(q))
    # a box pair that does meet is checked: the boxes' own minimum, found here, is below the margin
    checked = [pr for pr in g.link_pairs() if not g.adjacent(*pr) and frozenset(pr) not in
               {frozenset((p.link1, p.link2)) for p in g.disabled}]
    assert checked and all(boxes.reminimise(*pr, n=300)[0] <= MARGIN for pr in checked[:2])


def test_bad_sample_counts_are_refused():
    r = Robot.kr16()
    with pytest.raises(InputError, match="samples"):
        disabled_pairs(r, samples=0)
    with pytest.raises(InputError, match="margin"):
        disabled_pairs(r, samples=10, margin=float("nan"))
