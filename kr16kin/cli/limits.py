"""Limits checked before any work: bounded counts, finite numbers, a memory budget, input files.

* :func:`count` and :func:`number` are argparse types: a count outside its documented range
  or a number that is not finite (``nan``, ``inf``, ``1e999``) is a usage error (exit 2) in
  one line, before anything is imported or allocated.
* :func:`memory_budget` is the ``--max-memory`` default: half the machine's physical memory,
  and at most half of the address-space limit (``ulimit -v``) when one is set;
  :func:`check_memory` refuses an estimate past it, naming the estimate, the budget and the
  option that would reduce it.
* :func:`input_file` checks a file given to a command (:func:`kr16kin.files.check_input_file`:
  a regular file within its kind's size limit; a FIFO or a device is refused, never opened)
  and tags a refusal as an input error (exit 3).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import resource
from collections.abc import Callable

from ..errors import InputError
from ..files import check_input_file
from .exits import InputFileError

__all__ = ["count", "number", "memory_size", "memory_budget", "check_memory", "human_bytes", "input_file"]


def count(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type: an integer in ``[lo, hi]`` (plain ASCII digits)."""

    def parse(text: str) -> int:
        if not re.fullmatch(r"[+-]?[0-9]+", text.strip()):
            raise argparse.ArgumentTypeError(f"expected an integer in {lo}..{hi}, got {text!r}")
        v = int(text)
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"expected an integer in {lo}..{hi}, got {v}")
        return v

    return parse


def number(lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""
    span = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(v) or not (lo < v if lo_open else lo <= v) or v > hi:
            raise argparse.ArgumentTypeError(f"expected a finite number in {span}, got {text}")
        return v

    return parse


_UNITS = {"": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}


def memory_size(text: str) -> int:
    """An argparse type: a size in bytes, ``4G``, ``512M``, ``2GiB``, ``1.5g``, ``3000000``."""
    m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?)\s*([kKmMgGtT]?)(?:i?[bB])?\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"expected a size such as 4G, 512M or 2GiB, got {text!r}")
    v = float(m.group(1)) * _UNITS[m.group(2).lower()]
    if not 2**20 <= v <= 2**50:
        raise argparse.ArgumentTypeError(f"expected a size between 1M and 1P, got {text!r}")
    return int(v)


def memory_budget() -> int:
    """The default ``--max-memory`` [bytes]: half the physical memory, at most half of ``ulimit -v``."""
    try:
        phys = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):  # not POSIX: assume 8 GiB
        phys = 8 * 2**30
    budget = phys // 2
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        budget = min(budget, soft // 2)
    return int(budget)


def human_bytes(n: float) -> str:
    """``1536`` -> ``"1.5 KiB"``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    raise AssertionError  # pragma: no cover


def check_memory(what: str, estimate: float, budget: int, hint: str) -> None:
    """Refuse ``estimate`` bytes past ``budget``.

    Raises:
        InputError: the estimate is over the budget (the message names both and ``hint``).
    """
    if estimate > budget:
        raise InputError(f"{what} needs about {human_bytes(estimate)} of memory, over the limit of "
                         f"{human_bytes(budget)} (--max-memory; default half the machine's memory): {hint}")


def input_file(path: str, *, kind: str = "default", what: str = "input file", max_bytes: int | None = None) -> str:
    """``path`` if it names a regular file within its kind's size limit (module doc).

    Raises:
        InputFileError: missing, a folder, a FIFO, a device, unreadable or too large (exit 3).
    """
    try:
        check_input_file(path, kind=kind, what=what, max_bytes=max_bytes)
    except InputError as exc:
        raise InputFileError(str(exc)) from None
    return path
