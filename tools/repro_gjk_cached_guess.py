"""Reproduce: Pinocchio's GJK warm start (``enable_cached_gjk_guess``) misses real contacts with coal 3.0.

An earlier version of the KR 16-2 collision geometry (the link arm in the chain plane, the
forearm tube reaching to 0.09 m behind the wrist: ``LINK_ARM_Y = 0`` and the tube
``Cyl(0.075, 0.36, (-0.27, 0, 0))`` in ``tools/make_kr16_urdf.py``, padded by 5 mm), every
non-adjacent pair checked, in a 5-obstacle cell. A Python loop over
``pinocchio.computeCollisions`` reusing one ``GeometryData`` (Pinocchio's defaults) is
compared with the same loop whose requests start GJK from coal's default guess, and each
disagreement with a fresh ``coal.collide`` of every pair. The result goes to
``tools/results/gjk_cached_guess.md``.

    python tools/repro_gjk_cached_guess.py [--n 5000]
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import warnings
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from kr16kin import Robot
from kr16kin.poses import pose
from kr16kin.cell.scene import Box, Cylinder, Scene, Sphere
from kr16kin.cell.selfcollision import _no_cached_guess

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "tools" / "results" / "gjk_cached_guess.md"


def earlier_urdf() -> str:
    spec = importlib.util.spec_from_file_location("make_kr16_urdf", ROOT / "tools" / "make_kr16_urdf.py")
    gen = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = gen
    spec.loader.exec_module(gen)
    links = list(gen.LINKS)
    B, C, L = gen.Box, gen.Cyl, gen.Link
    links[2] = L("link_2", (B((0.80, 0.16, 0.20), (0.34, 0.0, 0.0), 33.0), C(0.13, 0.24, (0.0, 0.0, 0.0), "y", 7.0),
                            C(0.11, 0.22, (0.68, 0.0, 0.0), "y", 5.0)), gen.ORANGE)
    links[4] = L("link_4", (C(0.075, 0.36, (-0.27, 0.0, 0.0), "x", 11.0),
                            B((0.10, 0.16, 0.10), (-0.05, 0.0, 0.0), 4.0)), gen.ORANGE)
    gen.LINKS = tuple(links)
    return gen.urdf()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=5000)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", DeprecationWarning)
    robot = Robot(earlier_urdf(), base="base", tip="tool0")
    m = robot.model
    g = pin.buildGeomFromUrdfString(m, robot.urdf_text, pin.GeometryType.COLLISION)
    n = g.ngeoms
    cell = Scene([Box((4, 4, 0.1), pose([0, 0, -0.05]), "floor"), Box((0.7, 0.9, 0.75), pose([0.8, 0, 0.375]), "table"),
                  Cylinder(0.08, 2.2, pose([-0.45, 0, 1.1]), "pillar"), Box((0.05, 3, 2), pose([-1.3, 0, 1]), "fence"),
                  Sphere(0.15, pose([0.2, 0.9, 1.8]), "lamp")])
    for o in cell:
        g.addGeometryObject(pin.GeometryObject(o.name, 0, 0, pin.SE3(o.pose), o.geometry()))
    joints = [o.parentJoint for o in g.geometryObjects]
    for i in range(n):
        for j in range(i + 1, g.ngeoms):
            a, b = joints[i], joints[j]
            if j >= n and a > 0 or j < n and a != b and m.parents[a] != b and m.parents[b] != a:
                g.addCollisionPair(pin.CollisionPair(i, j))
    names = [m.frames[o.parentFrame].name if k < n else o.name for k, o in enumerate(g.geometryObjects)]
    d, cached, fresh = m.createData(), g.createData(), g.createData()
    _no_cached_guess(fresh)
    Q = np.random.default_rng(0).uniform(robot.lower, robot.upper, (args.n, 6))
    a = np.array([pin.computeCollisions(m, d, g, cached, q, True) for q in Q])
    b = np.array([pin.computeCollisions(m, d, g, fresh, q, True) for q in Q])
    rows = []
    for k in np.flatnonzero(a != b):
        gd = g.createData()
        pin.updateGeometryPlacements(m, d, g, gd, Q[k])
        hits = []
        for cp in g.collisionPairs:
            res = coal.DistanceResult()
            dist = coal.distance(g.geometryObjects[cp.first].geometry, gd.oMg[cp.first],
                                 g.geometryObjects[cp.second].geometry, gd.oMg[cp.second], coal.DistanceRequest(), res)
            if coal.collide(g.geometryObjects[cp.first].geometry, gd.oMg[cp.first], g.geometryObjects[cp.second].geometry,
                            gd.oMg[cp.second], coal.CollisionRequest(), coal.CollisionResult()):
                hits.append(f"{names[cp.first]} vs {names[cp.second]} ({-dist * 1000:.1f} mm deep)")
        rows.append(f"| {k} | {'collides' if a[k] else 'free'} | {'collides' if b[k] else 'free'} | {'; '.join(hits)} |")
    out = ["# GJK warm start in a Python loop over pinocchio.computeCollisions", "",
           f"Earlier KR 16-2 geometry (see the script's docstring), {len(g.collisionPairs)} pairs, {args.n} random "
           f"in-limit configurations (seed 0), pin {pin.__version__}. Cached guess (Pinocchio's default) and "
           f"fresh guess disagree on {int((a != b).sum())} configurations; the cached loop calls "
           f"{int((b & ~a).sum())} colliding ones free and {int((a & ~b).sum())} free ones colliding.", "",
           "| configuration | cached guess | fresh guess | fresh coal.collide, pair by pair |", "|---:|---|---|---|",
           *rows]
    RESULTS.write_text("\n".join(out) + "\n")
    print("\n".join(out))


if __name__ == "__main__":
    main()
