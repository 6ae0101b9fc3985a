"""kr16kin.joints: the one wrap convention, windings and de-duplication, against brute force.

Oracles: direct enumeration of ``q + 2 pi k`` for k in -4..4 (every in-limit winding of a
joint whose range is under 8 turns is among them), exact values at the convention's edges,
and a pairwise distance matrix for de-duplication.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from kr16kin import InputError
from kr16kin.joints import (TWO_PI, check_q, fold, nearest_winding, turns, unique, unique_indices, windings, wrap,
                            wrapped_difference)

LO = np.radians([-185, -155, -130, -350, -130, -350])
HI = np.radians([185, 35, 154, 350, 130, 350])


def test_wrap_is_half_open_at_minus_pi():
    a = np.array([-np.pi, np.pi, 3 * np.pi, -3 * np.pi, 0.0, 1.0, -1.0, 2 * np.pi + 0.5])
    w = wrap(a)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    assert w[0] == np.pi and w[1] == np.pi and w[4] == 0.0
    assert np.allclose(np.cos(w), np.cos(a)) and np.allclose(np.sin(w), np.sin(a))


def test_fold_and_wrapped_difference():
    rng = np.random.default_rng(0)
    a, start = rng.uniform(-20, 20, 1000), rng.uniform(-5, 5, 1000)
    f = fold(a, start)
    assert np.all(f >= start) and np.all(f < start + TWO_PI)
    assert np.allclose(np.round((f - a) / TWO_PI), (f - a) / TWO_PI, atol=1e-9)
    b = rng.uniform(-20, 20, 1000)
    d = wrapped_difference(a, b)
    brute = np.min([np.abs(a - b + TWO_PI * k) for k in range(-8, 9)], axis=0)
    assert np.allclose(d, brute, atol=1e-12)


def test_windings_are_every_in_limit_representative():
    rng = np.random.default_rng(1)
    Q = rng.uniform(-2 * np.pi, 2 * np.pi, (50, 6))
    got = windings(Q, LO, HI)
    expect = []
    for q in Q:
        per_joint = [[q[i] + TWO_PI * k for k in range(-4, 5) if LO[i] <= q[i] + TWO_PI * k <= HI[i]]
                     for i in range(6)]
        expect += list(itertools.product(*per_joint))
    assert got.shape == (len(expect), 6) and np.array_equal(got, np.array(expect).reshape(-1, 6))
    k_lo, k_hi = turns(Q, LO, HI)
    assert np.array_equal(np.prod(np.maximum(k_hi - k_lo + 1, 0), axis=1).sum(), len(expect))


def test_nearest_winding():
    rng = np.random.default_rng(2)
    for _ in range(200):
        q, ref = rng.uniform(-7, 7, 6), rng.uniform(LO, HI)
        w = nearest_winding(q, ref, LO, HI)
        options = [[q[i] + TWO_PI * k for k in range(-4, 5) if LO[i] <= q[i] + TWO_PI * k <= HI[i]] for i in range(6)]
        if any(not o for o in options):
            assert w is None
            continue
        best = [min(o, key=lambda x: abs(x - ref[i])) for i, o in enumerate(options)]
        assert np.allclose(w, best, atol=1e-12)
    # the tolerance lets a joint a hair outside its limit count as at it
    q = HI + 1e-10
    assert nearest_winding(q, HI, LO, HI) is None or np.all(nearest_winding(q, HI, LO, HI) <= HI)
    assert nearest_winding(q, HI, LO, HI, tol=1e-9) is not None


def test_unique_keeps_the_first_of_each_group():
    rng = np.random.default_rng(3)
    base = rng.uniform(-3, 3, (10, 6))
    Q = np.concatenate([base, base + rng.uniform(-1e-8, 1e-8, base.shape), base[:3]])[rng.permutation(23)]
    keep = unique_indices(Q, 1e-7)
    D = np.abs(Q[:, None] - Q[None]).max(-1)
    brute = [i for i in range(len(Q)) if not any(D[i, j] <= 1e-7 for j in range(i))]
    assert keep == brute and len(keep) == 10 and np.array_equal(unique(Q, 1e-7), Q[brute])


def test_check_q():
    assert check_q([0, 1, 2, 3, 4, 5]).shape == (6,)
    assert check_q(np.zeros((3, 6))).shape == (3, 6)
    bad = np.zeros((3, 6))
    bad[1, 2] = np.nan
    with pytest.raises(InputError, match=r"q\[1, 2\] = nan"):
        check_q(bad)
    with pytest.raises(InputError, match=r"shape \(6,\) or \(N, 6\), got \(5,\)"):
        check_q(np.zeros(5))
    with pytest.raises(InputError, match=r"array of 6 joint values"):
        check_q({"a": 1})
