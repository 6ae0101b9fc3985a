"""Benchmark: ``robot.plan`` against OMPL on a plain Pinocchio/coal checker and pyroboplan, same problems, one run.

Problems: 11 cells around the KR 16-2 (table, pillar, fence, shelf with slots, fixture,
overhead beam, conveyor, window, two pillars, cage, the demo cell), 10 start/goal pairs each
(seed 0): both ends free in-limit joint configurations drawn uniformly, 8 of 10 per cell
chosen so that the straight joint-space line between them collides. Limit 1 s per problem.

Rows (kr16kin and OMPL interleaved: both on a problem before the next problem):

* ``kr16kin`` ``robot.plan(start, goal, scene=cell, time_limit=1, seed=k)``: RRTConnect, edges
  distance-certified (``kr16kin.plan.certify``: steps by the pairs' distance bounds, never shorter
  than 5 mm of point motion); greedy shortcuts; the dense re-check;
* OMPL + plain coal: ``og.SimpleSetup`` with RRTConnect, a Python validity callback calling
  ``pinocchio.computeCollisions`` through a ``BroadPhaseManager`` (dynamic AABB tree, stop at
  the first contact) on the same geometry, OMPL's discrete motion checks every 0.5 deg (joint-space
  distance); its time is ``solve``'s, its length after ``simplifySolution()`` (``simplifyMax``, untimed);
* pyroboplan 1.3 ``RRTPlanner`` (RRT-Connect, bidirectional, 0.5 deg steps, 1 s), raw and after
  its ``shortcut_path``, in its own virtual environment (``--pyroboplan PYTHON``), fed the problems
  as JSON through a subprocess (this file, run with ``--worker``, imports nothing of kr16kin),
  after the other two (two cores: running it beside them would slow both).

Infeasible problems: the oracle below proves a problem infeasible when an A1 value between its start's
and goal's puts ``link_1`` (moved by A1 alone) into an obstacle; those are reported apart, not counted.

Every returned path is checked by an independent dense check: ``pinocchio.computeCollisions`` on
the URDF's collision geometry (pairs: all, minus the SRDF's, plus every moving object against every
obstacle) at joint steps of at most 0.1 deg. Success counts only paths that pass it.

    python tools/bench_plan.py [--pairs 10] [--pyroboplan /work/venvs/pyroboplan/bin/python]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

LIMIT = 1.0
STEP = math.radians(0.5)  # the peers' collision-check step [rad]
DENSE = math.radians(0.1)  # the independent check's step [rad]


def cells() -> list[tuple[str, object]]:
    """The cells, in the robot's base frame [m]."""
    from kr16kin.poses import pose
    from kr16kin.cell.scene import Box, Cylinder, Scene
    from kr16kin.study.cell import demo_cell

    def box(name: str, size: tuple[float, float, float], xyz: tuple[float, float, float]) -> Box:
        return Box(size, pose(xyz), name)

    def cyl(name: str, r: float, length: float, xyz: tuple[float, float, float]) -> Cylinder:
        return Cylinder(r, length, pose(xyz), name)

    floor = box("floor", (4, 4, 0.1), (0, 0, -0.06))  # 1 cm below the base (a base on the floor would touch it)
    table = box("table", (0.8, 1.2, 0.7), (1.0, 0, 0.35))
    fence = [box("fence_back", (0.05, 3, 2.2), (-0.8, 0, 1.1)), box("fence_left", (3, 0.05, 2.2), (0.5, 1.3, 1.1)),
             box("fence_right", (3, 0.05, 2.2), (0.5, -1.3, 1.1))]
    shelf = [box("shelf_back", (0.05, 1.4, 1.8), (1.35, 0, 0.9)), box("shelf_left", (0.5, 0.03, 1.8), (1.1, 0.7, 0.9)),
             box("shelf_right", (0.5, 0.03, 1.8), (1.1, -0.7, 0.9))]
    shelf += [box(f"board_{k}", (0.5, 1.4, 0.03), (1.1, 0, z)) for k, z in enumerate((0.35, 0.75, 1.15, 1.55))]
    window = [box("wall_low", (0.05, 2.4, 0.65), (0.95, 0, 0.325)), box("wall_high", (0.05, 2.4, 0.9), (0.95, 0, 1.6)),
              box("wall_left", (0.05, 0.95, 0.5), (0.95, 0.725, 0.9)),
              box("wall_right", (0.05, 0.95, 0.5), (0.95, -0.725, 0.9))]
    beam = [box("beam", (0.2, 3, 0.2), (0.45, 0, 1.45)), box("post_left", (0.2, 0.2, 1.4), (0.45, 1.4, 0.7)),
            box("post_right", (0.2, 0.2, 1.4), (0.45, -1.4, 0.7))]
    return [
        ("table", Scene([floor, table], name="table")),
        ("pillar", Scene([floor, cyl("pillar", 0.12, 2.4, (0.75, 0.45, 1.2)), table.moved(pose((1.1, -0.3, 0.35)))],
                         name="pillar")),
        ("fence", Scene([floor, *fence], name="fence")),
        ("shelf", Scene([floor, *shelf], name="shelf")),
        ("fixture", Scene([floor, table, box("fixture", (0.25, 0.25, 0.3), (0.9, 0.2, 0.85)),
                           cyl("clamp", 0.05, 0.4, (0.9, -0.25, 0.9))], name="fixture")),
        ("beam", Scene([floor, *beam], name="beam")),
        ("conveyor", Scene([floor, box("conveyor", (3.0, 0.5, 0.8), (0.3, 0.95, 0.4)),
                            box("pallet", (0.8, 0.8, 0.4), (1.0, -0.5, 0.2))], name="conveyor")),
        ("window", Scene([floor, *window], name="window")),
        ("two pillars", Scene([floor, cyl("pillar_a", 0.1, 2.4, (0.7, -0.55, 1.2)),
                               cyl("pillar_b", 0.1, 2.4, (0.7, 0.55, 1.2))], name="two pillars")),
        ("cage", Scene([floor, *fence, beam[0], table.moved(pose((1.05, 0, 0.35)))], name="cage")),
        ("demo cell", demo_cell()),
    ]


class Oracle:
    """The independent dense check: ``pinocchio.computeCollisions`` on the URDF's geometry (pair loop)."""

    def __init__(self, robot: object, scene: object) -> None:
        import pinocchio as pin

        self.pin, self.model = pin, robot.model  # type: ignore[attr-defined]
        gm = robot.collision_model()  # type: ignore[attr-defined]
        n = gm.ngeoms
        gm.addAllCollisionPairs()
        srdf = Path(str(robot.urdf_path)).with_suffix(".srdf")  # type: ignore[attr-defined]
        pin.removeCollisionPairsFromXML(self.model, gm, srdf.read_text())
        T = robot.T_world_base @ np.linalg.inv(scene.mount)  # type: ignore[attr-defined]
        for o in scene.objects:  # type: ignore[attr-defined]
            gm.addGeometryObject(pin.GeometryObject(o.name, 0, 0, pin.SE3(T @ o.pose), o.geometry()))
        for i in range(n):
            if gm.geometryObjects[i].parentJoint > 0:
                for k in range(n, gm.ngeoms):
                    gm.addCollisionPair(pin.CollisionPair(i, k))
        self.geometry, self.data, self.gdata = gm, self.model.createData(), gm.createData()

    def hit(self, q: np.ndarray) -> bool:
        return bool(self.pin.computeCollisions(self.model, self.data, self.geometry, self.gdata, q, True))

    def a1_blocked(self, a: np.ndarray, b: np.ndarray, a1_id: int) -> float | None:
        """An A1 value between ``a[0]`` and ``b[0]`` where an object on the A1 joint alone hits an obstacle, or None.

        Such an object moves with A1 only, so every configuration at that A1 collides and no path joins
        ``a`` and ``b`` (A1's range is an interval). Checked every 0.25 deg, pair by pair (``computeCollision``).
        """
        pin, gm, gd = self.pin, self.geometry, self.gdata
        objs = [i for i, o in enumerate(gm.geometryObjects) if o.parentJoint == a1_id]
        pairs = [k for k, p in enumerate(gm.collisionPairs) if p.first in objs and
                 gm.geometryObjects[p.second].parentJoint == 0]
        lo, hi = sorted((float(a[0]), float(b[0])))
        for t in np.arange(lo, hi, math.radians(0.25))[1:]:
            q = np.zeros(self.model.nq)
            q[0] = t
            pin.updateGeometryPlacements(self.model, self.data, gm, gd, q)
            if any(pin.computeCollision(gm, gd, k) for k in pairs):
                return float(t)
        return None

    def path_free(self, P: np.ndarray) -> bool:
        for a, b in zip(P[:-1], P[1:]):
            n = max(1, math.ceil(float(np.abs(b - a).max()) / DENSE))
            for t in np.arange(0, n + 1) / n:
                if self.hit(a + t * (b - a)):
                    return False
        return not (len(P) and self.hit(P[-1]))


def problems(robot: object, scene: object, oracle: Oracle, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` free start/goal pairs, ``0.8 n`` of them with a colliding straight line."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.lower, robot.upper  # type: ignore[attr-defined]
    want_hit = int(round(0.8 * n))
    out: list[tuple[np.ndarray, np.ndarray]] = []
    n_hit = 0
    while len(out) < n:
        a, b = rng.uniform(lo, hi), rng.uniform(lo, hi)
        if oracle.hit(a) or oracle.hit(b):
            continue
        m = max(1, math.ceil(float(np.abs(b - a).max()) / math.radians(1.0)))  # 1 deg finds most contacts
        straight_hits = any(oracle.hit(a + t * (b - a)) for t in np.arange(1, m) / m)
        if not straight_hits and len(out) - n_hit < n - want_hit:
            straight_hits = not oracle.path_free(np.array([a, b]))
        if straight_hits and n_hit < want_hit:
            n_hit += 1
            out.append((a, b))
        elif not straight_hits and len(out) - n_hit < n - want_hit:
            out.append((a, b))
    return out


def plain_ompl(oracle: Oracle, lo: np.ndarray, hi: np.ndarray, a: np.ndarray, b: np.ndarray,
               seed: int) -> tuple[np.ndarray | None, np.ndarray | None, float, float]:
    """OMPL RRTConnect on a plain broad-phase coal callback: (raw path, simplified path, solve time, total time)."""
    import pinocchio as pin
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    t0 = time.perf_counter()
    model, data = oracle.model, oracle.model.createData()
    gd = oracle.geometry.createData()
    bpm = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(model, oracle.geometry, gd)
    space = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    for i in range(6):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)

    def valid(s: object) -> bool:
        q = np.array([s[i] for i in range(6)])  # type: ignore[index]
        return not pin.computeCollisions(model, data, bpm, q, True)

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(STEP / space.getMaximumExtent())

    def state(q: np.ndarray) -> object:
        s = space.allocState()
        for i in range(6):
            s[i] = float(q[i])
        return s

    ss.setStartAndGoalStates(state(a), state(b))  # the goal before setup(): setup() without one segfaults
    ss.setPlanner(og.RRTConnect(si))
    ss.setup()
    status = ss.solve(LIMIT)
    t_solve = time.perf_counter() - t0
    if status != ob.PlannerStatus.EXACT_SOLUTION:
        return None, None, t_solve, time.perf_counter() - t0

    def array() -> np.ndarray:
        p = ss.getSolutionPath()
        return np.array([[p.getState(k)[i] for i in range(6)] for k in range(p.getStateCount())])

    raw = array()
    ss.simplifySolution()  # no duration: simplifyMax, as SimpleSetup does by default
    return raw, array(), t_solve, time.perf_counter() - t0


def worker() -> None:
    """pyroboplan's side (its own venv): problems as JSON on stdin, results as JSON in the file ``job["out"]``."""
    import pinocchio as pin
    from pyroboplan.planning.path_shortcutting import shortcut_path
    from pyroboplan.planning.rrt import RRTPlanner, RRTPlannerOptions

    job = json.load(sys.stdin)
    out = []
    for cell in job["cells"]:
        model = pin.buildModelFromUrdf(job["urdf"])
        gm = pin.buildGeomFromUrdf(model, job["urdf"], pin.GeometryType.COLLISION, [str(Path(job["urdf"]).parent)])
        n = gm.ngeoms
        gm.addAllCollisionPairs()
        pin.removeCollisionPairsFromXML(model, gm, Path(job["srdf"]).read_text())
        import coal

        for o in cell["obstacles"]:
            g = {"box": lambda d: coal.Box(*d), "cylinder": lambda d: coal.Cylinder(*d),
                 "sphere": lambda d: coal.Sphere(*d)}[o["kind"]](o["dims"])
            gm.addGeometryObject(pin.GeometryObject(o["name"], 0, 0, pin.SE3(np.array(o["pose"])), g))
        for i in range(n):
            if gm.geometryObjects[i].parentJoint > 0:
                for k in range(n, gm.ngeoms):
                    gm.addCollisionPair(pin.CollisionPair(i, k))
        for k, (a, b) in enumerate(cell["problems"]):
            opts = RRTPlannerOptions(max_step_size=STEP, rrt_connect=True, bidirectional_rrt=True,
                                     max_planning_time=job["limit"], rng_seed=k)
            t0 = time.perf_counter()
            path = RRTPlanner(model, gm, opts).plan(np.array(a), np.array(b))
            t = time.perf_counter() - t0
            short = None
            if path is not None:
                short = [list(map(float, q)) for q in shortcut_path(model, gm, path, max_step_size=STEP)]
                path = [list(map(float, q)) for q in path]
            out.append({"path": path, "time": t, "short": short, "total": time.perf_counter() - t0})
    Path(job["out"]).write_text(json.dumps(out))  # not stdout: pyroboplan prints there


def _obstacles(robot: object, scene: object) -> list[dict]:
    from kr16kin.cell.scene import Box, Cylinder, Sphere

    T = robot.T_world_base @ np.linalg.inv(scene.mount)  # type: ignore[attr-defined]
    out = []
    for o in scene.objects:  # type: ignore[attr-defined]
        dims = (list(o.size) if isinstance(o, Box) else [o.radius, o.length] if isinstance(o, Cylinder)
                else [o.radius] if isinstance(o, Sphere) else None)
        kind = type(o).__name__.lower()
        out.append({"name": o.name, "kind": kind, "dims": dims, "pose": (T @ o.pose).tolist()})
    return out


def _length(P: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum())


def _row(name: str, ok: list[bool], t: list[float], L: list[float], n: int, note: str = "") -> str:
    ts = np.array(t) if t else np.array([np.nan])
    good = np.array([x for x, o in zip(L, ok) if o]) if any(ok) else np.array([np.nan])
    return (f"| {name} | {sum(ok)}/{n} ({100 * sum(ok) / n:.0f}%) | {np.median(ts):.3f} | {np.percentile(ts, 90):.3f} | "
            f"{np.median(good):.2f} | {note} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--pyroboplan", default="/work/venvs/pyroboplan/bin/python")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_plan.md"))
    args = ap.parse_args()
    if args.worker:
        worker()
        return
    from kr16kin import Robot

    robot = Robot.kr16()
    res: dict[str, dict[str, list]] = {m: {"ok": [], "t": [], "L": [], "bad": []}
                                        for m in ("kr16kin", "ompl", "ompl_solve", "pyro", "pyro_short")}
    job = {"urdf": str(robot.urdf_path), "srdf": str(Path(str(robot.urdf_path)).with_suffix(".srdf")),
           "limit": LIMIT, "cells": []}
    all_probs = []
    blocked: list[float | None] = []  # per problem: the A1 value that makes it infeasible (the oracle's proof)
    for ci, (name, scene) in enumerate(cells()):
        oracle = Oracle(robot, scene)
        probs = problems(robot, scene, oracle, args.pairs, seed=ci)
        job["cells"].append({"obstacles": _obstacles(robot, scene), "problems": [[a.tolist(), b.tolist()]
                                                                                 for a, b in probs]})
        all_probs += [(name, scene, oracle, a, b) for a, b in probs]
        blocked += [oracle.a1_blocked(a, b, robot.joint_ids[0]) for a, b in probs]
    warm = None
    for k, (name, scene, oracle, a, b) in enumerate(all_probs):
        if scene is not warm:  # warm: the cell's checker (the robot caches 8) and the kernels, before its problems
            robot.plan(a, b, scene=scene, time_limit=LIMIT)
            warm = scene
        r = robot.plan(a, b, scene=scene, time_limit=LIMIT, seed=k)
        good = r.ok and oracle.path_free(r.path)
        res["kr16kin"]["ok"].append(good and r.planning_time <= LIMIT)
        res["kr16kin"]["t"].append(r.planning_time)
        res["kr16kin"]["L"].append(r.length)
        res["kr16kin"]["bad"].append(r.ok and not good)
        res["kr16kin"].setdefault("reason", []).append(r.reason)
        raw, P, ts, tt = plain_ompl(oracle, robot.lower, robot.upper, a, b, k)
        for key, path, t in (("ompl_solve", raw, ts), ("ompl", P, tt)):
            good = path is not None and oracle.path_free(path)
            res[key]["ok"].append(good and ts <= LIMIT)  # solved within the limit; simplifyMax is untimed
            res[key]["t"].append(t)
            res[key]["L"].append(_length(path) if path is not None else np.nan)
            res[key]["bad"].append(path is not None and not good)
    pyro: list[dict] | None = None
    pyro_note = ""
    if Path(args.pyroboplan).exists():  # after the others, not beside them: two cores only
        out = Path(args.out).with_suffix(".pyroboplan.json")
        job["out"] = str(out)
        proc = subprocess.run([args.pyroboplan, __file__, "--worker"], input=json.dumps(job), capture_output=True,
                              text=True)
        if proc.returncode == 0:
            pyro = json.loads(out.read_text())
            out.unlink()
        else:
            pyro_note = "failed: " + (proc.stderr.strip().splitlines() or ["?"])[-1]
    else:
        pyro_note = f"not run: {args.pyroboplan} does not exist"
    if pyro is not None:
        for (name, scene, oracle, a, b), p in zip(all_probs, pyro):
            for key, path, t in (("pyro", p["path"], p["time"]), ("pyro_short", p["short"], p["total"])):
                P = np.array(path) if path else None  # pyroboplan: None or [] when it fails
                good = P is not None and oracle.path_free(P)
                res[key]["ok"].append(good and t <= LIMIT + 0.05)
                res[key]["t"].append(t)
                res[key]["L"].append(_length(P) if P is not None else np.nan)
                res[key]["bad"].append(P is not None and not good)
    _write(args, res, blocked, pyro_note)


def _write(args: argparse.Namespace, res_all: dict, blocked: list, pyro_note: str) -> None:
    feas = [x is None for x in blocked]
    cells_ = [name for name, _ in cells()]
    per = len(blocked) // len(cells_)  # problems per cell, in cell order
    n_all, n = len(blocked), sum(feas)
    res = {k: {f: [x for x, ok in zip(v.get(f, []), feas) if ok] for f in ("ok", "t", "L", "bad")}
           for k, v in res_all.items()}
    inf_k = [i for i, f in enumerate(feas) if not f]
    ours_all = res_all["kr16kin"]
    inf_ok = sum(not ours_all["ok"][i] and ours_all["reason"][i].startswith("no path: A1") for i in inf_k)
    inf_t = max((ours_all["t"][i] for i in inf_k), default=0.0)

    def bad(key: str) -> str:
        return f"{sum(res[key]['bad'])} returned paths collide under the dense check"

    names = {"kr16kin": "kr16kin `robot.plan` (RRTConnect, distance-certified edges, 5 mm resolution; shortcuts; total)",
             "ompl_solve": "OMPL RRTConnect + plain coal (broad phase), 0.5 deg: `solve` (raw path)",
             "ompl": "the same, then `simplifySolution()` (simplifyMax; time: solve + simplify)",
             "pyro": "pyroboplan 1.3 RRT-Connect, 0.5 deg (raw)", "pyro_short": "pyroboplan, after `shortcut_path`"}
    rows = [_row(names[k], res[k]["ok"], res[k]["t"], res[k]["L"], n, bad(k)) for k in names if res[k]["t"]]
    ours, peer, solve = res["kr16kin"], res["ompl"], res["ompl_solve"]
    ratio_t = np.median(ours["t"]) / np.median(solve["t"])
    Lo = np.nanmedian([x for x, o in zip(ours["L"], ours["ok"]) if o])
    Lp = np.nanmedian([x for x, o in zip(peer["L"], peer["ok"]) if o])
    infeasible = (f"""{n_all - n} of the {n_all} problems {'is' if n_all - n == 1 else 'are'} infeasible: their start and goal lie on either side
of an A1 value where `link_1` (moved by A1 alone) hits an obstacle, found by the independent oracle
(`computeCollision` on `link_1`'s pairs every 0.25 deg of A1): {', '.join(
        f"{cells_[i // per]} #{i % per} ({math.degrees(blocked[i]):.1f} deg)" for i in inf_k)}. They are left out of the table
(success, times and lengths are over the {n} feasible problems); kr16kin answered {inf_ok} of them
ok=False with the A1 reason, in at most {inf_t:.3f} s; the peers search until their 1 s limit.
""" if n < n_all else f"All {n_all} problems are feasible (none is cut by A1, the oracle's test).\n")
    text = f"""# Benchmark: motion planning (`tools/bench_plan.py`)

{n_all} start/goal problems (joint goals) in 11 cells around the KR 16-2, 1 s limit each;
in each cell 8 of 10 have a colliding straight joint-space line. Success: a path returned within the
limit that passes the independent dense check (`pinocchio.computeCollisions` on the URDF's geometry,
every pair, joint steps <= 0.1 deg). Times: wall time per problem [s]; length: joint-space path
length [rad] (median over the successes). kr16kin and OMPL interleaved per problem; pyroboplan then ran in its own virtual
environment (Pinocchio {_pyro_pin(args)}) on the same problems, in the same run.

{infeasible}
| method | success within 1 s (feasible problems) | median time [s] | p90 time [s] | median length [rad] | note |
|---|---|---|---|---|---|
{chr(10).join(rows)}

kr16kin (everything: goal check, search, shortcuts, dense re-check) against plain OMPL + coal: median
time ratio {ratio_t:.2f} to its `solve` alone; median length ratio {Lo / Lp:.2f} to its `simplifyMax`ed paths.
{('pyroboplan: ' + pyro_note) if pyro_note else ''}

Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; load average over the last 1, 5
and 15 min at the end: {" / ".join(f"{x:.1f}" for x in os.getloadavg())} (other work on the machine shows here); times are
from one run and move with the load; ratios from the same run are the comparison. Geometry: the URDF's collision
geometry as shipped at this commit; re-run after changing it: `python tools/bench_plan.py`.
"""
    Path(args.out).write_text(text)
    print(text)


def _pyro_pin(args: argparse.Namespace) -> str:
    try:
        return subprocess.run([args.pyroboplan, "-c", "import pinocchio; print(pinocchio.__version__)"],
                              capture_output=True, text=True, timeout=60).stdout.strip() or "?"
    except (OSError, subprocess.SubprocessError):
        return "?"


if __name__ == "__main__":
    main()
