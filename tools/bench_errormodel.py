"""Benchmark: the paper's position-error models vs geometric calibration, on simulated KR 16-2 arms.

The paper (Section 5, Eqs. 25 and 27) models the positioning error of each Cartesian direction
as a Fourier series (r harmonics) or an ordinary polynomial (degree k) of each joint angle,
additively per joint. Here those models, and geometric calibration with and without a model of
what it leaves, are fitted on training campaigns of a simulated arm with known errors
(:class:`kr16kin.accuracy.simulate.SimulatedArm`: 0.3 mm origin errors, 0.02 deg zero offsets,
0.005 deg axis tilts, 6/3/1.5 arcsec cyclic transmission errors, 10 um tracker noise per axis)
and scored on a disjoint, seeded test campaign of the same arm:

* ``fourier r=R`` / ``polynomial k=K``: the paper's models against the nominal FK;
  ``... r=cv`` chooses the order by 5-fold cross-validation on the training set;
* ``calibration``: :func:`kr16kin.accuracy.calibration.calibrate` (identifiable geometric parameters);
* ``calibration + fourier r=cv``: the paper's Fourier model fitted on what calibration left;
* ``calibration + joint cyclic r=3``: geometry and joint-space cyclic errors identified
  together (:class:`kr16kin.accuracy.jointerrors.JointFourierErrorModel`, this package's physical model).

Held-out errors are Euclidean TCP position errors; medians over ``--arms`` arms (seeds 0, 1, ...).
A blank cell: the model has more coefficients than the training set has measurements (the fit
refuses). Then, on one arm, error compensation along a straight path: nominal IK vs
:func:`kr16kin.accuracy.compensation.compensated_ik` with each model, the *real* (simulated) TCP error
at each point, with a figure. There is no peer package for this task; the reference is the
tracker noise floor.

    python tools/bench_errormodel.py [--arms 5] [--sizes 50 100 200 500 1000] [--test 1000]
"""

from __future__ import annotations

import argparse
import platform
import time
import warnings
from pathlib import Path

import numpy as np

from kr16kin import InputError
from kr16kin.accuracy.calibration import calibrate
from kr16kin.accuracy.compensation import compensated_ik
from kr16kin.accuracy.errormodel import ErrorModel, FourierErrorModel, PolynomialErrorModel, cross_validate, error_stats
from kr16kin.motion.paths import Line
from kr16kin.accuracy.simulate import SimulatedArm

RESULTS = Path(__file__).parent / "results"
TEST_SEED = 10_000  # training campaigns use seeds 1 .. len(sizes): other configurations, other noise
ORDERS = (1, 2, 3, 4)


def fit_all(arm: SimulatedArm, q: np.ndarray, p: np.ndarray) -> dict[str, tuple[ErrorModel | None, float]]:
    """Every method of the table fitted on one training set: name -> (model or None, fit seconds)."""
    nom = arm.nominal
    out: dict[str, tuple[ErrorModel | None, float]] = {}

    def add(name, fn):
        t = time.perf_counter()
        try:
            m = fn()
        except InputError:
            m = None
        out[name] = (m, time.perf_counter() - t)

    for r in ORDERS:
        add(f"fourier r={r}", lambda r=r: FourierErrorModel(nom, r).fit(q, p))
    add("fourier r=cv", lambda: cross_validate(nom, q, p, kind="fourier", orders=ORDERS).model)
    for k in ORDERS:
        add(f"polynomial k={k}", lambda k=k: PolynomialErrorModel(nom, k).fit(q, p))
    add("polynomial k=cv", lambda: cross_validate(nom, q, p, kind="polynomial", orders=ORDERS).model)
    add("calibration", lambda: calibrate(nom, q, p).model)  # a NullErrorModel on the calibrated robot
    cal, tc = out["calibration"]
    for name, fn in (("calibration + fourier r=1", lambda: FourierErrorModel(cal.robot, 1).fit(q, p)),
                     ("calibration + fourier r=cv",
                      lambda: cross_validate(cal.robot, q, p, kind="fourier", orders=ORDERS).model)):
        if cal is None:
            out[name] = (None, tc)
        else:
            add(name, fn)
            out[name] = (out[name][0], out[name][1] + tc)  # the calibration is part of the method
    add("calibration + joint cyclic r=3", lambda: calibrate(nom, q, p, harmonics=3).model)
    return out


def order_of(m: ErrorModel | None) -> str:
    if m is None:
        return "-"
    return str(getattr(m, "harmonics", getattr(m, "degree", "")))


def path_study(arm: SimulatedArm, models: dict[str, ErrorModel], n_points: int):
    """Real TCP error along a line: nominal IK vs compensated IK with each model (same branch)."""
    nom = arm.nominal
    q_ref = np.radians([10.0, -70.0, 100.0, 20.0, 40.0, -30.0])
    T0 = nom.fk(q_ref)
    T1 = T0.copy()
    T1[:3, 3] += [-0.35, 0.55, -0.25]
    line = Line(T0, T1)
    s = np.linspace(0.0, 1.0, n_points)
    poses = line.poses(s)
    q_prev = q_ref
    plain = []
    for T in poses:
        sol = nom.ik(T).solutions
        q_prev = sol[np.argmin(np.abs(sol - q_prev).max(axis=1))]
        plain.append(q_prev)
    plain = np.array(plain)
    errors = {"nominal IK (no compensation)": np.linalg.norm(arm.true_positions(plain) - poses[:, :3, 3], axis=1)}
    for name, m in models.items():
        qs = []
        for T, q0 in zip(poses, plain):
            res = compensated_ik(m.robot, T, m if m.n_terms else None, nominal=nom)
            qs.append(res.solutions[np.argmin(np.abs(res.solutions - q0).max(axis=1))])
        errors[name] = np.linalg.norm(arm.true_positions(np.array(qs)) - poses[:, :3, 3], axis=1)
    return s * line.length, errors


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", type=int, default=5, help="simulated arms (seeds 0 ..)")
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 200, 500, 1000])
    ap.add_argument("--test", type=int, default=1000, help="held-out configurations")
    ap.add_argument("--path-train", type=int, default=500, help="training size of the models used on the path")
    ap.add_argument("--path-points", type=int, default=61)
    ap.add_argument("--no-figure", action="store_true")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    t_start = time.perf_counter()

    rms: dict[str, dict[int, list[float]]] = {}
    mx: dict[str, dict[int, list[float]]] = {}
    orders: dict[str, dict[int, list[str]]] = {}
    fit_time: dict[str, dict[int, list[float]]] = {}
    floor, before_rms, before_max, min_sep = [], [], [], np.inf
    path_models = None
    for a in range(args.arms):
        arm = SimulatedArm.create(seed=a)
        test = arm.campaign(args.test, seed=TEST_SEED)
        floor.append(error_stats(test.positions - arm.true_positions(test.q))[0])
        b = error_stats(test.positions - arm.nominal.fk_position_batch(test.q))
        before_rms.append(b[0])
        before_max.append(b[1])
        for j, n in enumerate(args.sizes):
            train = arm.campaign(n, seed=1 + j)
            min_sep = min(min_sep, float(np.min(np.abs(train.q[:, None, :] - test.q[None, :, :]).max(axis=2))))
            for name, (m, dt) in fit_all(arm, train.q, train.positions).items():
                if m is not None:
                    r, x = error_stats(test.positions - m.predict_positions(test.q))
                    rms.setdefault(name, {}).setdefault(n, []).append(r)
                    mx.setdefault(name, {}).setdefault(n, []).append(x)
                orders.setdefault(name, {}).setdefault(n, []).append(order_of(m))
                fit_time.setdefault(name, {}).setdefault(n, []).append(dt)
        if a == 0:
            tr = arm.campaign(args.path_train, seed=99)
            fits = fit_all(arm, tr.q, tr.positions)
            path_models = {k: fits[k][0] for k in ("fourier r=cv", "calibration", "calibration + fourier r=cv",
                                                   "calibration + joint cyclic r=3")}
        print(f"arm {a} done ({time.perf_counter() - t_start:.0f} s)")

    arm0 = SimulatedArm.create(seed=0)
    dist, perr = path_study(arm0, path_models, args.path_points)
    elapsed = time.perf_counter() - t_start

    B, Bm, F = float(np.median(before_rms)), float(np.median(before_max)), float(np.median(floor))
    sizes = args.sizes
    names = list(orders)  # the order of fit_all

    def cell(d, name, n, ratio):
        v = d.get(name, {}).get(n)
        if not v or len(v) < args.arms:
            return ""
        med = float(np.median(v)) * 1e3
        return f"{med:.4f} ({med / (B * 1e3):.3f})" if ratio else f"{med:.4f}"

    L = []
    L.append("# Position-error models on simulated KR 16-2 arms: held-out errors before / after\n")
    L.append(f"{args.arms} simulated arms (seeds 0..{args.arms - 1}; 0.3 mm origin errors, 0.02 deg zero offsets, "
             "0.005 deg axis tilts, transmission errors 6/3/1.5 arcsec in harmonics 1/2/3, 10 um tracker noise per "
             f"axis). Training campaigns of N configurations (seeds 1..{len(sizes)}), test campaign of {args.test} "
             f"other configurations (seed {TEST_SEED}; the closest train/test pair differs by {np.degrees(min_sep):.2f} "
             "deg in some joint), TCP z >= 0.3 m, joints within 90 % of their ranges. Errors are Euclidean TCP "
             "position errors in mm, **medians over the arms**; in parentheses the ratio to the RMS before. "
             "Blank: more coefficients than measurements (the fit refuses). "
             f"Python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}; run took "
             f"{elapsed:.0f} s.\n")
    L.append(f"Before (nominal model): RMS **{B * 1e3:.4f} mm**, max {Bm * 1e3:.4f} mm. "
             f"Floor (tracker noise alone, measured minus true): RMS {F * 1e3:.4f} mm "
             f"= {F / B:.3f} of before.\n")
    L.append("## Held-out RMS [mm] (ratio to before)\n")
    L.append("| method | " + " | ".join(f"N = {n}" for n in sizes) + " |")
    L.append("|---|" + "---:|" * len(sizes))
    L.append("| nominal (before) | " + " | ".join(f"{B * 1e3:.4f} (1.000)" for _ in sizes) + " |")
    for name in names:
        L.append(f"| {name} | " + " | ".join(cell(rms, name, n, True) for n in sizes) + " |")
    L.append("| floor: tracker noise | " + " | ".join(f"{F * 1e3:.4f} ({F / B:.3f})" for _ in sizes) + " |")
    L.append("\n## Held-out max [mm]\n")
    L.append("| method | " + " | ".join(f"N = {n}" for n in sizes) + " |")
    L.append("|---|" + "---:|" * len(sizes))
    L.append("| nominal (before) | " + " | ".join(f"{Bm * 1e3:.4f}" for _ in sizes) + " |")
    for name in names:
        L.append(f"| {name} | " + " | ".join(cell(mx, name, n, False) for n in sizes) + " |")
    L.append("\n## Orders chosen by cross-validation (per arm) and fit times\n")
    L.append("| method | " + " | ".join(f"N = {n}" for n in sizes) + " |")
    L.append("|---|" + "---:|" * len(sizes))
    for name in names:
        if name.endswith("cv"):
            L.append(f"| {name}: order | " + " | ".join(",".join(orders[name][n]) for n in sizes) + " |")
    for name in ("fourier r=cv", "polynomial k=cv", "calibration", "calibration + fourier r=cv",
                 "calibration + joint cyclic r=3"):
        L.append(f"| {name}: fit time [s], median | "
                 + " | ".join(f"{np.median(fit_time[name][n]):.2f}" for n in sizes) + " |")
    L.append("\n(Fit times on a shared 2-core machine; the CV rows include 5 folds x 4 orders and the final fit, "
             "the calibration + ... rows include the calibration.)\n")
    target = "calibration + fourier r=cv"
    L.append("## Target: calibration + Fourier residual at most 10 % of the RMS before\n")
    for n in sizes:
        v = rms.get(target, {}).get(n)
        if v and len(v) == args.arms:
            ratios = np.array(v) / np.array(before_rms)
            L.append(f"- N = {n}: ratio median {np.median(ratios):.3f}, worst arm {ratios.max():.3f}: "
                     + ("**met**" if ratios.max() <= 0.10 else "**not met**"))
        else:
            L.append(f"- N = {n}: calibration not possible on every arm (too few measurements)")
    L.append("")
    L.append(f"## Compensation along a straight path (arm 0, models trained on {args.path_train} configurations)\n")
    L.append(f"A {dist[-1]:.3f} m line at constant orientation, {args.path_points} points; at each point the "
             "nominal closed-form IK (branch followed continuously) and `compensated_ik` with each model "
             "(the solution nearest to the nominal one), scored by the simulated arm's *true* TCP position "
             "(no noise) against the target.\n")
    L.append("| joint readings from | RMS [mm] | max [mm] | ratio |")
    L.append("|---|---:|---:|---:|")
    e0 = np.sqrt(np.mean(perr["nominal IK (no compensation)"] ** 2))
    for name, e in perr.items():
        r = np.sqrt(np.mean(e ** 2))
        L.append(f"| {name} | {r * 1e3:.4f} | {e.max() * 1e3:.4f} | {r / e0:.3f} |")
    L.append("\n![error along the path](bench_errormodel_path.png)\n")
    L.append("![held-out RMS vs training size](bench_errormodel_sizes.png)\n")
    L.append("## Reading\n")
    med = {name: {n: float(np.median(v)) for n, v in d.items() if len(v) == args.arms} for name, d in rms.items()}
    n0, n1 = min(sizes), max(sizes)
    pf, pp = med["fourier r=cv"][n1], med["polynomial k=cv"][n1]
    worst_small = max(med[f"fourier r={r}"].get(n0, 0.0) for r in ORDERS)
    L.append(f"- The paper's models (additive per joint, no products of joints) cannot represent the "
             f"posture-dependent effect of geometric errors: at N = {n1} the cross-validated Fourier model leaves "
             f"{pf * 1e3:.3f} mm RMS ({pf / B:.2f} of before) and the polynomial {pp * 1e3:.3f} mm ({pp / B:.2f}); "
             f"their max errors stay near or above the max before. At N = {n0} the higher orders over-fit (worst "
             f"Fourier order: {worst_small / B:.1f} x the RMS before); cross-validation keeps r = 1 almost always.")
    c1, cf1, cj1 = med["calibration"][n1], med["calibration + fourier r=cv"][n1], \
        med["calibration + joint cyclic r=3"][n1]
    L.append(f"- Calibration alone already gives {c1 * 1e3:.4f} mm ({c1 / B:.3f} of before) and meets the 10 % "
             f"target by itself. The paper's Fourier model fitted on its residual gains "
             f"{(1 - cf1 / c1) * 100:.0f} % more at N = {n1} ({cf1 * 1e3:.4f} mm, {cf1 / B:.3f}), less on small sets; "
             "the residual is mostly the cyclic transmission errors, errors of the joint angles that reach the TCP "
             "through the posture-dependent Jacobian, which a Cartesian series per joint fits poorly.")
    L.append(f"- Identifying the geometry together with joint-space cyclic errors reaches {cj1 * 1e3:.4f} mm "
             f"({cj1 / B:.3f}) against a tracker-noise floor of {F * 1e3:.4f} mm; along the path (scored against the "
             "noise-free truth) it leaves "
             f"{np.sqrt(np.mean(perr['calibration + joint cyclic r=3'] ** 2)) * 1e3:.4f} mm RMS.")
    (RESULTS / "bench_errormodel.md").write_text("\n".join(L) + "\n")
    print("\n".join(L))

    if not args.no_figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(8, 4.5))
        for name, e in perr.items():
            ax.plot(dist * 1e3, e * 1e3, label=name, lw=1.6 if "nominal" in name else 1.2)
        ax.set_yscale("log")
        ax.set_xlabel("distance along the path [mm]")
        ax.set_ylabel("true TCP position error [mm]")
        ax.set_title(f"Simulated KR 16-2 (arm 0), compensation with models trained on {args.path_train} measurements")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        fig.tight_layout()
        fig.savefig(RESULTS / "bench_errormodel_path.png", dpi=120)
        plt.close(fig)

        fig, ax = plt.subplots(figsize=(7, 4.5))
        for name in ("fourier r=cv", "polynomial k=cv", "calibration", "calibration + fourier r=cv",
                     "calibration + joint cyclic r=3"):
            ns = [n for n in sizes if len(rms.get(name, {}).get(n, [])) == args.arms]
            ax.plot(ns, [np.median(rms[name][n]) * 1e3 for n in ns], "o-", label=name)
        ax.axhline(B * 1e3, color="k", ls="--", lw=1, label="before (nominal)")
        ax.axhline(F * 1e3, color="grey", ls=":", lw=1, label="tracker noise floor")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("training configurations N")
        ax.set_ylabel(f"held-out RMS [mm] (median of {args.arms} arms)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(RESULTS / "bench_errormodel_sizes.png", dpi=120)
        plt.close(fig)


if __name__ == "__main__":
    main()
