"""Time per configuration of kr16kin's collision queries on the KR 16-2's real (convex) meshes.

Against a plain Pinocchio/coal loop in the same run: ``pinocchio.computeCollisions`` over a
GeometryModel holding the same convex hulls and obstacles, the same pairs, one configuration
at a time (stopping at the first contact). Cells of 5 to 10 000 random boxes/spheres/cylinders
around the robot; random in-limit configurations (seed 0). Medians of ``--repeats`` runs.

    python tools/bench_collision.py [--repeats 3] [--sizes 5,50,100,500,1000,10000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from kr16kin import Robot
from kr16kin.cell.collision import checker
from kr16kin.poses import pose
from kr16kin.cell.scene import Box, Cylinder, Scene, Sphere


def cell(n: int, seed: int = 0) -> Scene:
    rng = np.random.default_rng(seed)
    objs = []
    for i in range(n):
        r = rng.uniform(0.8, 2.5)
        a = rng.uniform(-np.pi, np.pi)
        p = [r * np.cos(a), r * np.sin(a), rng.uniform(0.0, 2.0)]
        k = i % 3
        T = pose(p, rpy=rng.uniform(-np.pi, np.pi, 3))
        objs.append(Box(rng.uniform(0.05, 0.3, 3), T) if k == 0 else Sphere(rng.uniform(0.03, 0.15), T) if k == 1
                    else Cylinder(rng.uniform(0.03, 0.1), rng.uniform(0.1, 0.5), T))
    return Scene(objs)


def plain_loop(robot: Robot, scene: Scene, Q: np.ndarray) -> tuple[float, np.ndarray]:
    c = checker(robot, scene)
    gm = robot.collision_model()
    for o in scene.objects:
        gm.addGeometryObject(pin.GeometryObject(o.name, 0, 0, pin.SE3(o.pose), o.geometry()))
    for i, j in c._pair_idx:
        gm.addCollisionPair(pin.CollisionPair(int(i), int(j)))
    d, gd = robot.model.createData(), gm.createData()
    for r in gd.collisionRequests:
        r.enable_cached_gjk_guess = False
    out = np.empty(len(Q), dtype=bool)
    t = time.perf_counter()
    for k, q in enumerate(Q):
        out[k] = pin.computeCollisions(robot.model, d, gm, gd, q, True)
    return (time.perf_counter() - t) / len(Q), out


def timed(f, n: int, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        ts.append((time.perf_counter() - t) / n)
    return float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sizes", default="5,50,100,500,1000,10000")
    ap.add_argument("--n", type=int, default=2000)
    a = ap.parse_args()
    robot = Robot.kr16()
    Q = np.random.default_rng(0).uniform(robot.lower, robot.upper, (a.n, 6))
    robot.in_collision(Q[:20], cell(5))  # compile
    print("| obstacles | kr16kin batch [us/config] | kr16kin single [us/config] | plain pinocchio loop [us/config] | "
          "colliding | agree |")
    print("|---|---|---|---|---|---|")
    for n in [0] + [int(x) for x in a.sizes.split(",")]:
        s = cell(n) if n else None
        t0 = time.perf_counter()
        c = checker(robot, s)
        build = time.perf_counter() - t0
        nq = a.n if n <= 1000 else 200
        Qn = Q[:nq]
        tb = timed(lambda: c.batch(Qn), nq, a.repeats)
        ts = timed(lambda: [c.any(q) for q in Qn[:200]], min(nq, 200), a.repeats)
        mine = c.batch(Qn)
        if n <= 1000:
            tp, ref = plain_loop(robot, s or Scene(), Qn[: min(nq, 500)])
            agree = bool(np.array_equal(ref, mine[: len(ref)]))
            tp_s = f"{tp * 1e6:.0f}"
        else:
            tp_s, agree = "not run", "-"
        print(f"| {n or 'self only'} | {tb * 1e6:.0f} | {ts * 1e6:.0f} | {tp_s} | {mine.mean():.2f} | {agree} |"
              f"  <!-- checker built in {build:.2f} s -->")


if __name__ == "__main__":
    main()
