"""Geometric parameters, identifiability, calibration and the calibrated robot's URDF."""

from __future__ import annotations

import numpy as np
import pytest
import yourdfpy
from conftest import random_q

from kr16kin import InputError, Robot
from kr16kin.accuracy.calibration import calibrate, identifiable_parameters, write_urdf
from kr16kin.accuracy.compensation import compensated_ik
from kr16kin.accuracy.errormodel import FourierErrorModel, error_stats, load_model
from kr16kin.accuracy.jointerrors import JointFourierErrorModel
from kr16kin.accuracy.kinparams import ParametricChain, perturbed_robot
from kr16kin.poses import orientation_distance
from kr16kin.accuracy.simulate import SimulatedArm, sample_configurations


@pytest.fixture(scope="module")
def chain(kr16):
    return ParametricChain(kr16)


def test_parametric_fk_matches_robot_and_perturbed_urdf(kr16, chain):
    q = random_q(kr16, 300, seed=1)
    assert np.abs(chain.positions(q) - kr16.fk_position_batch(q)).max() < 1e-13
    x = np.random.default_rng(2).normal(0, 1e-3, chain.size)
    assert np.abs(chain.positions(q, x) - perturbed_robot(chain, x).fk_position_batch(q)).max() < 1e-13


def test_identification_jacobian_matches_finite_differences(kr16, chain):
    q = random_q(kr16, 40, seed=3)
    J = chain.jacobian(q)
    h = 1e-6
    for k in range(chain.size):
        e = np.zeros(chain.size)
        e[k] = h
        fd = (chain.positions(q, e) - chain.positions(q, -e)) / (2 * h)
        assert np.abs(J[:, :, k] - fd).max() < 1e-8, chain.names[k]


def test_zero_offset_is_a_shift_of_the_joint_reading(kr16, chain):
    q = random_q(kr16, 50, seed=4)
    for i in range(6):
        r = perturbed_robot(chain, {f"joint_a{i + 1}.zero": 0.01})
        dq = np.zeros(6)
        dq[i] = 0.01
        assert np.abs(r.fk(q) - kr16.fk(q + dq)).max() < 1e-13
        assert np.array_equal(r.lower, kr16.lower)  # limits keep meaning controller readings


def test_calibrated_urdf_round_trip_and_yourdfpy(kr16, chain, tmp_path):
    x = np.random.default_rng(5).normal(0, 1e-3, chain.size)
    r = perturbed_robot(chain, x)
    path = write_urdf(r, tmp_path / "cal.urdf")
    back = Robot.from_urdf(path, base="base", tip="tool0")
    q = random_q(kr16, 100, seed=6)
    assert np.abs(back.fk(q) - r.fk(q)).max() < 1e-14
    ydf = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
    for qq in q[:20]:
        ydf.update_cfg(dict(zip(kr16.joint_names, qq)))
        assert np.abs(ydf.get_transform("tool0", "base") - r.fk(qq)).max() < 1e-12


def test_identifiability_of_the_kr16_with_position_measurements(kr16, chain):
    q = sample_configurations(kr16, 100, seed=7)
    ident = identifiable_parameters(chain, q)
    assert ident.rank == len(ident.identifiable) == 25
    # a rotation of the tip frame cannot move its origin; tool0 lies on the A6 axis, so a zero
    # offset of A6 does not move it either; a translation along A6 equals one along the tip's x
    for n in ("joint_a6-tool0.rx", "joint_a6-tool0.ry", "joint_a6-tool0.rz", "joint_a6.zero", "joint_a6-tool0.x"):
        assert n in ident.not_identifiable
    assert all(f"joint_a{i}.zero" in ident.identifiable for i in range(1, 6))
    # a measured point off the A6 axis makes the A6 zero offset identifiable
    off = ParametricChain(kr16.with_tool(np.array([[1, 0, 0, 0.05], [0, 1, 0, 0.02], [0, 0, 1, 0.1], [0, 0, 0, 1.0]])))
    assert "joint_a6.zero" in identifiable_parameters(off, q).identifiable


def test_calibration_recovers_identifiable_parameters_exactly(kr16, chain):
    q = sample_configurations(kr16, 120, seed=8)
    ident = identifiable_parameters(chain, q)
    rng = np.random.default_rng(9)
    truth = {n: rng.normal(0, 3e-4) for n in ident.identifiable}
    measured = perturbed_robot(chain, truth).fk_position_batch(q)
    res = calibrate(kr16, q, measured)
    for n, v in truth.items():
        assert abs(res.parameters[n] - v) < 1e-10, n
    assert all(res.parameters[n] == 0.0 for n in ident.not_identifiable)
    q2 = sample_configurations(kr16, 100, seed=10)
    assert np.abs(res.robot.fk_position_batch(q2) - perturbed_robot(chain, truth).fk_position_batch(q2)).max() < 1e-10


def test_calibration_on_a_noisy_arm_predicts_held_out_measurements_at_noise_level():
    arm = SimulatedArm.create(seed=0, transmission_arcsec=())
    train, test = arm.campaign(200, seed=1), arm.campaign(300, seed=2)
    res = calibrate(arm.nominal, train.q, train.positions)
    before, _ = error_stats(test.positions - arm.nominal.fk_position_batch(test.q))
    after, _ = error_stats(test.positions - res.robot.fk_position_batch(test.q))
    noise_rms = np.sqrt(3) * arm.noise  # RMS of the norm of 3-axis noise
    assert before > 50 * noise_rms
    assert after < 1.15 * noise_rms
    # against the noise-free truth the calibrated geometry is far better than the noise
    geo, _ = error_stats(arm.truth.fk_position_batch(test.q) - res.robot.fk_position_batch(test.q))
    assert geo < 0.5 * noise_rms
    # The truth also moved non-identifiable parameters, whose effect the identified ones absorb:
    # to first order the identified vector is x_kept + C x_other, C = lstsq(J_kept, J_other).
    chain = ParametricChain(arm.nominal)
    kept = [chain.index(n) for n in res.identifiability.identifiable]
    other = [chain.index(n) for n in res.identifiability.not_identifiable]
    J = chain.jacobian(train.q).reshape(-1, chain.size)
    expected = arm.parameters[kept] + np.linalg.lstsq(J[:, kept], J[:, other] @ arm.parameters[other], rcond=None)[0]
    got = np.array([res.parameters[n] for n in res.identifiability.identifiable])
    se = np.array([res.std_errors[n] for n in res.identifiability.identifiable])
    assert np.all(np.abs(got - expected) < 5 * se + 1e-7)


def test_calibration_then_fourier_residual_on_a_full_arm():
    arm = SimulatedArm.create(seed=1)
    train, test = arm.campaign(300, seed=3), arm.campaign(300, seed=4)
    res = calibrate(arm.nominal, train.q, train.positions)
    fm = FourierErrorModel(res.robot, harmonics=2).fit(train.q, train.positions)
    s = fm.score(test.q, test.positions, before=arm.nominal)
    assert s.rms_after < 0.1 * s.rms_before
    assert s.rms_after <= error_stats(test.positions - res.robot.fk_position_batch(test.q))[0]


def test_calibration_input_errors(kr16):
    q = sample_configurations(kr16, 5, seed=11)
    with pytest.raises(InputError, match=r"5 measurements \(3 equations each\) identify 15 of the 25"):
        calibrate(kr16, q, kr16.fk_position_batch(q))
    q = sample_configurations(kr16, 60, seed=11)
    q[:, 1] = -1.2  # A2 never moves
    with pytest.raises(InputError, match=r"not: .*joint_a2"):
        calibrate(kr16, q, kr16.fk_position_batch(q))
    q = sample_configurations(kr16, 50, seed=11)
    with pytest.raises(InputError, match="unknown geometric parameter 'joint_a9.x'"):
        calibrate(kr16, q, kr16.fk_position_batch(q), fix=("joint_a9.x",))


# ---------------------------------------------------------------- joint-space cyclic errors


def test_joint_fourier_model_recovers_transmission_errors(kr16):
    """Data made by the simulator's own transmission form (no geometry error, no noise)."""
    arm = SimulatedArm.create(kr16, seed=4, length_mm=0, zero_deg=0, tilt_deg=0, transmission_arcsec=(10.0, 5.0),
                              noise_um=0)
    c = arm.campaign(300, seed=5)
    m = JointFourierErrorModel(kr16, harmonics=2).fit(c.q, c.positions)
    assert m.joints == [1, 2, 3, 4, 5]  # tool0 lies on the A6 axis: A6 errors are invisible
    coef = m.coefficients.reshape(5, 5)  # per joint: c, cos 1, cos 2, sin 1, sin 2
    truth = arm.transmission[:5]  # (joint, harmonic, [sin, cos])
    # the model is first order in the error, the simulator exact: agreement to ~1e-3 relative
    tol = 1e-3 * np.abs(truth).max()
    assert np.abs(coef[:, 0]).max() < tol
    assert np.abs(coef[:, 1:3] - truth[:, :, 1]).max() < tol
    assert np.abs(coef[:, 3:5] - truth[:, :, 0]).max() < tol
    q2 = sample_configurations(kr16, 50, seed=6)
    assert np.abs(m.joint_errors(q2)[:, :5] - arm.transmission_error(q2)[:, :5]).max() < tol


def test_joint_fourier_json_round_trip(kr16, tmp_path):
    arm = SimulatedArm.create(kr16, seed=4)
    c = arm.campaign(200, seed=5)
    m = JointFourierErrorModel(kr16, harmonics=2, constant=False).fit(c.q, c.positions)
    back = load_model(m.save(tmp_path / "jf.json"))
    assert isinstance(back, JointFourierErrorModel) and back.constant is False and back.joints == m.joints
    assert np.abs(back.predict(c.q) - m.predict(c.q)).max() < 1e-15


def test_joint_calibration_reaches_the_noise_floor():
    arm = SimulatedArm.create(seed=0)
    train, test = arm.campaign(250, seed=1), arm.campaign(300, seed=2)
    geo = calibrate(arm.nominal, train.q, train.positions)
    res = calibrate(arm.nominal, train.q, train.positions, harmonics=3)
    noise_rms = np.sqrt(3) * arm.noise
    s = res.model.score(test.q, test.positions, before=arm.nominal)
    assert s.rms_after < 1.15 * noise_rms < 0.03 * s.rms_before
    # geometry alone leaves the transmission errors
    assert error_stats(test.positions - geo.robot.fk_position_batch(test.q))[0] > 2 * noise_rms
    # against the noise-free truth
    assert error_stats(arm.true_positions(test.q) - res.model.predict_positions(test.q))[0] < 0.5 * noise_rms


# ---------------------------------------------------------------- compensation


def test_compensated_ik_with_a_paper_model_solves_every_branch(kr16):
    rng = np.random.default_rng(20)
    m = FourierErrorModel(kr16, harmonics=2)
    m.coefficients = rng.normal(0, 3e-4, (m.n_terms, 3))
    T = kr16.fk(np.array([0.3, -1.2, 1.1, 0.4, 0.7, -0.2]))
    plain = kr16.ik(T)
    res = compensated_ik(kr16, T, m)
    assert res.success and len(res) == len(plain) >= 8
    assert sorted(b.name for b in res.branches) == sorted(b.name for b in plain.branches)
    P = kr16.fk_position_batch(res.solutions) + m.predict(res.solutions)  # the predicted real TCP
    assert np.abs(P - T[:3, 3]).max() < 1e-11
    assert np.all(orientation_distance(kr16.fk(res.solutions), T) < 1e-11)
    assert np.allclose(res.info["corrected_targets"][:, :3, 3], T[:3, 3] - m.predict(res.solutions), atol=1e-15)
    assert not np.allclose(res.solutions, plain.solutions, atol=1e-6)  # it did move


def test_compensated_ik_on_a_calibrated_arm_puts_the_real_tcp_on_target():
    arm = SimulatedArm.create(seed=0)
    train = arm.campaign(250, seed=1)
    cal = calibrate(arm.nominal, train.q, train.positions, harmonics=3)
    # the calibrated arm is within TOL.geometry_loose of the OPW family: its closed form runs on a
    # snapped copy, refined on the calibrated model, and seeds compensated IK without nominal=
    assert cal.robot.family.refined
    with pytest.raises(InputError, match="another robot"):
        compensated_ik(arm.nominal, arm.nominal.fk(np.zeros(6)), cal.model)
    for qt in sample_configurations(arm.nominal, 3, seed=30):
        T = arm.nominal.fk(qt)
        plain = arm.nominal.ik(T)
        res = compensated_ik(cal.robot, T, cal.model, nominal=arm.nominal)
        assert res.success and len(res) == len(plain)
        own = compensated_ik(cal.robot, T, cal.model)  # seeded by the calibrated arm's snapped closed form
        assert len(own) == len(res) and np.abs(own.solutions[:, None] - res.solutions[None]).max(-1).min(1).max() < 1e-8
        assert sorted(b.name for b in res.branches) == sorted(b.name for b in plain.branches)
        before = np.linalg.norm(arm.true_positions(plain.solutions) - T[:3, 3], axis=1)
        after = np.linalg.norm(arm.true_positions(res.solutions) - T[:3, 3], axis=1)
        assert before.min() > 2e-4
        assert after.max() < 1.5e-5  # the model's own error, under the tracker noise
