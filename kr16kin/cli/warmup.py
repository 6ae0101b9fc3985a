"""``kr16kin warmup``: compile every numba kernel now (once per installation; e.g. in a container build).

Runs :data:`kr16kin.study.warmup.STEPS` (the cold ones compiled in one process per core) and prints
each step's time; a second run only loads the cached kernels.
"""

from __future__ import annotations

import argparse
import os

from ..study.warmup import STEPS, cold_steps, warm_up


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("warmup", help="compile every kernel now (cached on disk: later first uses are fast)")
    p.set_defaults(func=warmup)


def warmup(args: argparse.Namespace) -> int:
    cold = {s.name for s in cold_steps()}
    times = warm_up(workers=os.cpu_count() or 1)  # a cold cache compiled on every core
    for s in STEPS:
        how = "compiled" if s.name in cold else "loaded from the cache"
        print(f"{s.name:<30}{times.get(s.name, 0.0):7.2f} s  {how}")
    print(f"{'total':<30}{sum(times.values()):7.2f} s")
    return 0
