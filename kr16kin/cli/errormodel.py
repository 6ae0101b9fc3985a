"""``kr16kin errormodel simulate|fit|eval``: measurement campaigns, error models, calibration.

* ``simulate``: a campaign on a simulated KR 16-2 with known errors (:mod:`kr16kin.accuracy.simulate`),
  written as CSV (degrees and millimetres unless ``--rad`` / ``--metres``).
* ``fit``: fit the paper's Fourier or polynomial model (``--model fourier|polynomial``), or
  the joint-space cyclic model (``joint-fourier``), optionally after a geometric calibration
  (``--calibrate``; with ``joint-fourier`` both are identified together), and save it as JSON
  (the reference robot's URDF inside; ``--urdf-out`` writes the calibrated URDF too).
* ``eval``: the before / after table of a saved model on a campaign; "before" is the robot
  of ``--urdf`` (default the bundled KR 16-2).

Every output is checked before the work starts (not an input, not a folder, writable) and
written atomically (:mod:`kr16kin.cli.outputs`); input files that cannot be used exit with
code 3, outputs that cannot be written with code 4 (nothing written).
"""

from __future__ import annotations

import argparse

import numpy as np

from ..accuracy.calibration import calibrate, write_urdf
from ..accuracy.campaign import Campaign, read_campaign, write_campaign
from ..accuracy.errormodel import (
    ErrorModel,
    FourierErrorModel,
    NullErrorModel,
    PolynomialErrorModel,
    cross_validate,
    error_stats,
    load_model,
)
from ..accuracy.jointerrors import JointFourierErrorModel
from ..accuracy.simulate import SimulatedArm
from ..errors import InputError
from .common import add_output_args, add_robot_args, json_document, load_robot, prepare, print_json
from .exits import reading
from .limits import count, input_file, number
from .outputs import OutputPlan

#: Most configurations ``simulate`` writes: 10^7 rows are about 1.4 GB of CSV.
MAX_CONFIGURATIONS = 10_000_000

#: Rows per block when ``eval`` computes the errors of a large campaign (bounds the memory of FK and features).
EVAL_BLOCK = 100_000

_KIND = {"fourier": "fourier", "polynomial": "polynomial", "joint-fourier": "joint_fourier"}


def register(sub: argparse._SubParsersAction) -> None:
    g = sub.add_parser("errormodel", help="position-error models and calibration from measured campaigns (CSV)")
    s = g.add_subparsers(dest="action", metavar="ACTION", required=True)

    p = s.add_parser("simulate", help="a laser-tracker campaign on a simulated KR 16-2 with known errors")
    p.add_argument("-n", type=count(1, MAX_CONFIGURATIONS), default=200,
                   help=f"number of configurations (default 200, at most {MAX_CONFIGURATIONS:,})")
    p.add_argument("-o", "--output", required=True, metavar="CSV", help="campaign file to write")
    p.add_argument("--seed", type=count(0, 2**32 - 1), default=1, help="seed of the configurations and the noise (default 1)")
    p.add_argument("--arm-seed", type=count(0, 2**32 - 1), default=0, help="seed of the simulated arm's errors (default 0)")
    p.add_argument("--noise-um", type=number(0.0, 1e6), default=10.0, help="tracker noise per axis [um] (default 10)")
    p.add_argument("--rad", action="store_true", help="write joints in radians (default degrees)")
    p.add_argument("--metres", action="store_true", help="write positions in metres (default millimetres)")
    p.add_argument("--truth-urdf", metavar="FILE", help="also write the simulated arm's true geometry as URDF")
    add_output_args(p)
    p.set_defaults(func=simulate)

    p = s.add_parser("fit", help="fit an error model (and/or calibrate) on a campaign CSV, save it as JSON")
    p.add_argument("data", metavar="CSV", help="campaign: q1..q6 (deg or rad) and x, y, z (mm or m)")
    p.add_argument("--model", choices=["fourier", "polynomial", "joint-fourier", "none"], default="fourier",
                   help="fourier (paper Eq. 25), polynomial (Eq. 27), joint-fourier (cyclic joint errors "
                        "through the Jacobian), none (with --calibrate: the calibrated robot alone)")
    p.add_argument("--harmonics", type=count(1, 12), default=3, help="r for fourier / joint-fourier (default 3)")
    p.add_argument("--degree", type=count(1, 8), default=3, help="k for polynomial (default 3)")
    p.add_argument("--cv", action="store_true", help="choose r or k in 1..6 by 5-fold cross-validation")
    p.add_argument("--ridge", type=number(0.0, 1e12), default=0.0, help="ridge penalty on the scaled coefficients (default 0)")
    p.add_argument("--calibrate", action="store_true", help="identify the geometry first (joint origins, zero "
                                                            "offsets); the model then fits what is left")
    p.add_argument("-o", "--output", required=True, metavar="JSON", help="model file to write")
    p.add_argument("--urdf-out", metavar="FILE", help="with --calibrate: write the calibrated robot's URDF")
    add_output_args(p)
    add_robot_args(p)
    p.set_defaults(func=fit)

    p = s.add_parser("eval", help="before/after position errors of a saved model on a campaign CSV")
    p.add_argument("model", metavar="JSON", help="model written by `kr16kin errormodel fit`")
    p.add_argument("data", metavar="CSV", help="campaign to evaluate on (preferably not the training one)")
    p.add_argument("--json", action="store_true", help="print JSON (format kr16kin.errormodel-eval)")
    add_robot_args(p)
    p.set_defaults(func=evaluate)


def simulate(args: argparse.Namespace) -> int:
    if args.n < 1:
        raise InputError(f"-n must be >= 1, got {args.n}")
    with OutputPlan(no_clobber=args.no_clobber) as plan:
        out = plan.file(args.output, "-o")
        truth = plan.file(args.truth_urdf, "--truth-urdf") if args.truth_urdf else None
        prepare(None, ())
        arm = SimulatedArm.create(seed=args.arm_seed, noise_um=args.noise_um)
        c = arm.campaign(args.n, seed=args.seed)
        write_campaign(out.tmp, c.q, c.positions, deg=not args.rad, mm=not args.metres, comments=list(c.comments))
        if truth is not None:
            write_urdf(arm.truth, truth.tmp)
        rms, mx = error_stats(c.positions - arm.nominal.fk_position_batch(c.q))
        lines = plan.commit()
    print(f"{len(c)} measurements: error of the nominal model RMS {rms * 1e3:.4f} mm, max {mx * 1e3:.4f} mm")
    for line in lines:
        print(line + (" (the true geometry, without transmission errors)" if truth and line.endswith(truth.target)
                      else ""))
    return 0


#: Largest campaign CSV read [bytes]: 2e6 rows are 340 MB (docs/cli.md).
MAX_CAMPAIGN_BYTES = 4 * 2**30


def _campaign(path: str) -> Campaign:
    input_file(path, what="campaign", max_bytes=MAX_CAMPAIGN_BYTES)
    with reading(path, "campaign"):
        return read_campaign(path)


def _order_arg(args: argparse.Namespace) -> int:
    return args.degree if args.model == "polynomial" else args.harmonics


def fit(args: argparse.Namespace) -> int:
    if args.model == "none" and not args.calibrate:
        raise InputError("--model none needs --calibrate (otherwise there is nothing to fit)")
    if args.urdf_out and not args.calibrate:
        raise InputError("--urdf-out needs --calibrate (without it the robot is not changed)")
    with OutputPlan([args.data, args.urdf], no_clobber=args.no_clobber) as plan:
        out = plan.file(args.output, "-o")
        urdf_out = plan.file(args.urdf_out, "--urdf-out") if args.urdf_out else None
        nominal = load_robot(args)
        c = _campaign(args.data)
        prepare(nominal, ())
        model = _fit(args, nominal, c)
        _report(model, nominal, c)
        model.save(out.tmp)
        if urdf_out is not None:
            write_urdf(model.robot, urdf_out.tmp)
        for line in plan.commit():
            what = " (the calibrated robot)" if urdf_out and line.endswith(urdf_out.target) else (
                f" ({model.kind}, {model.n_terms} terms)")
            print(line + what)
    return 0


def _fit(args: argparse.Namespace, nominal, c: Campaign) -> ErrorModel:
    ref = nominal
    if args.calibrate:
        joint = args.model == "joint-fourier"
        cal = calibrate(nominal, c.q, c.positions, harmonics=args.harmonics if joint else 0)
        print(cal.summary())
        ref = cal.robot
        if joint or args.model == "none":
            return cal.model
    if args.cv:
        cv = cross_validate(ref, c.q, c.positions, kind=_KIND[args.model], orders=range(1, 7), ridge=args.ridge)
        print("cross-validated RMS [mm]: " + "  ".join(f"{k}: {v * 1e3:.4f}" for k, v in cv.scores.items())
              + f"  -> {cv.best}")
        return cv.model
    if args.model == "fourier":
        return FourierErrorModel(ref, args.harmonics, ridge=args.ridge).fit(c.q, c.positions)
    if args.model == "polynomial":
        return PolynomialErrorModel(ref, args.degree, ridge=args.ridge).fit(c.q, c.positions)
    return JointFourierErrorModel(ref, args.harmonics, ridge=args.ridge).fit(c.q, c.positions)


def _report(model: ErrorModel, nominal, c) -> None:
    s = model.score(c.q, c.positions, before=nominal)
    print(f"training set ({s.n} measurements): RMS {s.rms_before * 1e3:.4f} -> {s.rms_after * 1e3:.4f} mm, "
          f"max {s.max_before * 1e3:.4f} -> {s.max_after * 1e3:.4f} mm")


def _row(err: np.ndarray) -> dict[str, float]:
    rms, mx = error_stats(err)
    n = np.linalg.norm(err, axis=1)
    ax = np.sqrt(np.mean(err ** 2, axis=0))
    return {"rms_mm": rms * 1e3, "max_mm": mx * 1e3, "mean_mm": float(n.mean()) * 1e3,
            "rms_x_mm": ax[0] * 1e3, "rms_y_mm": ax[1] * 1e3, "rms_z_mm": ax[2] * 1e3}


def _errors(predict, c: Campaign) -> np.ndarray:
    """``measured - predict(q)`` in blocks of :data:`EVAL_BLOCK` rows (memory of one block's FK, not N's)."""
    err = np.empty_like(c.positions)
    for a in range(0, len(c), EVAL_BLOCK):
        b = min(a + EVAL_BLOCK, len(c))
        err[a:b] = c.positions[a:b] - predict(c.q[a:b])
    return err


def evaluate(args: argparse.Namespace) -> int:
    input_file(args.model, what="error model")
    with reading(args.model, "error model"):
        model = load_model(args.model)
    nominal = load_robot(args)
    c = _campaign(args.data)
    prepare(nominal, ())
    before = _row(_errors(nominal.fk_position_batch, c))
    after = _row(_errors(model.predict_positions, c))
    label = model.kind if not isinstance(model, NullErrorModel) else "calibrated robot"
    ratio = after["rms_mm"] / before["rms_mm"] if before["rms_mm"] else None
    if args.json:
        print_json(json_document("errormodel-eval", {"n_measurements": len(c), "model": model.kind,
                                                     "before": before, "after": after, "rms_ratio": ratio}))
        return 0
    print(f"{len(c)} measurements from {args.data}; model {args.model} ({label})")
    cols = ["rms_mm", "max_mm", "mean_mm", "rms_x_mm", "rms_y_mm", "rms_z_mm"]
    print(f"{'':<10}" + "".join(f"{k.replace('_mm', ' mm'):>12}" for k in cols))
    for name, row in (("before", before), ("after", after)):
        print(f"{name:<10}" + "".join(f"{row[k]:>12.4f}" for k in cols))
    print(f"after/before RMS: {ratio:.3f}" if ratio is not None else "")
    return 0
