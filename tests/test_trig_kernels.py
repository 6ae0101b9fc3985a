"""The compiled kernels' own trigonometry against numpy's (libm): :func:`sincos` and :func:`atan2`
of :mod:`kr16kin.ik.chain_kernels`, which every closed-form kernel, the residual FK and the
Newton refinement use instead of libm's for speed.

The claims of their docstrings, checked on random arguments and on the places where such
approximations go wrong: range-reduction boundaries, octant boundaries, tiny and huge
ratios, signed zeros, NaN.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from kr16kin.ik.chain_kernels import atan2, atan2_lanes, sincos
from kr16kin.jit import njit


@njit
def _atan2_all(y, x, out):  # pragma: no cover - compiled
    for i in range(y.size):
        out[i] = atan2(y[i], x[i])


@njit
def _atan2_lanes_rows(y, x, out):  # pragma: no cover - compiled
    for r in range(y.shape[0]):  # rows of 20 lanes, as the OPW kernel calls it
        atan2_lanes(y[r], x[r], out[r], y.shape[1])


@njit
def _sincos_all(x, s, c):  # pragma: no cover - compiled
    for i in range(x.size):
        s[i], c[i] = sincos(x[i])


def _atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    y, x = np.broadcast_arrays(np.asarray(y, float), np.asarray(x, float))
    out = np.empty(y.size)
    _atan2_all(np.ascontiguousarray(y).ravel(), np.ascontiguousarray(x).ravel(), out)
    return out


def _ulps(a: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return np.abs(a - ref) / np.spacing(np.maximum(np.abs(ref), np.finfo(float).tiny))


def test_atan2_within_3_ulp_of_libm_everywhere():
    rng = np.random.default_rng(0)
    n = 200_000
    cases = [
        (rng.normal(size=n), rng.normal(size=n)),  # every octant
        (rng.normal(size=n) * 1e-9, np.abs(rng.normal(size=n))),  # near 0
        (rng.normal(size=n) * 1e-9, -np.abs(rng.normal(size=n))),  # near +-pi
        (np.ones(n), rng.normal(size=n) * 1e-9),  # near pi/2
        (np.ones(n), (1 + rng.normal(size=n) * 1e-9) / np.tan(np.pi / 8)),  # the reduction's switch
        (np.ones(n), 1 + rng.normal(size=n) * 1e-9),  # the octant boundary |y| = |x|
        (-np.ones(n), -(1 + rng.normal(size=n) * 1e-9)),
        (rng.normal(size=n) * 1e150, rng.normal(size=n) * 1e-150),  # huge ratios
        (rng.normal(size=n) * 1e-300, rng.normal(size=n) * 1e-300),  # tiny arguments
    ]
    for y, x in cases:
        a, ref = _atan2(y, x), np.arctan2(y, x)
        assert _ulps(a, ref).max() <= 3.0
        assert np.abs(a - ref).max() <= 4.5e-16
        assert (np.abs(a) <= np.pi).all()


@pytest.mark.parametrize("y", [0.0, -0.0, 1.0, -1.0, 1e-300, -5e-324])
@pytest.mark.parametrize("x", [0.0, -0.0, 1.0, -1.0, 1e-300, -5e-324])
def test_atan2_special_values_are_libms(y, x):
    a, ref = _atan2(y, x)[0], math.atan2(y, x)
    assert abs(a - ref) <= 2.3e-16 and math.copysign(1.0, a) == math.copysign(1.0, ref)


def test_atan2_nan_in_nan_out():
    nan = float("nan")
    out = _atan2([nan, nan, 1.0, 0.0, nan], [1.0, 0.0, nan, nan, nan])
    assert np.isnan(out).all()


def test_atan2_lanes_is_atan2_lane_by_lane():
    """The SIMD loop the OPW kernel reads its angles with gives the scalar function's values,
    bit for bit (the same arithmetic), on every octant and the special values."""
    rng = np.random.default_rng(2)
    y, x = rng.normal(size=(5000, 20)), rng.normal(size=(5000, 20))
    y[0, :6], x[0, :6] = [0.0, -0.0, 0.0, -0.0, 1.0, 1.0], [0.0, 0.0, -0.0, -0.0, 1.0, -1.0]
    y[1, :3], x[1, :3] = [1.0, -1.0, 1.0], [1.0 / np.tan(np.pi / 8), -1.0, 1e-300]
    out = np.empty_like(y)
    _atan2_lanes_rows(y, x, out)
    np.testing.assert_array_equal(out, _atan2(y.ravel(), x.ravel()).reshape(y.shape))
    assert _ulps(out, np.arctan2(y, x)).max() <= 3.0
    assert (np.signbit(out[0, :4]) == np.signbit(np.arctan2(y[0, :4], x[0, :4]))).all()


def test_sincos_within_2_3e_16_of_libm_on_ten_radians():
    rng = np.random.default_rng(1)
    k = np.arange(-7, 8)
    x = np.concatenate([
        rng.uniform(-10, 10, 200_000),
        (k[:, None] * np.pi / 4 + rng.normal(0, 1e-9, (15, 1000))).ravel(),  # the reduction's boundaries
        k * np.pi / 2, [0.0, -0.0, 1e-300, -1e-300],
    ])
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos_all(x, s, c)
    assert np.abs(s - np.sin(x)).max() <= 2.3e-16
    assert np.abs(c - np.cos(x)).max() <= 2.3e-16
    assert np.abs(s * s + c * c - 1.0).max() <= 4.5e-16
