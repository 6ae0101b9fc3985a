"""Generic optimisers (no robot inside): the Bees Algorithm on a box.

``minimize(f, lower, upper, parameters="default"|"paper"|BeesParameters(...), seed=...)``
minimises a vectorised objective ``f((P, d)) -> (P,)``; see :mod:`kr16kin.optim.bees`.
"""

from __future__ import annotations

from .bees import PRESETS, BeesParameters, BeesResult, minimize

__all__ = ["PRESETS", "BeesParameters", "BeesResult", "minimize"]
