"""The general 6R solver's labels and windings in Python: :class:`GeneralBranch` (the label of a
solution on an arm without shoulder/elbow/wrist branches) and :func:`windings` (every in-limit
``q + 2 pi k``, for the poses the compiled :func:`.kernels.windings` leaves: a joint with several)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...tolerances import TOL
from ..result import Branch

__all__ = ["GeneralBranch", "windings"]

_TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class GeneralBranch(Branch):
    """The label of a solution of an arm with no shoulder/elbow/wrist branches: an index and the Turn.

    ``shoulder``, ``elbow``, ``wrist`` and ``status`` are None; ``number`` is the index of the raw
    solution (sorted by its angles in (-pi, pi]); ``turn`` bit i-1 is set when joint i < 0.
    """

    number: int = 0

    @property
    def index(self) -> int:
        return self.number

    @property
    def name(self) -> str:
        return f"solution {self.number}"

    def __str__(self) -> str:
        return f"#{self.number} T={self.turn} (B{self.turn:06b})"


def windings(Q: NDArray, lo: NDArray, hi: NDArray, limits: bool) -> tuple[NDArray, NDArray, bool]:
    """Every in-limit ``q + 2 pi k`` of each row of ``Q`` within ``[lo, hi]`` (clipped within
    ``TOL.limit``), the row each came from, and whether any value was clipped; ``Q`` itself
    without ``limits``."""
    tol = TOL.limit
    if not limits or len(Q) == 0:
        return Q, np.arange(len(Q)), False
    first = lo + np.mod(Q - lo + tol, _TWO_PI) - tol  # lowest representative >= lo - tol
    count = np.where(first <= hi + tol, 1 + np.floor((hi + tol - first) / _TWO_PI), 0).astype(int)
    if np.all(count == 1):
        out = np.clip(first, lo, hi)
        return out, np.arange(len(Q)), bool(np.any(out != first))
    rows, src = [], []
    for n in range(len(Q)):
        if np.any(count[n] == 0):
            continue
        opts = [first[n, j] + _TWO_PI * np.arange(count[n, j]) for j in range(6)]
        for c in itertools.product(*opts):
            rows.append(c)
            src.append(n)
    out = np.array(rows, dtype=float).reshape(-1, 6)
    clipped = np.clip(out, lo, hi)
    return clipped, np.array(src, dtype=int), bool(np.any(clipped != out))
