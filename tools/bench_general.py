"""General 6R IK benchmark: every solution of offset-wrist arms and of the KR 16-2, side by side, one run.

Arms: UFactory xArm 6, Kinova Jaco (60 deg wrist), ABB GoFa CRB 15000 (published DH tables,
``tests/dh_arms.py``), and the bundled KR 16-2. Poses from seeded random configurations
(the arms' limits, at most one turn). Reference per pose: the multi-start search of
``tests/multistart.py`` (``--starts`` starts, LM on Pinocchio's model, polished by scipy
least squares on Pinocchio FK). Contenders, each on the same poses:

* ``robot.ik(T, solver="general", limits=False)`` (this package's general 6R solver);
* the family closed form, ``robot.ik(T, limits=False)``, where one exists (KR 16-2);
* ``robot.ik(T, solver="bees", all_branches=True, polish=True)`` (the Bees Algorithm plugin);
* a 200-start numeric search: ``robot.ik(T, solver="numeric", q_seed=q, max_restarts=0)`` from
  200 random configurations, distinct converged results kept;
* ``ik_geo`` (PyPI, the Rust IK-Geo): ``Robot.gen_six_dof(h, p)`` (its general 6R mode), for
  arms with joints 2 and 3 parallel ``Robot.two_parallel(h, p)``, and for the KR 16-2 (spherical
  wrist) ``Robot.spherical_two_parallel(h, p)``; the rotation is passed transposed, since the
  binding reads a numpy matrix in column order; a returned solution counts only if FK reproduces
  the pose to 1e-6 (the table also gives the median over poses of its best solution's FK error);
* ``eaik`` (IK-Geo in C++): whether it accepts the arm.

Recall: reference solutions found (within 1e-6 rad, angles mod 2 pi) over reference solutions.
Times: median over poses of the per-pose CPU time (``time.process_time``, the fastest of 3 calls;
single thread; each call timed with its result's solutions, labels and residuals read): ``general`` is the solver
alone (``limits=False``), ``robot.ik(T)`` the user's call. ``--random-arms N`` adds the
general solver on N random DH arms x ``--random-poses`` poses against the same reference
(generating configuration found, recall, largest residual, the spread of the per-arm medians).

    python tools/bench_general.py [--poses 20] [--slow-poses 5] [--starts 2000] [--random-arms 200]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from dh_arms import DH_ARMS, OFFSET_WRIST, random_dh  # noqa: E402
from multistart import multistart, wrapped_distance  # noqa: E402

from kr16kin import Robot  # noqa: E402
from kr16kin.ik.registry import solver_for  # noqa: E402

MATCH = 1e-6


def _arms() -> dict[str, Robot]:
    out = {}
    for n in OFFSET_WRIST:
        t = DH_ARMS[n]
        out[n] = Robot.from_dh(**{k: t[k] for k in ("a", "alpha", "d", "theta")}, convention=t["convention"], name=n)
    out["kr16"] = Robot.kr16()
    return out


def _hp(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IK-Geo's product-of-exponentials description: axes h (6, 3), offsets p (7, 3), R at q = 0."""
    origins, H = robot.axis_lines()
    T0 = robot.fk(np.zeros(6))
    P = np.diff(np.vstack([np.zeros(3), origins, T0[:3, 3]]), axis=0)
    return H, P, T0[:3, :3]


def _recall(found: np.ndarray, ref: np.ndarray) -> int:
    return sum(1 for q in ref if len(found) and wrapped_distance(found, q).min() < MATCH)


def _timed(f):
    """``(f(), CPU time of the call [s])`` (``time.process_time``: the machine is shared, wall time is not ours)."""
    t = time.process_time()
    out = f()
    return out, time.process_time() - t


def _best(f, reps: int = 3):
    """The fastest of ``reps`` :func:`_timed` calls of ``f``."""
    return min((_timed(f) for _ in range(reps)), key=lambda x: x[1])


def _read(r):
    """A result with the fields a caller reads (solutions, labels, residuals) made: a solver that defers
    them is timed with them."""
    return r, r.solutions, r.branches, r.position_residuals


def _numeric200(robot: Robot, T: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    found: list[np.ndarray] = []
    for q in rng.uniform(np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi), (200, 6)):
        r = robot.ik(T, solver="numeric", q_seed=q, max_restarts=0)
        if r.success:
            x = r.solutions[0]
            if not found or wrapped_distance(np.array(found), x).min() > MATCH:
                found.append(x)
    return np.array(found).reshape(-1, 6)


def _ikgeo(make, robot: Robot, T: np.ndarray, R0: np.ndarray) -> tuple[np.ndarray, int, float]:
    """Solutions of an ik_geo robot that reproduce ``T`` to 1e-6, how many it returned in all
    (``-1``: it panicked: a Rust panic surfaces as ``pyo3_runtime.PanicException``, a BaseException),
    and the smallest FK error of any returned solution (inf when none)."""
    try:
        # The binding reads a numpy 3x3 in column order: pass the transpose to give it R (with R
        # itself it solves a transposed target; checked on UR5, which it then solves to 3e-16).
        sols = make.get_ik((T[:3, :3] @ R0.T).T, T[:3, 3])
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException:  # noqa: BLE001
        return np.zeros((0, 6)), -1, np.inf
    Q = np.array([s[0] for s in sols], float).reshape(-1, 6)
    n = len(Q)
    Q = Q[np.isfinite(Q).all(axis=1)]
    if not len(Q):
        return Q, n, np.inf
    err = np.abs(robot.fk(Q) - T).max(axis=(1, 2))
    return Q[err < 1e-6], n, float(err.min())


def bench_arm(name: str, robot: Robot, poses: int, slow_poses: int, starts: int, seed: int) -> list[dict]:
    import ik_geo

    rng = np.random.default_rng(seed)
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    Q0 = rng.uniform(lo, hi, (poses, 6))
    Ts = robot.fk(Q0)
    gen = solver_for(robot, "general")
    refs = [multistart(robot, T, n_starts=starts, seed=k) for k, T in enumerate(Ts)]
    H, P, R0 = _hp(robot)
    rows: dict[str, dict] = {}

    def add(key: str, found: np.ndarray, ref: np.ndarray, dt: float, extra: int | None = None,
            best: float | None = None) -> None:
        r = rows.setdefault(key, {"contender": key, "found": 0, "ref": 0, "times": [], "returned": 0, "poses": 0,
                                  "panics": 0, "best": []})
        if best is not None:
            r["best"].append(best)
        r["found"] += _recall(found, ref)
        r["ref"] += len(ref)
        r["times"].append(dt)
        if extra is not None and extra < 0:
            r["panics"] += 1
        else:
            r["returned"] += len(found) if extra is None else extra
        r["poses"] += 1

    for T in Ts[:3]:  # warm caches
        gen.solve(T, limits=False)
        robot.ik(T)
    for k, (T, ref) in enumerate(zip(Ts, refs)):
        out, dt = _best(lambda: _read(gen.solve(T, limits=False)))
        add("general", out[0].solutions, ref, dt)
        if robot.default_solver() == "analytic":
            out, dt = _best(lambda: robot.ik(T, limits=False))
            add("closed form (analytic)", np.unique(np.round(out.solutions, 10), axis=0), ref, dt)
        else:  # the user's call: the general solver, every in-limit winding, labels, the result
            out, dt = _best(lambda: _read(robot.ik(T)))
            out = out[0]
            add("robot.ik(T) (general, limits)", np.unique(np.round(out.solutions, 10), axis=0), ref, dt)
        modes = ["gen_six_dof"] + (["two_parallel"] if abs(abs(H[1] @ H[2]) - 1) < 1e-9 else []) \
            + (["spherical_two_parallel"] if robot.default_solver() == "analytic" else [])
        for mode in modes:
            key = f"ik_geo {mode}"
            try:
                g = getattr(ik_geo.Robot, mode)(H, P)
                (Q, n, best), dt = _timed(lambda: _ikgeo(g, robot, T, R0))
                add(key, Q, ref, dt, n, best)
            except Exception as exc:  # noqa: BLE001 - reported as it is
                rows.setdefault(key, {"contender": key, "error": repr(exc)})
        if k < slow_poses:
            out, dt = _timed(lambda: robot.ik(T, solver="bees", all_branches=True, polish=True, seed=k))
            Qb = out.solutions[out.position_residuals <= 1e-9] if len(out) else out.solutions
            add("bees all_branches (polished)", np.unique(np.round(Qb, 10), axis=0), ref, dt)
            (Q, dt) = _timed(lambda: _numeric200(robot, T, np.random.default_rng(k)))
            add("numeric, 200 starts", Q, ref, dt)
    out_rows = []
    for r in rows.values():
        if "times" in r:
            r["median_us"] = 1e6 * float(np.median(r["times"]))
            r["recall"] = r["found"] / max(r["ref"], 1)
        r["arm"] = name
        out_rows.append(r)
    return out_rows


def eaik_accepts(robot: Robot) -> str:
    """What ``eaik`` does with the arm: its kinematic class and the outcome of ``calculate_IK``."""
    try:
        import eaik.pybindings.EAIK as E
    except ImportError:
        return "eaik not installed"
    H, P, R0 = _hp(robot)
    try:
        e = E.Robot(H.T, P.T, R0, [], True)
    except Exception as exc:  # noqa: BLE001 - its message is the result
        return f"refused at construction: {exc}"
    kind = e.get_kinematic_family() if hasattr(e, "get_kinematic_family") else "?"
    try:
        sol = e.calculate_IK(robot.fk(np.array([0.3, 0.2, -1.0, 0.7, 1.0, -0.4])))
        return f"class {kind!r}: calculate_IK returned {len(np.array(sol.Q).reshape(-1, 6))} solutions"
    except Exception as exc:  # noqa: BLE001
        return f"class {kind!r}: calculate_IK raised {type(exc).__name__}: {exc}"


def bench_random(n_arms: int, n_poses: int, starts: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    out = {"arms": n_arms, "poses": 0, "ref": 0, "found": 0, "generating_missed": 0, "max_residual": 0.0,
           "times": [], "ik_times": [], "solutions": 0, "beyond_reference": 0, "arm_medians": [], "arm_ik_medians": []}
    for i in range(n_arms):
        t = random_dh(rng)
        robot = Robot.from_dh(**{k: t[k] for k in ("a", "alpha", "d", "theta")}, name=f"random{i}")
        gen = solver_for(robot, "general")
        for k in range(n_poses):
            q0 = rng.uniform(-np.pi, np.pi, 6)
            T = robot.fk(q0)
            gen.solve(T, limits=False)  # one untimed call first
            res, dt = _best(lambda: _read(gen.solve(T, limits=False)))
            res = res[0]
            out["ik_times"].append(_best(lambda: _read(robot.ik(T)))[1])
            ref = multistart(robot, T, n_starts=starts, seed=k)
            Q = res.solutions
            out["poses"] += 1
            out["ref"] += len(ref)
            out["found"] += _recall(Q, ref)
            out["solutions"] += len(Q)
            out["beyond_reference"] += sum(1 for q in Q if not len(ref) or wrapped_distance(ref, q).min() > MATCH)
            out["generating_missed"] += int(not len(Q) or wrapped_distance(Q, q0).min() > MATCH)
            if len(Q):
                out["max_residual"] = max(out["max_residual"], float(res.position_residuals.max()),
                                          float(res.orientation_residuals.max()))
            out["times"].append(dt)
        out["arm_medians"].append(float(np.median(out["times"][-n_poses:])))
        out["arm_ik_medians"].append(float(np.median(out["ik_times"][-n_poses:])))
        print(f"  random arm {i + 1}/{n_arms}: recall {out['found']}/{out['ref']}", flush=True)
    out["median_us"] = 1e6 * float(np.median(out["times"]))
    out["ik_median_us"] = 1e6 * float(np.median(out["ik_times"]))
    return out


def first_calls(n: int, seed: int) -> dict:
    """The first ``robot.ik(T)`` on ``n`` new robot kinds (random DH arms, the kernels already loaded):
    the solver's set-up (family detection, reach bound, continuum test, the self-test of the
    eliminations) and the solve; wall and CPU time [s] of each."""
    rng = np.random.default_rng(seed)
    wall, cpu = [], []
    for i in range(n):
        t = random_dh(rng)
        robot = Robot.from_dh(**{k: t[k] for k in ("a", "alpha", "d", "theta")}, name=f"first{i}")
        T = robot.fk(rng.uniform(-np.pi, np.pi, 6))
        w, c = time.perf_counter(), time.process_time()
        robot.ik(T)
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
    return {"n": n, "wall": wall, "cpu": cpu}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=20)
    ap.add_argument("--slow-poses", type=int, default=5, help="poses for the Bees Algorithm and the 200-start search")
    ap.add_argument("--starts", type=int, default=2000)
    ap.add_argument("--random-arms", type=int, default=0)
    ap.add_argument("--random-poses", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--first-calls", type=int, default=5, help="new robot kinds for the first-call time")
    ap.add_argument("--arms", default="xarm6,jaco,gofa5,kr16", help="comma-separated subset of the arms")
    ap.add_argument("--out", default=str(ROOT / "tools" / "results" / "bench_general.md"))
    a = ap.parse_args()
    rows, accepts = [], {}
    chosen = [n for n in a.arms.split(",") if n]
    for name, robot in _arms().items():
        if name not in chosen:
            continue
        print(f"{name} ...", flush=True)
        accepts[name] = eaik_accepts(robot)
        rows += bench_arm(name, robot, a.poses, a.slow_poses, a.starts, a.seed)
    rnd = bench_random(a.random_arms, a.random_poses, a.starts, a.seed + 1) if a.random_arms else None
    first = first_calls(a.first_calls, a.seed + 2) if a.first_calls else None
    lines = ["# General 6R IK benchmark (`tools/bench_general.py`)", "",
             f"Machine: {platform.machine()}, {os.cpu_count()} CPUs (shared), Python {platform.python_version()}, "
             f"numpy {version('numpy')}, ik_geo {version('ik_geo')}, eaik {version('eaik')}. "
             f"{a.poses} poses per arm ({a.slow_poses} for the Bees Algorithm and the 200-start search), "
             f"reference: {a.starts}-start search (tests/multistart.py). Times: CPU time (process_time), the fastest of 3 calls per pose "
             f"(each with its result's solutions, labels and residuals read), median over poses, one thread.", "",
             "| arm | contender | recall | solutions returned / poses | median time per pose | vs general | "
             "ik_geo: median best FK error |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for name in chosen:
        mine = [r for r in rows if r["arm"] == name]
        g = next(r for r in mine if r["contender"] == "general")
        for r in mine:
            if "error" in r:
                lines.append(f"| {name} | {r['contender']} | error: {r['error']} | | | | |")
                continue
            ratio = r["median_us"] / g["median_us"]
            t = f"{r['median_us']:.0f} us" if r["median_us"] < 1e5 else f"{r['median_us'] / 1e6:.2f} s"
            panics = f" ({r['panics']} panics)" if r.get("panics") else ""
            best = f"{np.median(r['best']):.1e}" if r.get("best") else ""
            lines.append(f"| {name} | {r['contender']} | {100 * r['recall']:.1f}% ({r['found']}/{r['ref']}) | "
                         f"{r['returned']}/{r['poses']}{panics} | {t} | {ratio:.2g}x | {best} |")
    lines += ["", "eaik (IK-Geo in C++) on these arms:", ""] + [f"* {n}: {v}" for n, v in accepts.items()]
    if rnd:
        lines += ["", f"Random DH arms (lengths 0.05-1 m, random twists): {rnd['arms']} arms x "
                      f"{rnd['poses'] // max(rnd['arms'], 1)} poses against the {a.starts}-start search: recall "
                      f"{100 * rnd['found'] / max(rnd['ref'], 1):.2f}% ({rnd['found']}/{rnd['ref']}), generating "
                      f"configuration missed {rnd['generating_missed']} times, {rnd['solutions']} solutions returned "
                      f"({rnd['beyond_reference']} beyond the reference), largest residual {rnd['max_residual']:.2g}, "
                      f"median {rnd['median_us']:.0f} us per pose (`robot.ik(T)`, limits, labels and result: "
                      f"{rnd['ik_median_us']:.0f} us). Per arm (median over its poses), `robot.ik(T)`: median over the "
                      f"arms {1e6 * np.median(rnd['arm_ik_medians']):.0f} us, quartiles "
                      f"{1e6 * np.quantile(rnd['arm_ik_medians'], 0.25):.0f}-{1e6 * np.quantile(rnd['arm_ik_medians'], 0.75):.0f}"
                      f" us, range {1e6 * min(rnd['arm_ik_medians']):.0f}-{1e6 * max(rnd['arm_ik_medians']):.0f} us; the solver "
                      f"alone {1e6 * np.median(rnd['arm_medians']):.0f} us (range {1e6 * min(rnd['arm_medians']):.0f}-"
                      f"{1e6 * max(rnd['arm_medians']):.0f} us)."]
    if first:
        lines += ["", f"First `robot.ik(T)` on a new robot kind ({first['n']} random DH arms, kernels loaded): median "
                      f"{1e3 * np.median(first['wall']):.1f} ms wall, {1e3 * np.median(first['cpu']):.1f} ms CPU "
                      f"(each: {', '.join(f'{1e3 * x:.1f}' for x in first['wall'])} ms wall)."]
    text = "\n".join(lines) + "\n"
    Path(a.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
