"""Dynamics: RNEA torques against Pinocchio's own M, C, g; payload; forward simulation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kr16kin.dynamics import RATED_PAYLOAD, Payload, joint_torques, rated_payload, model_with_payload, simulate, torque_stats
from kr16kin.errors import InputError
from kr16kin.motion.interpolation import interpolate
from kr16kin.motion.paths import Polyline
from kr16kin.motion.verify import path_deviation

from conftest import random_q


def test_torques_at_rest_equal_generalized_gravity(kr16):
    Q = random_q(kr16, 20, seed=1)
    Z = np.zeros_like(Q)
    for payload in (None, RATED_PAYLOAD):
        tau = joint_torques(kr16, Q, Z, Z, payload=payload)
        model = model_with_payload(kr16, payload)
        data = model.createData()
        g = np.stack([pin.computeGeneralizedGravity(model, data, q) for q in Q])
        np.testing.assert_allclose(tau, g, rtol=1e-12, atol=1e-9)


def test_torques_equal_mass_coriolis_gravity(kr16, rng):
    Q = random_q(kr16, 20, seed=2)
    V = rng.uniform(-2, 2, Q.shape)
    A = rng.uniform(-5, 5, Q.shape)
    tau = joint_torques(kr16, Q, V, A, payload=RATED_PAYLOAD)
    model = model_with_payload(kr16, RATED_PAYLOAD)
    data = model.createData()
    for q, v, a, t in zip(Q, V, A, tau):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, v)
        g = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(t, M @ a + C @ v + g, rtol=1e-10, atol=1e-8)


def test_payload_adds_its_weight_at_the_flange(kr16):
    """A point mass at the flange adds J_v^T m g to the static torques (independent of RNEA)."""
    q = np.array([0.3, -1.2, 1.1, 0.4, 0.9, -0.2])
    m = 12.0
    point = Payload(m)
    extra = joint_torques(kr16, q, np.zeros(6), np.zeros(6), point) - joint_torques(kr16, q, np.zeros(6), np.zeros(6))
    J = kr16.jacobian(q, "base")  # TCP = tool0 (no tool)
    np.testing.assert_allclose(extra, J[:3].T @ np.array([0, 0, m * 9.81]), rtol=1e-9, atol=1e-9)
    assert np.isclose(pin.computeTotalMass(model_with_payload(kr16, RATED_PAYLOAD)),
                      pin.computeTotalMass(kr16.model) + 16.0)


def test_payload_validation():
    with pytest.raises(InputError, match="mass must be a finite number >= 0"):
        Payload(-1.0)
    with pytest.raises(InputError, match="positive semi-definite"):
        Payload(1.0, inertia=-np.eye(3))
    with pytest.raises(InputError, match="symmetric"):
        Payload(1.0, inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(InputError, match="triangle"):
        Payload(1.0, inertia=np.diag([0.01, 0.01, 1.0]))
    with pytest.raises(InputError, match="com"):
        Payload(1.0, com=[0, 0])


def test_bad_shapes(kr16):
    with pytest.raises(InputError, match="same shape"):
        joint_torques(kr16, np.zeros((3, 6)), np.zeros((2, 6)), np.zeros((3, 6)))


def test_torque_stats():
    tau = np.array([[1.0, -3, 0, 0, 0, 0], [-2.0, 1, 0, 0, 0, 0]])
    st = torque_stats(tau, [1.5, 10, 1, 1, 1, 1])
    np.testing.assert_allclose(st.peak[:2], [2, 3])
    np.testing.assert_allclose(st.rms[:2], [np.sqrt(2.5), np.sqrt(5)])
    assert st.exceeds.tolist() == [True] + [False] * 5


def test_forward_simulation_follows_the_path(kr16):
    """Computed torque on ABA: with the exact model the flange stays within 0.1 mm of the commanded
    curve; with the payload mass 10 % off in the controller it stays within 2 mm (PD absorbs it)."""
    q0 = np.array([0.0, -1.4, 1.6, 0.0, 1.2, 0.0])
    q1 = np.array([0.4, -1.2, 1.3, 0.2, 1.0, 0.3])
    Q = q0 + np.linspace(0, 1, 11)[:, None] * (q1 - q0)  # a joint-space segment: follow FK's curve
    tr = interpolate(Q, "quintic", velocity_limits=kr16.velocity_limits, duration=1.5)
    dense = tr.sample(400).q
    path = Polyline(kr16.fk_batch(dense)[:, :3, 3], rotation=np.eye(3))
    sim = simulate(kr16, tr, payload=RATED_PAYLOAD, dt=2e-3)
    assert not sim.saturated
    assert sim.tracking_error.max() < 1e-6
    assert path_deviation(kr16, path, sim.q).max_position < 1e-4
    wrong = Payload(0.9 * RATED_PAYLOAD.mass, RATED_PAYLOAD.com, 0.9 * RATED_PAYLOAD.inertia)
    blind = simulate(kr16, tr, payload=RATED_PAYLOAD, controller_payload=wrong, dt=2e-3)
    d = path_deviation(kr16, path, blind.q).max_position
    assert 1e-6 < d < 2e-3  # a real error, bounded


def test_batch_equals_single_calls_and_threads_validated(kr16, rng):
    Q = random_q(kr16, 5, seed=3)
    V, A = rng.uniform(-1, 1, Q.shape), rng.uniform(-3, 3, Q.shape)
    batch = joint_torques(kr16, Q, V, A, RATED_PAYLOAD)
    single = np.stack([joint_torques(kr16, q, v, a, RATED_PAYLOAD) for q, v, a in zip(Q, V, A)])
    np.testing.assert_allclose(batch, single, rtol=1e-13, atol=1e-10)
    assert joint_torques(kr16, Q[:0], V[:0], A[:0]).shape == (0, 6)
    with pytest.raises(InputError, match="threads must be an integer >= 1, got 0"):
        joint_torques(kr16, Q, V, A, threads=0)


@pytest.mark.parametrize("mass", [0.0, 4.0, 16.0, 23.5])
def test_rated_payload_of_another_mass_is_the_same_solid_cylinder(mass):
    # the rated payload is a solid cylinder r = 0.08 m, h = 0.20 m about flange z, COM 0.10 m along it:
    # at fixed geometry its inertia about the COM is the textbook one for the new mass
    r, h = 0.08, 0.20
    p = rated_payload(mass)
    side = mass * (3 * r * r + h * h) / 12
    assert p.mass == mass and np.allclose(p.com, [0, 0, 0.10])
    assert np.allclose(p.inertia, np.diag([side, side, mass * r * r / 2]), rtol=0, atol=1e-15)


@pytest.mark.parametrize("mass", [-2.0, float("nan"), float("inf"), "16", None])
def test_rated_payload_refuses_a_mass_that_is_not_a_finite_number_at_least_zero(mass):
    with pytest.raises(InputError, match="payload mass must be a finite number >= 0 kg"):
        rated_payload(mass)


def test_cli_plan_refuses_a_negative_payload_before_planning(capsys):
    from kr16kin.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["plan", "--cell", "x.json", "--start", *"0 -90 90 0 90 0".split(), "--goal", *"0 -90 90 0 90 0".split(),
              "--payload-kg", "-2"])
    assert exc.value.code == 2
    assert "--payload-kg: expected a finite number in [0, 1000], got -2" in capsys.readouterr().err
