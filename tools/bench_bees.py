"""Benchmark of the Bees Algorithm IK (issue 4): this BA vs ``bees-algorithm`` vs SciPy's DE.

One run, the same seeded set of reachable KR 16-2 poses (``q`` uniform in the joint limits,
``T = FK(q)``), the same fitness (:func:`kr16kin.ik.bees.ik_fitness`: Eq. 31, plus
``(0.5 m/rad * angle)^2`` for the pose objective) and the same evaluation budget for every
optimiser; success is judged on the residuals by FK (position-only: 1e-6 m; pose: 1e-6 m
and 1e-6 rad). Also: this BA with LM polish (1e-10), all-branches mode (recall against the
analytical solver's in-limit set), the numeric solver alone seeded mid-range, the relocation
rules and the paper's preset, and a convergence plot over several seeds.

``bees-algorithm`` (GPL) is imported here only, never by kr16kin. It and DE are run on a
subsample of the poses (their per-pose time is 10-100x ours); ratios are computed on that
same subsample.

Usage: ``python tools/bench_bees.py [--poses 100] [--peer-poses 20] [--quick]``; writes
``tools/results/bench_bees.md`` and ``tools/results/bees_convergence.png``.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

from kr16kin import Robot
from kr16kin.ik.bees import ORIENTATION_WEIGHT, ik_fitness
from kr16kin.optim import BeesParameters, minimize
from kr16kin.poses import rotation_angle

RESULTS = Path(__file__).resolve().parent / "results"
BUDGET = 130_000  # evaluations per pose: 2000 iterations of bees-algorithm's default (65 per iteration)
TOL = 1e-6


def residuals(robot: Robot, q: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    F = robot.fk_pinocchio(q)
    return float(np.linalg.norm(F[:3, 3] - T[:3, 3])), float(rotation_angle(F[:3, :3], T[:3, :3]))


def ok(robot: Robot, q: np.ndarray, T: np.ndarray, objective: str, tol: float = TOL) -> bool:
    dp, th = residuals(robot, q, T)
    return dp <= tol and (objective == "position" or th <= tol)


def f_target(objective: str) -> float:
    return TOL ** 2 if objective == "position" else min(TOL, ORIENTATION_WEIGHT * TOL) ** 2


class Counted:
    def __init__(self, f):
        self.f, self.n = f, 0

    def __call__(self, X):
        X = np.atleast_2d(X)
        self.n += len(X)
        return self.f(X)


# ---------------------------------------------------------------------- the runners


def run_ours(robot, T, objective, seed, parameters="default"):
    t = time.perf_counter()
    res = robot.ik(T, solver="bees", objective=objective, seed=seed, parameters=parameters,
                   max_evaluations=BUDGET, time_limit=60.0)
    dt = time.perf_counter() - t
    return ok(robot, res.solutions[0], T, objective), res.info["evaluations"], dt


def run_optim(robot, T, objective, seed, parameters):
    """The bare optimiser (no IK plugin), for the relocation-rule comparison."""
    f = ik_fitness(robot, T, objective)
    t = time.perf_counter()
    res = minimize(f, robot.lower, robot.upper, parameters=parameters, seed=seed, target=f_target(objective),
                   max_iterations=None, max_evaluations=BUDGET)
    return ok(robot, res.x, T, objective), res.evaluations, time.perf_counter() - t


def run_reference(robot, T, objective, seed):
    import bees_algorithm  # GPL: benchmark peer only

    f = Counted(ik_fitness(robot, T, objective))
    t = time.perf_counter()
    alg = bees_algorithm.BeesAlgorithm(f, (robot.lower, robot.upper), direction="minimize", vectorized=True,
                                       seed=seed)
    iters = BUDGET // alg.parameters.evaluations_per_iteration - 1
    res = alg.optimize(max_iterations=iters, target_score=f_target(objective))
    return ok(robot, np.asarray(res.position), T, objective), f.n, time.perf_counter() - t


def run_de(robot, T, objective, seed):
    from scipy.optimize import differential_evolution

    f = Counted(ik_fitness(robot, T, objective))
    target = f_target(objective)
    popsize = 15

    def stop(intermediate_result):
        return intermediate_result.fun <= target

    t = time.perf_counter()
    res = differential_evolution(lambda X: f(X.T), list(zip(robot.lower, robot.upper)), popsize=popsize,
                                 maxiter=BUDGET // (popsize * 6) - 1, tol=0, atol=0, polish=False, seed=seed,
                                 vectorized=True, updating="deferred", callback=stop)
    return ok(robot, res.x, T, objective), f.n, time.perf_counter() - t


def run_polish(robot, T, objective, seed):
    t = time.perf_counter()
    res = robot.ik(T, solver="bees", objective=objective, polish=True, seed=seed)
    dt = time.perf_counter() - t
    assert res.info["polished"]
    return ok(robot, res.solutions[0], T, objective, 1e-10), res.info["evaluations"], dt


def match(A, B, tol=1e-6):
    if len(B) == 0:
        return np.zeros(len(A), bool)
    return np.array([np.min(np.max(np.abs(B - a), axis=1)) <= tol for a in A])


def run_all_branches(robot, T, seed):
    ref = robot.ik(T, solver="analytic")
    t = time.perf_counter()
    res = robot.ik(T, solver="bees", all_branches=True, polish=True, seed=seed)
    dt = time.perf_counter() - t
    hit = match(ref.solutions, res.solutions)
    extra = int((~match(res.solutions, ref.solutions)).sum())
    return len(ref), int(hit.sum()), extra, res.info["evaluations"], dt


def run_numeric(robot, T):
    t = time.perf_counter()
    res = robot.ik(T, solver="numeric", position_tol=1e-10, orientation_tol=1e-10)
    dt = time.perf_counter() - t
    return ok(robot, res.solutions[0], T, "pose", 1e-10), res.info["evaluations"], dt


# ---------------------------------------------------------------------- report


def summary(rows):
    s = np.array([r[0] for r in rows], bool)
    ev = np.array([r[1] for r in rows], float)
    t = np.array([r[2] for r in rows], float)
    return {"n": len(rows), "success": s.mean(), "evals": np.median(ev), "time": np.median(t),
            "evals_ok": np.median(ev[s]) if s.any() else np.nan, "t": t}


def line(name, st, ref_time=None, note=""):
    ratio = f"{st['time'] / ref_time:.2f}" if ref_time else ""
    return (f"| {name} | {st['n']} | {100 * st['success']:.1f}% | {st['evals']:.0f} | "
            f"{1e3 * st['time']:.2f} | {ratio} | {note} |")


def convergence_plot(robot, T, path, seeds=5):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, objective in zip(axes, ("position", "pose")):
        fit = ik_fitness(robot, T, objective)
        for name, color in (("default", "C0"), ("paper", "C3")):
            for s in range(seeds):
                calls: list[int] = []  # one objective call per iteration: cumulative evaluations

                def f(X):
                    calls.append(len(X) + (calls[-1] if calls else 0))
                    return fit(X)

                res = minimize(f, robot.lower, robot.upper, parameters=name, seed=s, target=f_target(objective) / 100,
                               max_iterations=None, max_evaluations=60_000)
                ax.semilogy(calls, np.maximum(res.history, 1e-30), color=color, alpha=0.7,
                            label=f"{name} preset" if s == 0 else None)
        ax.axhline(f_target(objective), color="k", ls=":", lw=1, label="success threshold")
        ax.set_title(f"objective={objective!r}, {seeds} seeds")
        ax.set_xlabel("fitness evaluations")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    axes[0].set_ylabel("best fitness so far")
    fig.suptitle("Bees Algorithm on one KR 16-2 IK target: best fitness vs evaluations")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=100)
    ap.add_argument("--peer-poses", type=int, default=20, help="subsample for bees-algorithm, DE, paper preset")
    ap.add_argument("--numeric-poses", type=int, default=1000, help="extra poses for the numeric solver")
    ap.add_argument("--quick", action="store_true", help="10 poses, 4 peer poses (a smoke run)")
    args = ap.parse_args()
    if args.quick:
        args.poses, args.peer_poses, args.numeric_poses = 10, 4, 50
    robot = Robot.kr16()
    rng = np.random.default_rng(2024)
    Q = rng.uniform(robot.lower, robot.upper, size=(args.poses, 6))
    poses = [robot.fk(q) for q in Q]
    peer = list(range(0, args.poses, max(1, args.poses // args.peer_poses)))[: args.peer_poses]
    # (the re-run of ours on the subsample makes its timings comparable; results are identical)
    t_start = time.perf_counter()
    robot.ik(poses[0], solver="bees", polish=True)  # warm-up (imports, caches)
    out: list[str] = []
    stats: dict[str, dict] = {}

    def log(msg):
        print(f"[{time.perf_counter() - t_start:6.1f} s] {msg}", flush=True)

    for objective in ("position", "pose"):
        ours = [run_ours(robot, T, objective, k) for k, T in enumerate(poses)]
        stats[f"ours_{objective}"] = summary(ours)
        log(f"ours {objective}: {summary(ours)['success']:.3f}")
        # the peers pose by pose, interleaved with a re-run of ours (same seed, same result), so that
        # the load of the shared machine weighs on both sides of each ratio alike
        sub, ref, de, paper = [], [], [], []
        for k in peer:
            sub.append(run_ours(robot, poses[k], objective, k))
            ref.append(run_reference(robot, poses[k], objective, k))
            de.append(run_de(robot, poses[k], objective, k))
            paper.append(run_ours(robot, poses[k], objective, k, "paper"))
        stats[f"ours_{objective}_sub"], stats[f"ref_{objective}"] = summary(sub), summary(ref)
        stats[f"de_{objective}"], stats[f"paper_{objective}"] = summary(de), summary(paper)
        stats[f"paired_{objective}"] = float(np.median([b[2] / a[2] for a, b in zip(sub, ref)]))
        log(f"peers {objective}")
        eq30 = BeesParameters.preset("default", relocation="eq30")
        resc = BeesParameters.preset("default", relocation="rescout")
        stats[f"eq30_{objective}"] = summary([run_optim(robot, T, objective, k, eq30) for k, T in enumerate(poses)])
        stats[f"rescout_{objective}"] = summary([run_optim(robot, T, objective, k, resc)
                                                 for k, T in enumerate(poses)])
        log(f"relocation rules {objective}")
        stats[f"polish_{objective}"] = summary([run_polish(robot, T, objective, k) for k, T in enumerate(poses)])
        log(f"polish {objective}")
    ab = [run_all_branches(robot, T, k) for k, T in enumerate(poses)]
    log("all branches")
    num = [run_numeric(robot, T) for T in poses]
    rng2 = np.random.default_rng(7)
    num_extra = [run_numeric(robot, robot.fk(q)) for q in rng2.uniform(robot.lower, robot.upper,
                                                                         (args.numeric_poses, 6))]
    log("numeric")
    RESULTS.mkdir(exist_ok=True)
    convergence_plot(robot, poses[0], RESULTS / "bees_convergence.png")
    log("plot")

    # ------------------------------------------------------------------ markdown
    n_all = sum(a[0] for a in ab)
    recall = sum(a[1] for a in ab) / n_all
    per_pose_recall = np.array([a[1] / a[0] for a in ab])
    t_ab = np.median([a[4] for a in ab])
    out += ["# Bees Algorithm IK benchmark (issue 4)", "",
            f"`python tools/bench_bees.py` on {platform.processor() or platform.machine()}, Python "
            f"{platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; the machine was "
            "shared with other jobs (2 cores), so times are upper bounds; evaluation counts are exact.", "",
            f"Poses: {args.poses} reachable KR 16-2 poses (seeded, `q` uniform in the limits). Budget: {BUDGET} "
            "fitness evaluations per pose for every optimiser (2000 iterations of `bees-algorithm`'s default "
            "65 evaluations/iteration). Fitness: `kr16kin.ik.bees.ik_fitness` for all (Eq. 31; pose adds "
            f"`({ORIENTATION_WEIGHT} m/rad * angle)^2`). Success by FK residuals: position 1e-6 m; pose 1e-6 m "
            f"and 1e-6 rad. `bees-algorithm` 2.0 (default parameters, vectorised objective), SciPy DE "
            f"(`popsize=15`, `polish=False`, stopped by callback at the success fitness) and our `paper` preset "
            f"ran on a subsample of {len(peer)} poses (every {max(1, args.poses // args.peer_poses)}th): they take "
            "much longer per pose; ratios compare on that same subsample.", ""]
    for objective in ("position", "pose"):
        sub = stats[f"ours_{objective}_sub"]
        out += [f"## Pure optimisers, objective `{objective}`", "",
                "| method | poses | success | median evaluations | median time [ms] | time / ours | note |",
                "|---|---|---|---|---|---|---|",
                line("this BA (`default` preset)", stats[f"ours_{objective}"]),
                line("this BA, same subsample", sub, sub["time"]),
                line("`bees-algorithm` 2.0", stats[f"ref_{objective}"], sub["time"]),
                line("SciPy `differential_evolution`", stats[f"de_{objective}"], sub["time"]),
                line("this BA, `paper` preset", stats[f"paper_{objective}"], sub["time"],
                     "50 scouts, 3 sites, 1 elite, 4 recruits, patch 0.02, ni = 3, Eq. 30"),
                ""]
        r = stats[f"ref_{objective}"]["time"] / sub["time"]
        out += [f"Speed-up over `bees-algorithm` (ratio of median times, same poses): **{r:.1f}x** (median of "
                f"the per-pose ratios: {stats[f'paired_{objective}']:.1f}x); evaluations ratio "
                f"{stats[f'ref_{objective}']['evals'] / sub['evals']:.2f}.", ""]
    out += ["## Relocation rule of abandoned sites (`default` preset otherwise)", "",
            "| rule | objective | poses | success | median evaluations | median time [ms] |",
            "|---|---|---|---|---|---|"]
    for objective in ("position", "pose"):
        for rule in ("rescout", "eq30"):
            st = stats[f"{rule}_{objective}"]
            out.append(f"| {rule} | {objective} | {st['n']} | {100 * st['success']:.1f}% | {st['evals']:.0f} | "
                       f"{1e3 * st['time']:.2f} |")
    out += ["", "## With LM polish (`polish=True`, success at 1e-10 m / 1e-10 rad)", "",
            "| objective | poses | success | median BA evaluations | median time [ms] |", "|---|---|---|---|---|"]
    for objective in ("position", "pose"):
        st = stats[f"polish_{objective}"]
        out.append(f"| {objective} | {st['n']} | {100 * st['success']:.1f}% | {st['evals']:.0f} | "
                   f"{1e3 * st['time']:.2f} |")
    out += ["", "## All branches (`all_branches=True, polish=True`, pose objective)", "",
            f"Recall against the analytical solver's in-limit set (windings included, match within 1e-6 rad): "
            f"**{100 * recall:.2f}%** ({sum(a[1] for a in ab)} of {n_all} solutions over {len(ab)} poses; "
            f"{int((per_pose_recall == 1).sum())} poses complete; {sum(a[2] for a in ab)} BA solutions not in the "
            f"analytical set). Median time per pose **{1e3 * t_ab:.0f} ms**, median evaluations "
            f"{np.median([a[3] for a in ab]):.0f}.", ""]
    sn, se = summary(num), summary(num_extra)
    out += ["## Numeric solver alone (`solver=\"numeric\"`, seeded mid-range, success at 1e-10)", "",
            "| poses | success | median LM evaluations | median time [ms] | mean time [ms] | max time [ms] |",
            "|---|---|---|---|---|---|"]
    for name, st in ((f"the same {len(num)}", sn), (f"{len(num_extra)} more (seed 7)", se)):
        out.append(f"| {name} | {100 * st['success']:.1f}% | {st['evals']:.0f} | {1e3 * st['time']:.2f} | "
                   f"{1e3 * np.mean(st['t']):.2f} | {1e3 * np.max(st['t']):.2f} |")
    out += ["", "## Targets of issue 4", "",
            "| target | measured | met |", "|---|---|---|"]

    def tgt(name, value, met):
        out.append(f"| {name} | {value} | {'yes' if met else '**no**'} |")

    sp, sq = stats["ours_position"], stats["ours_pose"]
    rpos = stats["ref_position"]["time"] / stats["ours_position_sub"]["time"]
    ppos = stats["paired_position"]
    tgt("position pure BA 100% success", f"{100 * sp['success']:.1f}%", sp["success"] == 1)
    tgt("position pure BA >= 5x faster than bees-algorithm", f"{rpos:.1f}x (per-pose median {ppos:.1f}x)",
        min(rpos, ppos) >= 5)
    tgt("pose pure BA >= 90% success", f"{100 * sq['success']:.1f}%", sq["success"] >= 0.9)
    for objective in ("position", "pose"):
        st = stats[f"polish_{objective}"]
        tgt(f"polish ({objective}) 100% to 1e-10, median < 10 ms",
            f"{100 * st['success']:.1f}%, {1e3 * st['time']:.2f} ms", st["success"] == 1 and st["time"] < 0.01)
    tgt("all-branches recall >= 99%, median < 200 ms", f"{100 * recall:.2f}%, {1e3 * t_ab:.0f} ms",
        recall >= 0.99 and t_ab < 0.2)
    both = summary(num + num_extra)
    tgt("numeric alone >= 99.9% to 1e-10, median < 2 ms",
        f"{100 * both['success']:.2f}% of {both['n']}, {1e3 * both['time']:.2f} ms",
        both["success"] >= 0.999 and both["time"] < 0.002)
    out += ["", "![convergence](bees_convergence.png)", "",
            "Convergence: pose 0 of the set, 5 seeds of the `default` and `paper` presets, best fitness against "
            "evaluations (`bees_convergence.png`).", "",
            f"Whole run: {time.perf_counter() - t_start:.0f} s.", ""]
    (RESULTS / "bench_bees.md").write_text("\n".join(out))
    print("\n".join(out))


if __name__ == "__main__":
    main()
