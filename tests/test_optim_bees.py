"""The Bees Algorithm optimiser on standard test functions with known optima."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kr16kin.errors import InputError
from kr16kin.optim import PRESETS, BeesParameters, minimize


def sphere(X: np.ndarray) -> np.ndarray:
    return (X ** 2).sum(axis=1)


def rosenbrock(X: np.ndarray) -> np.ndarray:
    return (100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2).sum(axis=1)


def rastrigin(X: np.ndarray) -> np.ndarray:
    return 10.0 * X.shape[1] + (X ** 2 - 10.0 * np.cos(2 * np.pi * X)).sum(axis=1)


@pytest.mark.parametrize("func, box, x_star, dims, preset", [
    (sphere, 5.0, 0.0, (2, 4, 6), "default"),
    (rosenbrock, 2.0, 1.0, (2, 3, 4), "default"),
    # multimodal: the preset with more sites and scouts (the IK-tuned default can sit in a
    # local minimum of Rastrigin for the whole budget, e.g. seed 1 in 3-D)
    (rastrigin, 5.12, 0.0, (2, 3), "niching"),
])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reaches_known_optimum(func, box, x_star, dims, preset, seed):
    for d in dims:
        res = minimize(func, [-box] * d, [box] * d, parameters=preset, seed=seed, target=1e-10,
                       max_evaluations=300_000, max_iterations=None)
        assert res.stop_reason == "target", (func.__name__, d, res.f)
        assert res.f <= 1e-10
        np.testing.assert_allclose(res.x, x_star, atol=1e-4)
        assert res.f == pytest.approx(float(func(res.x[None])[0]), abs=0, rel=0)


def test_asymmetric_box_and_history():
    lo, hi = np.array([-1.0, 2.0, -10.0]), np.array([3.0, 5.0, -4.0])
    c = np.array([0.5, 4.0, -7.0])
    res = minimize(lambda X: ((X - c) ** 2).sum(1), lo, hi, seed=3, target=1e-12, max_iterations=2000)
    np.testing.assert_allclose(res.x, c, atol=1e-5)
    h = res.history
    assert len(h) == res.iterations
    assert np.all(np.diff(h) <= 0), "best-so-far must never increase"
    assert h[-1] == res.f


def test_optimum_on_the_boundary_stays_inside():
    res = minimize(lambda X: X.sum(1), [0.0, 0.0], [1.0, 1.0], seed=0, max_iterations=300)
    assert np.all(res.x >= 0) and np.all(res.x <= 1)
    assert res.f < 1e-6


def test_paper_preset_matches_the_paper():
    p = PRESETS["paper"]
    assert (p.n_scouts, p.n_sites, p.n_elite, p.n_elite_recruits, p.n_site_recruits) == (50, 3, 1, 4, 4)
    assert (p.patch, p.stagnation, p.relocation) == (0.02, 3, "eq30")
    # e nep + (m - e) nsp + (n - m)
    assert p.evaluations_per_iteration == 4 + 2 * 4 + 47
    res = minimize(sphere, [-5] * 3, [5] * 3, parameters="paper", seed=0, max_iterations=400)
    assert res.f < 1e-3  # the paper's settings make progress, if slowly


@pytest.mark.parametrize("relocation", ["eq30", "rescout"])
def test_both_relocation_rules_work(relocation):
    p = BeesParameters(relocation=relocation, stagnation=8)
    res = minimize(rastrigin, [-5.12] * 3, [5.12] * 3, parameters=p, seed=5, target=1e-10,
                   max_evaluations=300_000, max_iterations=None)
    assert res.f <= 1e-10


def test_seeded_runs_are_bit_identical_and_seeds_differ():
    kw = dict(seed=42, max_iterations=60)
    a = minimize(rosenbrock, [-2] * 4, [2] * 4, **kw)
    b = minimize(rosenbrock, [-2] * 4, [2] * 4, **kw)
    assert np.array_equal(a.x, b.x) and a.f == b.f
    assert np.array_equal(a.history, b.history) and np.array_equal(a.sites, b.sites)
    c = minimize(rosenbrock, [-2] * 4, [2] * 4, seed=43, max_iterations=60)
    assert not np.array_equal(a.x, c.x)


def test_whole_swarm_in_one_call_and_evaluation_count():
    calls = []

    def f(X):
        calls.append(len(X))
        return sphere(X)

    p = BeesParameters(n_scouts=30, n_sites=4, n_elite=1, n_elite_recruits=7, n_site_recruits=3)
    res = minimize(f, [-1] * 3, [1] * 3, parameters=p, seed=0, max_iterations=10)
    assert len(calls) == res.iterations == 10
    assert sum(calls) == res.evaluations
    assert calls[0] == 30
    assert all(c <= p.evaluations_per_iteration for c in calls[1:])


@pytest.mark.parametrize("func, kw, reason", [
    (rastrigin, dict(max_iterations=5), "max_iterations"),
    (rastrigin, dict(max_evaluations=2000, max_iterations=None), "max_evaluations"),
    (sphere, dict(target=1e-3, max_iterations=None, max_evaluations=10**6), "target"),
    (rastrigin, dict(time_limit=0.05, max_iterations=None), "time_limit"),
])
def test_stop_criteria(func, kw, reason):
    res = minimize(func, [-5.12] * 6, [5.12] * 6, seed=0, **kw)
    assert res.stop_reason == reason
    if reason == "max_evaluations":
        assert res.evaluations <= 2000
    if reason == "max_iterations":
        assert res.iterations == 5
    if reason == "target":
        assert res.f <= 1e-3


def test_initial_points_are_used():
    res = minimize(sphere, [-5] * 3, [5] * 3, seed=0, max_iterations=1, initial=[[0.0, 0.0, 0.0]])
    assert res.f == 0.0


def test_nan_objective_counts_as_worst():
    res = minimize(lambda X: np.where(X[:, 0] > 0, np.nan, sphere(X)), [-1, -1], [1, 1], seed=0, max_iterations=50)
    assert np.isfinite(res.f) and res.x[0] <= 0


def test_result_is_frozen():
    res = minimize(sphere, [-1], [1], seed=0, max_iterations=3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.f = 0.0  # type: ignore[misc]


@pytest.mark.parametrize("kw, name", [
    (dict(n_elite=4, n_sites=3), "n_elite"),
    (dict(n_sites=200), "n_sites"),
    (dict(n_scouts=0, n_sites=0, n_elite=0), "n_scouts"),
    (dict(n_elite_recruits=-1), "n_elite_recruits"),
    (dict(n_site_recruits=2.5), "n_site_recruits"),
    (dict(stagnation=0), "stagnation"),
    (dict(patch=0.0), "patch"),
    (dict(patch=1.5), "patch"),
    (dict(shrink=0.0), "shrink"),
    (dict(shrink=float("nan")), "shrink"),
    (dict(grow=0.5), "grow"),
    (dict(momentum=2.0), "momentum"),
    (dict(weight=-1.0), "weight"),
    (dict(relocation="teleport"), "relocation"),
])
def test_parameter_validation(kw, name):
    with pytest.raises(InputError, match=name):
        BeesParameters(**kw)


def test_preset_validation():
    with pytest.raises(InputError, match="preset"):
        BeesParameters.preset("fast")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="n_bees"):
        BeesParameters.preset("paper", n_bees=3)
    assert BeesParameters.preset("paper", n_scouts=80).n_scouts == 80


@pytest.mark.parametrize("kw, match", [
    (dict(lower=[0, 0], upper=[1]), "same"),
    (dict(lower=[0, 1], upper=[1, 1]), r"lower\[1\]"),
    (dict(lower=[0, -np.inf], upper=[1, 1]), "finite"),
    (dict(max_iterations=0), "max_iterations"),
    (dict(max_iterations=None), "stop criterion"),
    (dict(max_evaluations=10), "max_evaluations"),
    (dict(time_limit=-1.0), "time_limit"),
    (dict(target=float("nan")), "target"),
    (dict(initial=[[0.0, 0.0, 0.0]]), "initial"),
    (dict(parameters=3), "parameters"),
])
def test_call_validation(kw, match):
    args = dict(lower=[-1.0, -1.0], upper=[1.0, 1.0])
    args.update(kw)
    lo, hi = args.pop("lower"), args.pop("upper")
    with pytest.raises(InputError, match=match):
        minimize(sphere, lo, hi, **args)


def test_objective_shape_is_checked():
    with pytest.raises(InputError, match="objective must return"):
        minimize(lambda X: X, [-1, -1], [1, 1], max_iterations=3)


@pytest.mark.parametrize("kw", [dict(n_site_recruits=0), dict(n_elite=0), dict(n_sites=0, n_elite=0),
                                dict(n_elite_recruits=0, n_site_recruits=0)])
def test_degenerate_but_valid_settings_run(kw):
    # no recruits on some sites, no elite sites, or no sites at all (pure random search)
    res = minimize(sphere, [-1] * 3, [1] * 3, parameters=BeesParameters(**kw), seed=0, max_iterations=60)
    assert res.f == pytest.approx(float(sphere(res.x[None])[0]), abs=0)
    assert res.f < 0.05
