"""The paper's error models (Eqs. 25, 27), campaigns and their CSV files, the simulated arm."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import random_q

from kr16kin import InputError
from kr16kin.accuracy.campaign import read_campaign, write_campaign
from kr16kin.accuracy.errormodel import (FourierErrorModel, NullErrorModel, PolynomialErrorModel, UnderdeterminedFitWarning,
                                cross_validate, error_stats, load_model)
from kr16kin.accuracy.jointerrors import JointFourierErrorModel
from kr16kin.accuracy.simulate import SimulatedArm, sample_configurations


def fourier_truth(q, coef):
    """Eq. 25 written out independently of the model's design matrix: coef[d] = (K, A (r,6), B (r,6))."""
    out = np.zeros((len(q), 3))
    for d, (K, A, B) in enumerate(coef):
        out[:, d] = K
        for h in range(A.shape[0]):
            for i in range(6):
                out[:, d] += A[h, i] * np.cos((h + 1) * q[:, i]) + B[h, i] * np.sin((h + 1) * q[:, i])
    return out


@pytest.mark.parametrize("r", [1, 3])
def test_fourier_recovers_its_own_coefficients(kr16, r):
    rng = np.random.default_rng(r)
    coef = [(rng.normal(0, 1e-3), rng.normal(0, 1e-4, (r, 6)), rng.normal(0, 1e-4, (r, 6))) for _ in range(3)]
    q = random_q(kr16, 300, seed=1)
    m = FourierErrorModel(kr16, harmonics=r).fit(q, kr16.fk_position_batch(q) + fourier_truth(q, coef))
    names = m.term_names()
    for d, (K, A, B) in enumerate(coef):
        assert abs(m.coefficients[0, d] - K) < 1e-12
        for h in range(r):
            for i in range(6):
                assert abs(m.coefficients[names.index(f"A_{h + 1},{i + 1} cos({h + 1} th{i + 1})"), d] - A[h, i]) < 1e-12
                assert abs(m.coefficients[names.index(f"B_{h + 1},{i + 1} sin({h + 1} th{i + 1})"), d] - B[h, i]) < 1e-12
    q2 = random_q(kr16, 50, seed=2)
    assert np.abs(m.predict(q2) - fourier_truth(q2, coef)).max() < 1e-12


def test_polynomial_recovers_its_own_coefficients(kr16):
    rng = np.random.default_rng(4)
    k = 3
    Qc = rng.normal(0, 1e-3, 3)
    A = rng.normal(0, 1e-4, (k, 6, 3))
    q = random_q(kr16, 300, seed=3)
    err = Qc + sum(q[:, i, None] ** (j + 1) * A[j, i] for j in range(k) for i in range(6))
    m = PolynomialErrorModel(kr16, degree=k).fit(q, kr16.fk_position_batch(q) + err)
    names = m.term_names()
    assert np.abs(m.coefficients[0] - Qc).max() < 1e-11
    for j in range(k):
        for i in range(6):
            assert np.abs(m.coefficients[names.index(f"A_{j + 1},{i + 1} th{i + 1}^{j + 1}")] - A[j, i]).max() < 1e-11


@pytest.mark.parametrize("model", [lambda r: FourierErrorModel(r, 4), lambda r: PolynomialErrorModel(r, 4),
                                   lambda r: FourierErrorModel(r, 2, ridge=1e-3)])
def test_error_free_robot_gives_zero_model(kr16, model):
    q = random_q(kr16, 200, seed=5)
    m = model(kr16).fit(q, kr16.fk_position_batch(q))
    assert np.abs(m.coefficients).max() < 1e-12
    assert np.abs(m.predict(random_q(kr16, 20, seed=6))).max() < 1e-12
    s = m.score(q, kr16.fk_position_batch(q))
    assert s.rms_before < 1e-12 and s.rms_after < 1e-12


def test_too_few_measurements_raise_or_are_regularised(kr16):
    q = random_q(kr16, 30, seed=7)
    p = kr16.fk_position_batch(q) + 1e-4
    with pytest.raises(InputError, match=r"30 measurements for 37 coefficients"):
        FourierErrorModel(kr16, harmonics=3).fit(q, p)
    with pytest.warns(UnderdeterminedFitWarning, match=r"30 measurements for 37 coefficients .* underdetermined"):
        m = FourierErrorModel(kr16, harmonics=3, ridge=1e-6).fit(q, p)  # regularised: allowed, and says so
    assert m.underdetermined
    assert np.abs(m.predict(q) - 1e-4).max() < 1e-5  # the unpenalised constant carries the offset
    q = random_q(kr16, 100, seed=7)
    assert not FourierErrorModel(kr16, harmonics=3, ridge=1e-6).fit(q, kr16.fk_position_batch(q)).underdetermined
    with pytest.raises(InputError, match=r"90 scalar measurements for 95 coefficients"):
        JointFourierErrorModel(kr16, harmonics=9).fit(q[:30], kr16.fk_position_batch(q[:30]))


def test_rank_deficient_campaign_names_the_constant_joint(kr16):
    q = random_q(kr16, 100, seed=8)
    q[:, 5] = 0.3
    with pytest.raises(InputError, match=r"rank .* th6"):
        PolynomialErrorModel(kr16, degree=2).fit(q, kr16.fk_position_batch(q))


def test_bad_inputs(kr16):
    q = random_q(kr16, 50, seed=9)
    with pytest.raises(InputError, match="harmonics"):
        FourierErrorModel(kr16, harmonics=-1)
    with pytest.raises(InputError, match="not fitted"):
        FourierErrorModel(kr16, 1).predict(q)
    with pytest.raises(InputError, match=r"shape \(50, 3\)"):
        FourierErrorModel(kr16, 1).fit(q, np.zeros((49, 3)))
    p = kr16.fk_position_batch(q)
    p[7, 1] = np.nan
    with pytest.raises(InputError, match=r"rows \[7\]"):
        FourierErrorModel(kr16, 1).fit(q, p)


def test_json_round_trip(kr16, tmp_path):
    arm = SimulatedArm.create(seed=3)
    c = arm.campaign(150, seed=1)
    for m in (FourierErrorModel(kr16, 2).fit(c.q, c.positions), PolynomialErrorModel(kr16, 3).fit(c.q, c.positions),
              NullErrorModel(kr16).fit(c.q, c.positions)):
        back = load_model(m.save(tmp_path / f"{m.kind}.json"))
        assert type(back) is type(m)
        q2 = random_q(kr16, 30, seed=10)
        assert np.abs(back.predict_positions(q2) - m.predict_positions(q2)).max() < 1e-15
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "other"}))
    with pytest.raises(InputError, match="not a kr16kin error model"):
        load_model(bad)


def test_cross_validation_finds_the_generating_order(kr16):
    rng = np.random.default_rng(11)
    coef = [(0.0, rng.normal(0, 1e-4, (2, 6)), rng.normal(0, 1e-4, (2, 6))) for _ in range(3)]
    q = random_q(kr16, 400, seed=12)
    p = kr16.fk_position_batch(q) + fourier_truth(q, coef) + rng.normal(0, 1e-6, (400, 3))
    cv = cross_validate(kr16, q, p, kind="fourier", orders=(1, 2, 3, 4))
    assert cv.best == 2
    assert cv.scores[1] > 20 * cv.scores[2]  # r = 1 misses the second harmonic entirely
    assert cv.model.harmonics == 2


def test_paper_models_cannot_represent_geometric_errors():
    """Eq. 25 has no products of joints: on a perturbed geometry it leaves most of the error."""
    arm = SimulatedArm.create(seed=0, transmission_arcsec=(), noise_um=0.0)
    tr, te = arm.campaign(300, seed=1), arm.campaign(300, seed=2)
    s = FourierErrorModel(arm.nominal, 2).fit(tr.q, tr.positions).score(te.q, te.positions)
    assert s.rms_before > 5e-4
    assert 0.4 < s.ratio < 1.0


# ---------------------------------------------------------------- CSV


@pytest.mark.parametrize("deg,mm", [(True, True), (False, False), (True, False)])
def test_csv_round_trip(kr16, tmp_path, deg, mm):
    q = random_q(kr16, 40, seed=13)
    p = kr16.fk_position_batch(q)
    c = read_campaign(write_campaign(tmp_path / "c.csv", q, p, deg=deg, mm=mm, comments=["a comment"]))
    assert np.abs(c.q - q).max() < 1e-13 and np.abs(c.positions - p).max() < 1e-15
    assert c.comments == ("a comment",)
    header = (tmp_path / "c.csv").read_text().splitlines()[1]
    assert header.startswith("q1_deg" if deg else "q1_rad") and header.endswith("z_mm" if mm else "z_m")


def test_csv_rejects_nan_rows_with_line_numbers(tmp_path):
    f = tmp_path / "bad.csv"
    f.write_text("# campaign\n"
                 "x_mm,y_mm,z_mm,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad\n"
                 "1,2,3,0,0,0,0,0,0\n"
                 "1,nan,3,0,0,0,0,0,0\n"
                 "# a comment in the middle\n"
                 "1,2,3,0,0,0,0,0,0\n"
                 "1,2,3,0,0,NaN,0,0,inf\n"
                 "1,2,3,0,0,,0,0,0\n")
    with pytest.raises(InputError) as exc:
        read_campaign(f)
    msg = str(exc.value)
    assert "line 4: NaN/inf in y_mm" in msg
    assert "line 7: NaN/inf in q3_rad, q6_rad" in msg
    assert "line 8: missing or non-numeric" in msg
    assert "line 3" not in msg and "line 6" not in msg


def test_csv_column_order_and_units(tmp_path):
    f = tmp_path / "c.csv"
    f.write_text("id,x_mm,y_mm,z_mm,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n7,1000,0,500,90,0,0,0,0,180\n")
    c = read_campaign(f)
    assert np.allclose(c.q, [[np.pi / 2, 0, 0, 0, 0, np.pi]], atol=1e-15)
    assert np.allclose(c.positions, [[1.0, 0.0, 0.5]], atol=1e-15)
    f.write_text("q1,q2,q3,q4,q5,q6,x,y,z\n0,0,0,0,0,0,1,2,3\n")
    with pytest.raises(InputError, match="q1_deg,.*or q1_rad"):
        read_campaign(f)


# ---------------------------------------------------------------- simulated arm


def test_simulated_arm_is_seeded_and_measures_with_its_noise():
    a, b = SimulatedArm.create(seed=5), SimulatedArm.create(seed=5)
    assert np.array_equal(a.parameters, b.parameters) and np.array_equal(a.transmission, b.transmission)
    assert not np.array_equal(a.parameters, SimulatedArm.create(seed=6).parameters)
    c1, c2 = a.campaign(2000, seed=1), b.campaign(2000, seed=1)
    assert np.array_equal(c1.q, c2.q) and np.array_equal(c1.positions, c2.positions)
    noise = c1.positions - a.true_positions(c1.q)
    assert abs(noise.std() / a.noise - 1) < 0.05
    assert abs(noise.mean()) < 3 * a.noise / np.sqrt(noise.size) * 2
    assert not np.array_equal(c1.q[:10], a.campaign(10, seed=2).q)


def test_simulated_truth_is_the_nominal_arm_at_shifted_joints():
    """With only zero offsets, the truth at readings q is the nominal arm at q + offsets."""
    from kr16kin import Robot
    nominal = Robot.kr16()
    arm = SimulatedArm.create(nominal, seed=2, length_mm=0, tilt_deg=0, transmission_arcsec=(10.0, 4.0), noise_um=0)
    zero = np.array([arm.parameter_dict()[f"joint_a{i}.zero"] for i in range(1, 7)])
    q = sample_configurations(nominal, 100, seed=3)
    expected = nominal.fk_position_batch(q + zero + arm.transmission_error(q))
    assert np.abs(arm.true_positions(q) - expected).max() < 1e-12
    rms, _ = error_stats(arm.true_positions(q) - arm.truth.fk_position_batch(q))
    assert 1e-5 < rms < 2e-4  # arcsecond transmission errors: tens of micrometres at the flange


# ---------------------------------------------------------------- command line


def test_cli_simulate_fit_eval(tmp_path, capsys):
    """simulate -> fit (calibration + Fourier residual) -> eval on a held-out campaign, through files."""
    import json as _json

    from kr16kin import Robot
    from kr16kin.cli import main

    train, test, model, urdf = (tmp_path / n for n in ("train.csv", "test.csv", "m.json", "cal.urdf"))
    assert main(["errormodel", "simulate", "-n", "200", "--seed", "1", "-o", str(train)]) == 0
    assert main(["errormodel", "simulate", "-n", "200", "--seed", "2", "--rad", "--metres", "-o", str(test)]) == 0
    arm = SimulatedArm.create(seed=0)
    c = read_campaign(test)
    expected = arm.campaign(200, seed=2)
    assert np.abs(c.q - expected.q).max() < 1e-14 and np.abs(c.positions - expected.positions).max() < 1e-15
    assert train.read_text().splitlines()[1].startswith("q1_deg") and "z_m\n" in test.read_text()
    assert main(["errormodel", "fit", str(train), "--calibrate", "--model", "fourier", "--harmonics", "1",
                 "-o", str(model), "--urdf-out", str(urdf)]) == 0
    capsys.readouterr()
    assert main(["errormodel", "eval", str(model), str(test), "--json"]) == 0
    d = _json.loads(capsys.readouterr().out)
    before = error_stats(c.positions - arm.nominal.fk_position_batch(c.q))[0] * 1e3
    truth = error_stats(c.positions - arm.true_positions(c.q))[0] * 1e3  # the tracker noise alone
    assert abs(d["before"]["rms_mm"] - before) < 1e-9
    assert d["after"]["rms_mm"] < 0.1 * d["before"]["rms_mm"]
    assert d["after"]["rms_mm"] > truth  # a model cannot beat the noise on held-out data
    # the calibrated URDF is the model's reference robot
    cal, m = Robot.from_urdf(urdf, base="base", tip="tool0"), load_model(model)
    assert np.abs(cal.fk_position_batch(c.q) - m.robot.fk_position_batch(c.q)).max() < 1e-14
    assert main(["errormodel", "eval", str(model), str(test)]) == 0
    out = capsys.readouterr().out
    assert "before" in out and "after" in out and "after/before RMS" in out


def test_cli_errors(tmp_path, capsys):
    from kr16kin.cli import main

    f = tmp_path / "bad.csv"
    f.write_text("q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm\n0,0,0,0,0,0,1,2,3\n0,0,nan,0,0,0,1,2,3\n")
    assert main(["errormodel", "fit", str(f), "-o", str(tmp_path / "m.json")]) == 3  # input file
    assert "line 3: NaN/inf in q3_deg" in capsys.readouterr().err
    f.write_text("q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm\n0,0,0,0,0,0,1,2,3\n")
    assert main(["errormodel", "fit", str(f), "--model", "none", "-o", str(tmp_path / "m.json")]) == 2  # usage
    assert "needs --calibrate" in capsys.readouterr().err
