"""The Bees Algorithm (BA) as a plain box-constrained minimiser; it knows nothing of robots.

The algorithm is the standard BA of Pham et al. (2005) in the form of Pham & Castellani,
"The Bees Algorithm: modelling foraging behaviour to solve continuous optimization
problems" (Proc. IMechE C 223, 2009), with the site relocation rule of the KR 16 study
(``reference/paper_bee_algorithm_ik_kr16.md``, Section 6, Eq. 30) as an option.

Parameters (names of the literature in brackets; see :class:`BeesParameters`):

* ``n_scouts`` (n): size of the scout population. The first iteration scatters n scouts
  over the box; every later iteration keeps ``m`` sites and sends ``n - m`` fresh scouts.
* ``n_sites`` (m) selected sites, of which the best ``n_elite`` (e) are elite sites.
* ``n_elite_recruits`` (nep) foragers per elite site, ``n_site_recruits`` (nsp) per other site.
* ``patch`` (ngh): initial neighbourhood half-width of a site, as a fraction of each
  dimension's range (the paper's "patch radius").
* ``shrink``: after an iteration in which no forager improved on its site, that site's
  neighbourhood is multiplied by ``shrink`` (neighbourhood shrinking); an improvement moves
  the site onto the forager and keeps the neighbourhood.
* two step-size adaptations beyond the standard BA (both off in the ``paper`` preset, on in
  ``default``): ``grow`` > 1 multiplies the neighbourhood of an improving site (capped at the
  initial size), and ``momentum`` draws that fraction of a site's recruits along its last
  improving move (``c ~ U[0, 2]`` times it, plus a quarter-size uniform jitter): a pattern
  move that follows the narrow curved valleys of the IK fitness.
* ``stagnation`` (ni, stlim): a site that fails to improve for that many consecutive
  iterations is abandoned (the best point ever seen is kept apart, so nothing is lost) and
  relocated by ``relocation``:

  - ``"eq30"``: the paper's x_new = x_old + w r (e - x_old), r ~ U[0, 1] (one scalar per
    move), e a random elite site other than the abandoned one (the best scout of the
    iteration when there is none), w = ``weight``;
  - ``"rescout"``: Pham & Castellani's rule, a fresh uniform scout.

  A relocated site gets the initial neighbourhood again; its new position is evaluated in
  the next iteration's batch.

One iteration: (1) relocated sites are placed; (2) foragers are drawn uniformly in each
site's neighbourhood (clipped to the box) and ``n - m`` scouts uniformly in the box;
(3) the whole swarm is evaluated in **one** call of the objective ``f(X) -> (P,)`` with
``X`` of shape ``(P, d)``; (4) each site moves to its best forager if better, else
shrinks and counts a stagnant iteration; (5) sites and scouts are ranked together and the
best ``m`` become the sites of the next iteration (elite first). Steps (2), (4) and (5) run as
two compiled (numba) kernels over the sites; the random draws stay with the ``Generator`` in
the order above, so a seed gives the same run as the array form of the same steps.

Stops on the first of: ``max_iterations``, ``target`` (best f <= target), ``max_evaluations``
(an iteration that would exceed it is not started), ``time_limit`` [s] of wall time.
``seed`` makes runs bit-identical (given a deterministic objective). NaN objective values
count as +inf.

Presets (the measurements behind them: ``tools/results/bees_presets.md`` and
``tools/results/bench_bees.md``, from ``tools/bench_bees.py``):

* ``default``: n = 30, m = 4, e = 1, nep = 30, nsp = 15, patch 0.1, shrink 0.5, ni = 10,
  re-scouting, grow 1.2, momentum 0.5: a small swarm and a fast shrink (each iteration costs
  one call of the batch FK, whose fixed cost dominates at this size), the two step-size
  adaptations for the narrow curved valleys of the pose fitness, and re-scouting, which keeps
  the global search unbiased.
* ``paper``: the KR 16 study's settings (50 scouts, 3 sites, 1 elite, 4 recruits, patch 0.02,
  ni = 3, Eq. 30; shrink 0.8 and w = 1, which it does not give).
* ``niching``: more sites and scouts (n = 60, m = 6, e = 2), shrink 0.7, no adaptations: keeps
  several basins alive in one run; the IK plugin's ``all_branches`` mode uses it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields, replace
from typing import Callable, Literal

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..jit import njit

__all__ = ["BeesParameters", "BeesResult", "PRESETS", "Relocation", "StopReason", "minimize"]

Relocation = Literal["eq30", "rescout"]
StopReason = Literal["max_iterations", "target", "max_evaluations", "time_limit"]
PresetName = Literal["default", "paper", "niching"]
Objective = Callable[[NDArray[np.float64]], ArrayLike]


@dataclass(frozen=True)
class BeesParameters:
    """Settings of the Bees Algorithm, validated on construction.

    Raises:
        InputError: a parameter out of range; the message names it and the expected range.
    """

    n_scouts: int = 30  # n
    n_sites: int = 4  # m
    n_elite: int = 1  # e
    n_elite_recruits: int = 30  # nep
    n_site_recruits: int = 15  # nsp
    patch: float = 0.1  # ngh, fraction of each dimension's range
    shrink: float = 0.5  # neighbourhood factor after a stagnant iteration
    grow: float = 1.2  # neighbourhood factor after an improving iteration (1: standard BA)
    momentum: float = 0.5  # fraction of a site's recruits drawn along its last improving move (0: standard BA)
    stagnation: int = 10  # ni: stagnant iterations before a site is abandoned
    relocation: Relocation = "rescout"
    weight: float = 1.0  # w of Eq. 30

    def __post_init__(self) -> None:
        for name in ("n_scouts", "n_sites", "n_elite", "n_elite_recruits", "n_site_recruits", "stagnation"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise InputError(f"{name} must be an integer, got {v!r}")
            if v < 0:
                raise InputError(f"{name} must be >= 0, got {v}")
        if self.n_scouts < 1:
            raise InputError(f"n_scouts must be >= 1, got {self.n_scouts}")
        if not self.n_elite <= self.n_sites <= self.n_scouts:
            raise InputError(f"need n_elite <= n_sites <= n_scouts (e <= m <= n), got n_elite={self.n_elite}, "
                             f"n_sites={self.n_sites}, n_scouts={self.n_scouts}")
        if self.stagnation < 1:
            raise InputError(f"stagnation must be >= 1 iteration, got {self.stagnation}")
        for name, lo, hi, lo_open in (("patch", 0.0, 1.0, True), ("shrink", 0.0, 1.0, True),
                                      ("weight", 0.0, 2.0, False), ("grow", 1.0, 4.0, False),
                                      ("momentum", 0.0, 1.0, False)):
            v = getattr(self, name)
            if not isinstance(v, (int, float, np.floating)) or isinstance(v, bool) or not np.isfinite(v):
                raise InputError(f"{name} must be a finite number, got {v!r}")
            if (v <= lo if lo_open else v < lo) or v > hi:
                raise InputError(f"{name} must be in {'(' if lo_open else '['}{lo}, {hi}], got {v}")
        if self.relocation not in ("eq30", "rescout"):
            raise InputError(f"relocation must be 'eq30' or 'rescout', got {self.relocation!r}")

    @property
    def evaluations_per_iteration(self) -> int:
        """Objective evaluations of one iteration after the first (relocations excluded)."""
        e, m = self.n_elite, self.n_sites
        return e * self.n_elite_recruits + (m - e) * self.n_site_recruits + (self.n_scouts - m)

    @classmethod
    def preset(cls, name: PresetName, **overrides: object) -> BeesParameters:
        """A named preset (``"default"``, ``"paper"``, ``"niching"``), optionally with some fields replaced.

        Raises:
            InputError: unknown preset or field name, or an invalid value.
        """
        if name not in PRESETS:
            raise InputError(f"unknown BA preset {name!r}; expected one of {sorted(PRESETS)}")
        known = {f.name for f in fields(cls)}
        bad = sorted(set(overrides) - known)
        if bad:
            raise InputError(f"unknown BA parameter(s) {bad}; expected some of {sorted(known)}")
        return replace(PRESETS[name], **overrides)  # type: ignore[arg-type]


#: The named presets (see the module docstring for the measurements behind them).
PRESETS: dict[str, BeesParameters] = {
    "paper": BeesParameters(n_scouts=50, n_sites=3, n_elite=1, n_elite_recruits=4, n_site_recruits=4,
                            patch=0.02, shrink=0.8, grow=1.0, momentum=0.0, stagnation=3, relocation="eq30",
                            weight=1.0),
    "default": BeesParameters(),
    # more sites and scouts per iteration, so that one run keeps several basins alive: what the IK
    # plugin's all_branches mode uses by default
    "niching": BeesParameters(n_scouts=60, n_sites=6, n_elite=2, n_elite_recruits=30, n_site_recruits=15,
                              shrink=0.7, grow=1.0, momentum=0.0),
}


@dataclass(frozen=True)
class BeesResult:
    """Outcome of :func:`minimize`.

    Attributes:
        x: ``(d,)`` best point found; f: its objective value.
        iterations: iterations performed (the initial scattering counts as iteration 1).
        evaluations: objective evaluations (rows passed to the objective).
        history: ``(iterations,)`` best f after each iteration (non-increasing).
        stop_reason: which criterion stopped the run.
        sites: ``(m, d)`` the final sites, best first; site_f: ``(m,)`` their values.
        time_s: wall time [s].
    """

    x: NDArray[np.float64]
    f: float
    iterations: int
    evaluations: int
    history: NDArray[np.float64]
    stop_reason: StopReason
    sites: NDArray[np.float64]
    site_f: NDArray[np.float64]
    time_s: float


def _check_box(lower: ArrayLike, upper: ArrayLike) -> tuple[NDArray, NDArray]:
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if lo.ndim != 1 or lo.shape != hi.shape or lo.size == 0:
        raise InputError(f"lower and upper must be 1-D of the same non-zero length, got shapes {lo.shape} "
                         f"and {hi.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise InputError(f"bounds must be finite, got lower={lo}, upper={hi}")
    bad = np.flatnonzero(lo >= hi)
    if bad.size:
        i = int(bad[0])
        raise InputError(f"lower[{i}] = {lo[i]} must be < upper[{i}] = {hi[i]}")
    return lo, hi


def _evaluate(objective: Objective, X: NDArray) -> NDArray[np.float64]:
    f = np.asarray(objective(X), dtype=float)
    if f.shape != (len(X),):
        raise InputError(f"the objective must return shape ({len(X)},) for X of shape {X.shape}, got {f.shape}")
    return np.where(np.isnan(f), np.inf, f) if np.isnan(f).any() else f


def _check_count(name: str, v: int | None) -> None:
    if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1):
        raise InputError(f"{name} must be a positive integer or None, got {v!r}")


@njit(cache=True, error_model="numpy")
def _swarm(X, rnd, nr, nm, sites, patch, step, counts, pending, momentum, lo, width, hi):  # pragma: no cover - compiled
    """The swarm ``X`` of one iteration (step (2)) from ``rnd``, the iteration's uniform
    ``[0, 1)`` draws in the order ``U`` (``nr`` x ``d``), ``c`` (``nm``), scouts.

    Those are the draws of ``U = Generator.uniform(-1, 1, (nr, d))``, ``c = uniform(0, 2, nm)``,
    ``S = uniform(lo, hi, (n - m, d))`` made one after the other (numpy's uniform is
    ``low + (high - low) * u`` on the same stream), computed the same way. Rows ``0 .. nr``:
    each site's recruits, ``site + U * patch``, the first ``ceil(momentum * k)`` of a site's
    ``k`` recruits pattern moves ``(site + c * step) + 0.25 U * patch`` (``c`` consumed in
    order), a relocated (pending) site its own position; clipped to the box. Rows ``nr ..``:
    the scouts ``lo + width * u``. The same floating-point operations, in the same order, as
    the array form ``centres + U * halfw`` / ``centres + c * step + 0.25 * U * halfw``.
    """
    m, d = sites.shape
    row = 0
    jc = nr * d
    for i in range(m):
        k = counts[i]
        nmom = 0
        if momentum > 0.0 and not pending[i]:
            nmom = int(math.ceil(momentum * k))
        for r in range(k):
            if r < nmom:
                c = 0.0 + 2.0 * rnd[jc]
                jc += 1
            for j in range(d):
                u = -1.0 + 2.0 * rnd[row * d + j]
                if pending[i]:
                    x = sites[i, j] + 0.0 * patch[i, j]
                elif r < nmom:
                    x = (sites[i, j] + c * step[i, j]) + (0.25 * u) * patch[i, j]
                else:
                    x = sites[i, j] + u * patch[i, j]
                if x < lo[j]:
                    x = lo[j]
                elif x > hi[j]:
                    x = hi[j]
                X[row, j] = x
            row += 1
    base = nr * d + nm
    for r in range(X.shape[0] - nr):
        for j in range(d):
            X[nr + r, j] = lo[j] + width[j] * rnd[base + r * d + j]
    return row


@njit(cache=True, error_model="numpy")
def _update(X, F, nr, sites, site_f, patch, step, stale, counts, pending, patch0, shrink, grow,
            best):  # pragma: no cover - compiled
    """Steps (4) and (5) in place: each site's local-search outcome, the global best (``best``:
    ``[f, index in X]``, index -1 if unchanged), then sites and scouts (rows ``nr ..`` of ``X``)
    ranked together (stable: a tie keeps the earlier one, sites before scouts), the best ``m``
    kept. Returns the new ``(sites, site_f, patch, stale, step)``."""
    m, d = sites.shape
    P = F.shape[0]
    # (4) local search outcome per site
    start = 0
    for i in range(m):
        k = counts[i]
        gmin = np.inf
        arg = -1
        for r in range(start, start + k):
            if F[r] < gmin:
                gmin = F[r]
                arg = r
        if k > 0 and arg < 0:  # every forager at +inf: the first one (as argmin)
            arg = start
        better = gmin < site_f[i] or pending[i]
        if better:
            for j in range(d):
                step[i, j] = 0.0 if pending[i] else X[arg, j] - sites[i, j]
                sites[i, j] = X[arg, j]
            if grow != 1.0 and not pending[i]:
                for j in range(d):
                    g = patch[i, j] * grow
                    patch[i, j] = g if g < patch0[j] else patch0[j]
            site_f[i] = gmin
            stale[i] = 0
        else:
            for j in range(d):
                patch[i, j] *= shrink
            stale[i] += 1
        pending[i] = False
        start += k
    # global best (first occurrence of the minimum)
    jb = -1
    fb = np.inf
    for r in range(P):
        if F[r] < fb:
            fb = F[r]
            jb = r
    if jb >= 0 and fb < best[0]:
        best[0] = fb
        best[1] = jb
    else:
        best[1] = -1
    # (5) ranking sites with scouts: the first m of a stable sort of [site_f, F[nr:]]
    ns = P - nr
    if m == 0:
        return sites, site_f, patch, stale, step
    allf = np.empty(m + ns)
    allf[:m] = site_f
    allf[m:] = F[nr:]
    # the first m of a stable sort, by selection (m is a handful): each the earliest of the smallest not
    # yet taken; the values hold no NaN (the objective's are +inf); numba's argsort costs seconds to compile
    keep = np.empty(m, np.int64)
    taken = np.zeros(m + ns, np.bool_)
    for t in range(m):
        o = -1
        for r in range(m + ns):
            if not taken[r] and (o < 0 or allf[r] < allf[o]):
                o = r
        keep[t] = o
        taken[o] = True
    new_sites = np.empty((m, d))
    new_f = np.empty(m)
    new_patch = np.empty((m, d))
    new_stale = np.zeros(m, dtype=stale.dtype)
    new_step = np.zeros((m, d))
    for t in range(m):
        o = keep[t]
        new_f[t] = allf[o]
        if o < m:
            for j in range(d):
                new_sites[t, j] = sites[o, j]
                new_patch[t, j] = patch[o, j]
                new_step[t, j] = step[o, j]
            new_stale[t] = stale[o]
        else:
            for j in range(d):
                new_sites[t, j] = X[nr + o - m, j]
                new_patch[t, j] = patch0[j]
    return new_sites, new_f, new_patch, new_stale, new_step


def minimize(
    objective: Objective,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    parameters: BeesParameters | PresetName = "default",
    seed: int | np.random.Generator | None = None,
    max_iterations: int | None = 1000,
    max_evaluations: int | None = None,
    target: float | None = None,
    time_limit: float | None = None,
    initial: ArrayLike | None = None,
) -> BeesResult:
    """Minimise ``objective`` over the box ``[lower, upper]`` with the Bees Algorithm.

    Args:
        objective: ``f(X)`` for ``X`` of shape ``(P, d)`` returning ``(P,)`` values (a whole
            iteration's swarm in one call).
        lower, upper: ``(d,)`` finite bounds, ``lower < upper``.
        parameters: a :class:`BeesParameters` or a preset name (``"default"``, ``"paper"``).
        seed: integer seed or generator; the same seed gives bit-identical runs.
        max_iterations, max_evaluations, target, time_limit: stop criteria (at least one).
        initial: ``(k, d)`` points placed among the first scouts (clipped to the box;
            k <= n_scouts), e.g. a seed configuration.

    Returns:
        A :class:`BeesResult`.

    Raises:
        InputError: invalid bounds, parameters, stop criteria, initial points, or an
            objective returning the wrong shape.
    """
    lo, hi = _check_box(lower, upper)
    d = lo.size
    p = BeesParameters.preset(parameters) if isinstance(parameters, str) else parameters
    if not isinstance(p, BeesParameters):
        raise InputError(f"parameters must be BeesParameters or a preset name, got {type(p).__name__}")
    _check_count("max_iterations", max_iterations)
    _check_count("max_evaluations", max_evaluations)
    if target is not None and not np.isfinite(target):
        raise InputError(f"target must be finite or None, got {target}")
    if time_limit is not None and not (np.isfinite(time_limit) and time_limit > 0):
        raise InputError(f"time_limit must be a positive number of seconds or None, got {time_limit}")
    if max_iterations is None and max_evaluations is None and target is None and time_limit is None:
        raise InputError("give at least one stop criterion (max_iterations, max_evaluations, target, time_limit)")
    if not (seed is None or isinstance(seed, (np.random.Generator, np.random.SeedSequence))
            or (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0)):
        raise InputError(f"seed must be an integer >= 0, a numpy Generator or None, got {seed!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    t0 = time.perf_counter()
    n, m, e = p.n_scouts, p.n_sites, p.n_elite
    width = hi - lo
    patch0 = p.patch * width

    # ---- iteration 1: scatter n scouts
    X = rng.uniform(lo, hi, size=(n, d))
    if initial is not None:
        x0 = np.atleast_2d(np.asarray(initial, dtype=float))
        if x0.ndim != 2 or x0.shape[1] != d or len(x0) > n or not np.all(np.isfinite(x0)):
            raise InputError(f"initial must be finite with shape (k, {d}), k <= n_scouts = {n}; got {x0.shape}")
        X[: len(x0)] = np.clip(x0, lo, hi)
    if max_evaluations is not None and n > max_evaluations:
        raise InputError(f"max_evaluations = {max_evaluations} is below one scattering of n_scouts = {n}")
    F = _evaluate(objective, X)
    evals = n
    order = np.argsort(F, kind="stable")[:m]
    sites, site_f = X[order].copy(), F[order].copy()
    patch = np.tile(patch0, (m, 1))
    stale = np.zeros(m, dtype=int)
    step = np.zeros((m, d))  # last improving move of each site
    pending = np.zeros(m, dtype=bool)  # relocated sites whose new position is not yet evaluated
    ib = int(np.argmin(F))
    best_x, best_f = X[ib].copy(), float(F[ib])
    history = [best_f]
    reason: StopReason | None = None

    k_rec = np.array([p.n_elite_recruits] * e + [p.n_site_recruits] * (m - e), dtype=np.int64)
    n_mom = sum(math.ceil(p.momentum * int(k)) for k in k_rec) if p.momentum > 0 else 0
    n_rec = int(k_rec.sum())
    relocated = False  # whether some site is pending (relocated, not yet evaluated)
    momentum = float(p.momentum)
    best = np.array([best_f, -1.0])
    while True:
        it = len(history)
        if target is not None and best_f <= target:
            reason = "target"
        elif max_iterations is not None and it >= max_iterations:
            reason = "max_iterations"
        elif time_limit is not None and time.perf_counter() - t0 >= time_limit:
            reason = "time_limit"
        if relocated:
            counts = np.where(pending, 1, k_rec)
            nm = sum(math.ceil(p.momentum * int(k)) for k in k_rec[~pending]) if p.momentum > 0 else 0
            nr = int(counts.sum())
        else:
            counts, nm, nr = k_rec, n_mom, n_rec
        batch = nr + (n - m)
        if reason is None and max_evaluations is not None and evals + batch > max_evaluations:
            reason = "max_evaluations"
        if reason is not None:
            break
        # ---- foragers (relocated sites: their one new position) and scouts, from one block of
        # uniform draws: U for every forager row, c for the pattern moves, the scouts
        rnd = rng.random(nr * d + nm + (n - m) * d)
        X = np.empty((batch, d))
        _swarm(X, rnd, nr, nm, sites, patch, step, counts, pending, momentum, lo, width, hi)
        F = _evaluate(objective, X)
        evals += batch
        # ---- local search outcome per site, global best, ranking sites with scouts
        sites, site_f, patch, stale, step = _update(X, F, nr, sites, site_f, patch, step, stale, counts,
                                                    pending, patch0, float(p.shrink), float(p.grow), best)
        if best[1] >= 0:
            best_f = float(best[0])
            best_x = X[int(best[1])].copy()
        # ---- abandonment and relocation (new positions evaluated next iteration)
        gone = np.flatnonzero(stale >= p.stagnation) if stale.size and stale.max() >= p.stagnation else ()
        relocated = len(gone) > 0
        for i in gone:
            if p.relocation == "rescout":
                sites[i] = rng.uniform(lo, hi)
            else:
                FS = F[nr:]
                pool = [k for k in range(e) if k != i and k not in gone]
                elite = sites[pool[int(rng.integers(len(pool)))]] if pool else (
                    X[nr + int(np.argmin(FS))] if len(FS) else rng.uniform(lo, hi))
                sites[i] = np.clip(sites[i] + p.weight * rng.uniform() * (elite - sites[i]), lo, hi)
            site_f[i] = np.inf
            patch[i] = patch0
            stale[i] = 0
            step[i] = 0.0
            pending[i] = True
        history.append(best_f)

    return BeesResult(best_x, best_f, len(history), evals, np.asarray(history), reason, sites.copy(),
                      site_f.copy(), time.perf_counter() - t0)
