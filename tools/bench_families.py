"""Subproblem families: this package's closed forms side by side with EAIK and ik-geo, one run.

Per family, seeded random arms in IK-Geo's form (``tests/hp_arms.py``: axes ``H``, offsets ``P``,
limits +-pi) and poses from random configurations. Contenders on the same poses:

* ``robot.ik(T, limits=False)`` single call (the family closed form, every branch, residuals by
  the robot's chain) and ``robot.ik_batch(T, limits=False)`` over all poses;
* ``eaik`` ``HPRobot(H, P).IK(T)`` single and ``IK_batched(T, num_worker_threads=2)``;
* ``ik_geo`` (the Rust IK-Geo) ``Robot.<family>(H, P).get_ik(R, t)`` single (the rotation passed
  transposed: the binding reads it in column order), where it has the family (it has no
  reversed forms, and no mode that solves axes 1-3 parallel with axes 5, 6 meeting or a
  spherical wrist with axes 1, 2 parallel: "n/a").

Times: median over poses of the per-call wall time (interleaved: each pose by every contender
in turn), batched as the whole batch's time over its size (median of ``--repeats`` runs).
Solutions: per pose, how many reproduce the pose to 1e-9 by Pinocchio (mean over poses). The
1-minute load average at the start and end is written with the table, and both batches' threads:
EAIK's batched call runs on 2 worker threads, kr16kin's on :func:`kr16kin.parallel.get_num_threads`
(the cores this process may use; a batch of at least 64 poses a thread is split while splits pay:
:func:`kr16kin.parallel.run_rows`); on a loaded machine
a second thread waits for a core, and both batches slow down.

    python tools/bench_families.py [--arms 3] [--poses 200] [--repeats 5] [--append] [--families a,b]

``--append`` adds the table as a new section at the end of ``--out`` instead of overwriting it;
``--families`` runs only those (comma-separated, each with the seed it has in the full run).

``--kernels`` instead prints, per family (one seeded arm, 500 poses), the CPU time per pose of the
compiled entries alone: the batched entry, the single-pose entry called in a compiled loop, and
the subproblem chain (``raw``) alone, each the minimum of 15 repeats (robust on a shared machine:
run it on two versions in turn to compare them).

    python tools/bench_families.py --kernels
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from hp_arms import hp_robot, random_hp  # noqa: E402

#: family (tests/hp_arms.py kind) -> ik_geo's constructor.
FAMILIES = {"spherical": "spherical", "spherical_2_parallel": "spherical_two_parallel",
            "spherical_2_intersecting": "spherical_two_intersecting", "reversed": None, "reversed_2_parallel": None,
            "reversed_2_intersecting": None, "parallel3": "three_parallel", "parallel3_reversed": None,
            "parallel123": None, "parallel123_reversed": None, "spherical_12_parallel": None,
            "reversed_56_parallel": None}
EXACT = 1e-9


def _exact(robot, Q: np.ndarray, T: np.ndarray) -> int:
    Q = np.asarray(Q, float).reshape(-1, 6)
    return int((np.abs(robot.fk_batch(Q) - T).max((1, 2)) < EXACT).sum()) if len(Q) else 0


def bench_family(kind: str, arms: int, poses: int, repeats: int, seed: int, tmp: Path) -> dict:
    import ik_geo
    from eaik.IK_HP import HPRobot

    rng = np.random.default_rng(seed)
    t = {k: [] for k in ("ours", "eaik", "ik_geo")}
    tb = {k: [] for k in ("ours", "eaik")}
    n = {k: [] for k in ("ours", "eaik", "ik_geo")}
    for a in range(arms):
        H, P = random_hp(kind, rng)
        robot = hp_robot(H, P, tmp, f"{kind}{a}")
        e = HPRobot(H, P)
        g = getattr(ik_geo.Robot, FAMILIES[kind])(H.tolist(), P.tolist()) if FAMILIES[kind] else None
        T = robot.fk_batch(rng.uniform(-np.pi, np.pi, (poses, 6)))
        robot.ik(T[0], limits=False)
        robot.ik_batch(T[:2], limits=False)
        for k in range(poses):
            t0 = time.perf_counter()
            r = robot.ik(T[k], limits=False)
            t1 = time.perf_counter()
            s = e.IK(T[k])
            t2 = time.perf_counter()
            sg = g.get_ik(T[k][:3, :3].T.tolist(), T[k][:3, 3].tolist()) if g is not None else []
            t3 = time.perf_counter() if g is not None else float("nan")
            t["ours"].append(t1 - t0)
            t["eaik"].append(t2 - t1)
            t["ik_geo"].append(t3 - t2)
            if k < 50:
                n["ours"].append(_exact(robot, r.solutions, T[k]))
                n["eaik"].append(_exact(robot, np.array(s.Q), T[k]))
                n["ik_geo"].append(_exact(robot, np.array([q for q, _ in sg]), T[k]) if g is not None else np.nan)
        for _ in range(repeats):
            t0 = time.perf_counter()
            robot.ik_batch(T, limits=False)
            t1 = time.perf_counter()
            e.IK_batched(T, num_worker_threads=2)
            t2 = time.perf_counter()
            tb["ours"].append((t1 - t0) / poses)
            tb["eaik"].append((t2 - t1) / poses)
    return {"single": {k: float(np.median(v)) for k, v in t.items()},
            "batch": {k: float(np.median(v)) for k, v in tb.items()},
            "solutions": {k: float(np.mean(v)) for k, v in n.items()}}


def kernel_times(kind: str, seed: int, tmp: Path, poses: int = 500, repeats: int = 15) -> dict:
    """CPU time per pose [us] of ``kind``'s compiled batched entry, single entry and raw branches (``--kernels``)."""
    from kr16kin.ik.closed_form import kernels as K
    from kr16kin.ik.registry import solver_for
    from kr16kin.jit import njit

    @njit
    def raw_loop(raw, c, targets):
        T, tmp4, R, _, v, sg, _ = K.batch_scratch()
        for n in range(targets.shape[0]):
            K.family_frame(c, targets[n], T, tmp4)
            raw(c, T, 0.0, 0.0, R, v, sg)

    @njit
    def single_loop(single, c, targets):
        out = np.empty((K.SINGLE_ROW0 + 17, 6))
        for n in range(targets.shape[0]):
            single(c, targets[n], 0.0, 0.0, False, False, out)

    rng = np.random.default_rng(seed)
    robot = hp_robot(*random_hp(kind, rng), tmp, kind)
    s = solver_for(robot, "analytic")
    mod = sys.modules[s._batch.__module__]
    T = np.ascontiguousarray(robot.fk_batch(rng.uniform(-np.pi, np.pi, (poses, 6))))
    out = (np.empty((poses, 8, 6)), *(np.empty((poses, 8), np.bool_) for _ in range(3)), np.empty((poses, 8)),
           np.empty((poses, 8)))
    claims = getattr(mod, "CLAIMS", 0)  # a batch kernel claiming its rows takes a fresh claims array a call
    extra = lambda: (np.zeros(claims, np.int64), 0) if claims else ()  # noqa: E731
    calls = {"batch": lambda: s._batch(s._c, T, False, *out, *extra()), "single": lambda: single_loop(mod.single, s._c, T),
             "raw": lambda: raw_loop(mod.raw, s._c, T)}
    res = {}
    for name, f in calls.items():
        f()
        ts = []
        for _ in range(repeats):
            t0 = time.process_time()
            f()
            ts.append(time.process_time() - t0)
        res[name] = min(ts) / poses * 1e6
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", type=int, default=3)
    ap.add_argument("--poses", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "tools" / "results" / "bench_families.md")
    ap.add_argument("--kernels", action="store_true", help="CPU time of the compiled entries alone (module docstring)")
    ap.add_argument("--append", action="store_true", help="append the table to --out as a new section")
    ap.add_argument("--families", default=",".join(FAMILIES), help="comma-separated families (default: all)")
    args = ap.parse_args()
    chosen = args.families.split(",")
    unknown = sorted(set(chosen) - set(FAMILIES))
    if unknown:
        ap.error(f"unknown families {unknown}; known: {', '.join(FAMILIES)}")
    from kr16kin.parallel import get_num_threads

    if args.kernels:
        print("| family | batch | compiled single | raw |\n|---|---|---|---|")
        with tempfile.TemporaryDirectory() as tmp:
            for kind in chosen:
                r = kernel_times(kind, 3, Path(tmp))
                print(f"| {kind} | {r['batch']:.2f} | {r['single']:.2f} | {r['raw']:.2f} |", flush=True)
        return
    us = 1e6
    lines = ["# Subproblem families: single and batched IK, kr16kin vs EAIK and ik-geo", "",
             f"`python tools/bench_families.py --arms {args.arms} --poses {args.poses} --repeats {args.repeats}` "
             f"on {platform.processor() or platform.machine()}, {os.cpu_count()} cores, kr16kin batch threads "
             f"{get_num_threads()}, EAIK's 2 (shared with other work: "
             f"ratios are the robust part). kr16kin {version('kr16kin')}, eaik {version('eaik')}, "
             f"ik_geo {version('ik_geo')}, numpy {version('numpy')}. Median per pose [us]; solutions: mean "
             f"per pose of those exact to {EXACT:g} by Pinocchio FK (first 50 poses of each arm).", "",
             "| family | ours single | EAIK single | ik-geo single | ours / EAIK | ours batched | EAIK batched "
             "| ours / EAIK batched | solutions ours / EAIK / ik-geo |",
             "|---|---|---|---|---|---|---|---|---|"]
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        for i, kind in enumerate(FAMILIES):
            if kind not in chosen:
                continue
            r = bench_family(kind, args.arms, args.poses, args.repeats, args.seed + i, Path(tmp))
            s, b, n = r["single"], r["batch"], r["solutions"]
            geo = "n/a" if np.isnan(s["ik_geo"]) else f"{s['ik_geo'] * us:.1f}"
            lines.append(f"| {kind} | {s['ours'] * us:.1f} | {s['eaik'] * us:.1f} | {geo} | "
                         f"{s['ours'] / s['eaik']:.2f} | {b['ours'] * us:.2f} | {b['eaik'] * us:.2f} | "
                         f"{b['ours'] / b['eaik']:.3f} | {n['ours']:.2f} / {n['eaik']:.2f} / {n['ik_geo']:.2f} |".replace("nan", "n/a"))
            print(lines[-1], flush=True)
    load = f"{load0[0]:.1f} at the start, {os.getloadavg()[0]:.1f} at the end"
    lines[2] = lines[2].replace("(shared with other work: ", f"(load average {load}; shared with other work: ")
    if args.append and args.out.exists():
        lines[0] = f"## {lines[0][2:]} ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})"
        args.out.write_text(args.out.read_text().rstrip("\n") + "\n\n" + "\n".join(lines) + "\n")
    else:
        args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
