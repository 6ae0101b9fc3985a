"""Joint vectors: validation, the one wrap convention, windings and de-duplication.

Every module that checks, wraps, winds or merges joint configurations calls this one.

Conventions (radians throughout):

* a configuration is ``(dof,)``, a batch ``(N, dof)``; :func:`check_q` validates both;
* :func:`wrap` maps an angle to the half-open interval ``(-pi, pi]`` (``-pi`` becomes ``pi``);
  :func:`fold` to a window ``[start, start + 2 pi)`` of one's choosing;
* a *winding* of ``q`` is ``q + 2 pi k`` with ``k`` integer per joint; :func:`turns` gives the
  range of ``k`` that keeps a joint inside ``[lower - tol, upper + tol]``; :func:`windings` lists
  every in-limit winding of a set of configurations and :func:`nearest_winding` picks the one
  nearest a reference (path tracking, so that A4/A6 never jump by a turn);
* a joint trajectory sampled in time is a :class:`SampledTrajectory` (the interpolators' and
  the simulator's common result);
* two configurations are *the same solution* when they differ by at most ``tol`` on every
  joint (max norm): :func:`unique`; :func:`wrapped_difference` is the per-joint distance
  modulo one turn, for joints whose range exceeds it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, short_repr

__all__ = ["TWO_PI", "check_q", "wrap", "fold", "wrapped_difference", "turns", "nearest_winding", "windings",
           "unique", "unique_indices", "SampledTrajectory"]

TWO_PI = 2.0 * np.pi


def check_q(q: ArrayLike, dof: int = 6, what: str = "q") -> NDArray[np.float64]:
    """Return ``q`` as a float array of shape ``(dof,)`` or ``(N, dof)``.

    Raises:
        InputError: not numeric, wrong shape, or NaN/inf (the message names the first bad entry).
    """
    try:
        a: NDArray[np.float64] = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be an array of {dof} joint values [rad], got {short_repr(q)}") from None
    if a.ndim not in (1, 2) or a.shape[-1] != dof:
        raise InputError(f"{what} must have shape ({dof},) or (N, {dof}), got {a.shape}")
    bad = ~np.isfinite(a)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(f"{what}{list(idx)} = {a[idx]}: joint values must be finite")
    return a


def wrap(a: ArrayLike) -> NDArray[np.float64]:
    """Angles [rad] wrapped to ``(-pi, pi]``."""
    a = np.asarray(a, dtype=float)
    return np.pi - np.mod(np.pi - a, TWO_PI)


def fold(a: ArrayLike, start: ArrayLike) -> NDArray[np.float64]:
    """The winding of ``a`` in the window ``[start, start + 2 pi)`` (elementwise, broadcast)."""
    a, s = np.asarray(a, dtype=float), np.asarray(start, dtype=float)
    return s + np.mod(a - s, TWO_PI)


def wrapped_difference(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """``|a - b|`` modulo one turn, in ``[0, pi]`` (elementwise, broadcast)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return np.pi - np.abs(np.mod(d, TWO_PI) - np.pi)


def turns(q: ArrayLike, lower: ArrayLike, upper: ArrayLike,
          tol: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(k_lo, k_hi)``: the integers ``k`` with ``q + 2 pi k`` in ``[lower - tol, upper + tol]``.

    Elementwise (``q`` of any shape broadcasting against the limits); the range is empty
    (``k_lo > k_hi``) where a joint has no in-limit winding. The ``k`` are floats holding integers.
    """
    q, lo, hi = np.asarray(q, dtype=float), np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    return np.ceil((lo - tol - q) / TWO_PI), np.floor((hi + tol - q) / TWO_PI)


def nearest_winding(q: ArrayLike, ref: ArrayLike, lower: ArrayLike, upper: ArrayLike,
                    tol: float = 0.0) -> NDArray[np.float64] | None:
    """``q`` with each joint moved by a multiple of 2 pi to lie nearest ``ref`` within the limits.

    Returns None when some joint has no in-limit winding (limits widened by ``tol``).
    """
    q = np.asarray(q, dtype=float)
    k_lo, k_hi = turns(q, lower, upper, tol)
    if np.any(k_lo > k_hi):
        return None
    return q + TWO_PI * np.clip(np.round((np.asarray(ref, dtype=float) - q) / TWO_PI), k_lo, k_hi)


def windings(Q: ArrayLike, lower: ArrayLike, upper: ArrayLike, tol: float = 0.0) -> NDArray[np.float64]:
    """Every in-limit winding ``q + 2 pi k`` of every row of ``Q`` ``(K, dof)``, ``(M, dof)``.

    Rows keep their order, each followed by its windings in increasing ``k`` (last joint
    fastest); a row with a joint that has no in-limit winding contributes nothing.
    """
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    dof = Q.shape[-1]
    out: list[tuple[float, ...]] = []
    for q in Q:
        k_lo, k_hi = turns(q, lower, upper, tol)
        options = [[q[i] + TWO_PI * k for k in range(int(k_lo[i]), int(k_hi[i]) + 1)] for i in range(dof)]
        out.extend(itertools.product(*options))
    return np.array(out, dtype=float).reshape(-1, dof)


def unique_indices(Q: ArrayLike, tol: float) -> list[int]:
    """Indices of the rows of ``Q`` ``(K, dof)`` kept by :func:`unique`, in order."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    keep: list[int] = []
    for i, q in enumerate(Q):
        if all(np.max(np.abs(q - Q[k])) > tol for k in keep):
            keep.append(i)
    return keep


def unique(Q: ArrayLike, tol: float) -> NDArray[np.float64]:
    """The rows of ``Q`` ``(K, dof)`` without repeats: a row within ``tol`` [rad] (max over joints)
    of an earlier kept row is dropped; the first of each group is kept, in order."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    return Q[unique_indices(Q, tol)].reshape(-1, Q.shape[-1])


@dataclass(frozen=True)
class SampledTrajectory:
    """A joint trajectory sampled in time: ``t (M,)`` [s], ``q``, ``qd``, ``qdd`` ``(M, 6)``."""

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.t)
