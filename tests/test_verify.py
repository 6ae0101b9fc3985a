"""Verification: dense FK deviation from the path, and more accuracy points giving less deviation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kr16kin.study.demo import HOME, demo_paths
from kr16kin.errors import InputError
from kr16kin.motion.interpolation import METHODS, interpolate
from kr16kin.motion.tracking import track_path
from kr16kin.motion.verify import path_deviation, verify_trajectory
from kr16kin.study.convergence import COUNTS, convergence


@pytest.fixture(scope="module")
def line(kr16):
    return demo_paths(kr16)["line"]


@pytest.fixture(scope="module")
def study(kr16, line):
    """The deviation of branch 0 of the demo's straight line for 5..81 accuracy points, per method."""
    return convergence(kr16, line, 0, counts=COUNTS, q_start=HOME, samples=1000)


def _row(rows, n, m):
    return next(r for r in rows if r["n"] == n and r["method"] == m)


@pytest.mark.parametrize("method", METHODS)
def test_straight_line_21_points_deviate_less_than_5(study, method):
    five, twenty_one = _row(study, 5, method), _row(study, 21, method)
    assert five["complete"] and twenty_one["complete"] and five["samples"] == 1000
    assert twenty_one["max_position_m"] < 0.1 * five["max_position_m"]
    assert twenty_one["rms_position_m"] < 0.1 * five["rms_position_m"]
    assert twenty_one["max_position_m"] < 1e-6  # under a micrometre with 21 points on 350 mm
    assert five["max_position_m"] > 1e-6  # 5 points really are too few: the comparison is not vacuous


@pytest.mark.parametrize("method", ["cubic", "quintic"])
def test_splines_converge_with_more_points(study, method):
    """Interpolating splines keep converging 5 -> 81 (poly6 cannot: 7 coefficients, see below)."""
    dev = [_row(study, n, method)["max_position_m"] for n in COUNTS]
    assert all(b < a for a, b in zip(dev, dev[1:])), dev
    knots = [_row(study, n, method)["max_knot_position_m"] for n in COUNTS]
    assert max(knots) < 1e-9  # splines pass through every accuracy point


def test_poly6_misses_its_knots_and_stops_converging(study):
    """One degree-6 polynomial per joint: past 7 points it is a least-squares fit, so its knot error
    stops shrinking; what the paper's choice costs is measured, not assumed away."""
    knot = {n: _row(study, n, "poly6")["max_knot_position_m"] for n in COUNTS}
    assert knot[5] < 1e-9  # 5 points: degree 4, interpolating
    assert knot[21] > 1e-9 and knot[81] > 1e-9
    q81 = _row(study, 81, "quintic")["max_position_m"]
    assert _row(study, 81, "poly6")["max_position_m"] > 100 * q81


def test_path_deviation_measures_known_offsets(kr16, line):
    """Configurations solved for targets shifted off the path by known amounts come back as those amounts."""
    s = np.linspace(0.05, 0.95, 7)
    T = line.poses(s)
    d = np.cross(line.p1 - line.p0, [0.0, 0.0, 1.0])
    d /= np.linalg.norm(d)  # perpendicular to the line
    offsets = np.array([0.0, 1e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2])
    angles = np.array([0.0, 1e-4, 1e-3, 0.01, 0.02, 0.05, 0.1])
    axes = Rotation.random(len(s), random_state=4).as_rotvec()
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    Q = []
    for k in range(len(s)):
        Tk = T[k].copy()
        Tk[:3, 3] += offsets[k] * d
        Tk[:3, :3] = Tk[:3, :3] @ Rotation.from_rotvec(angles[k] * axes[k]).as_matrix()
        Q.append(kr16.ik(Tk, q_seed=HOME).solutions[0])
    dev = path_deviation(kr16, line, np.array(Q))
    np.testing.assert_allclose(dev.position, offsets, atol=1e-12)
    np.testing.assert_allclose(dev.orientation, angles, atol=1e-9)
    np.testing.assert_allclose(dev.s, s, atol=1e-12)
    assert dev.max_position == pytest.approx(0.02) and dev.rms_position == pytest.approx(np.sqrt(np.mean(offsets**2)))


def test_verify_trajectory(kr16, line):
    tr = track_path(kr16, line, 11, q_start=HOME).branches[0]
    jt = interpolate(tr.q, "cubic", velocity_limits=kr16.velocity_limits)
    dev = verify_trajectory(kr16, line, jt, 1500)
    assert len(dev.position) == 1500 and len(dev.knot_position) == 11
    assert dev.knot_position.max() < 1e-9 and 1e-9 < dev.max_position < 1e-4
    # the first and last samples are the path's end points
    np.testing.assert_allclose(dev.tcp[[0, -1]], line.positions([0.0, 1.0]), atol=1e-9)
    with pytest.raises(InputError, match="at least 2 samples"):
        verify_trajectory(kr16, line, jt, 1)


def test_bad_input(kr16, line):
    with pytest.raises(InputError, match="branch must be in 0..7"):
        convergence(kr16, line, 8)
    with pytest.raises(InputError, match="unknown interpolation"):
        convergence(kr16, line, 0, methods=["linear"])
    with pytest.raises(InputError, match="integer >= 2"):
        convergence(kr16, line, 0, counts=[1])
    with pytest.raises(InputError, match=r"\(N, 6\)|shape"):
        path_deviation(kr16, line, np.zeros((3, 5)))
