"""kr16kin.ik.refine: Newton refinement on the exact chain, against Pinocchio.

Starts perturbed from exact solutions must come back to them (the generating configuration,
residuals by Pinocchio FK under 1e-12); wrist-singular starts converge through the
least-squares step; an unreachable target is reported as not converged, with its reason.
"""

from __future__ import annotations

import numpy as np
import pytest

from kr16kin.errors import InputError
from kr16kin.ik.refine import refine
from kr16kin.poses import orientation_distance, position_distance


def test_perturbed_solutions_return_to_the_generating_configuration(kr16):
    rng = np.random.default_rng(0)
    q = rng.uniform(kr16.lower, kr16.upper, (300, 6))
    T = kr16.fk_batch(q)
    out = refine(kr16, T, q + rng.normal(0, 1e-3, q.shape))
    assert out.converged.all() and out.iterations.max() <= 6
    assert np.abs(out.solutions - q).max() < 1e-9
    F = np.stack([kr16.fk_pinocchio(x) for x in out.solutions])
    assert np.max(position_distance(F, T)) < 1e-12 and np.max(orientation_distance(F, T)) < 1e-12
    np.testing.assert_allclose(out.position_residuals, position_distance(F, T), atol=1e-14)
    assert out.reasons() == [""] * len(q)


def test_wrist_singular_start_converges(kr16):
    q = np.array([0.3, -1.2, 1.0, 0.5, 0.0, 0.2])  # A5 = 0: J is singular
    T = kr16.fk(q)
    out = refine(kr16, T, q + 2e-3)
    assert out.converged[0] and out.position_residuals[0] < 1e-12 and out.orientation_residuals[0] < 1e-12
    assert abs(out.solutions[0, 4]) < 1e-6  # still at the singularity; A4 + A6 is what is determined
    assert abs(out.solutions[0, 3] + out.solutions[0, 5] - (q[3] + q[5])) < 1e-6


def test_unreachable_target_is_not_converged_with_a_reason(kr16):
    T = kr16.fk(np.zeros(6))
    T[:3, 3] = (3.0, 0.0, 0.5)
    out = refine(kr16, T, np.zeros(6), max_iterations=8)
    assert not out.converged[0] and out.iterations[0] == 8
    assert out.position_residuals[0] > 0.5
    assert "did not converge" in out.reasons()[0] and "after 8 steps" in out.reasons()[0]


def test_one_target_per_row_and_bad_input(kr16):
    q = np.random.default_rng(1).uniform(kr16.lower, kr16.upper, (4, 6))
    out = refine(kr16, kr16.fk_batch(q), q + 1e-4)
    assert out.converged.all()
    with pytest.raises(InputError, match=r"\(K, 6\)"):
        refine(kr16, np.eye(4), np.zeros(5))
    with pytest.raises(InputError, match="NaN"):
        refine(kr16, np.eye(4), np.full(6, np.nan))
    with pytest.raises(InputError, match="K = 2"):
        refine(kr16, np.stack([np.eye(4)] * 3), np.zeros((2, 6)))
    with pytest.raises(InputError, match="max_iterations"):
        refine(kr16, np.eye(4), np.zeros(6), max_iterations=0)
