"""KUKA Robot Language (KRL): programs out (:mod:`.krl_write`), files back in (:mod:`.krl_read`), and
programs as joint paths (:mod:`.krl_paths`). This module gathers their API (``from kr16kin.export.krl
import read_krl, build_program, krl_joint_paths``) and keeps :func:`read_positions`, a view on
:func:`read_krl`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..poses import from_kuka
from .krl_paths import KrlPath, krl_joint_paths, read_frames
from .krl_read import KrlData, KrlMotion, decode_krl, extra_bits, read_krl
from .krl_write import (DEF_ACC_CP, KrlProgram, MachineLimits, Motion, build_program, e6pos, read_machine_limits,
                        real, write_program)

__all__ = ["DEF_ACC_CP", "KrlData", "KrlMotion", "KrlPath", "KrlProgram", "MachineLimits", "Motion", "build_program",
           "decode_krl", "e6pos", "extra_bits", "krl_joint_paths", "pose_of", "read_frames", "read_krl",
           "read_machine_limits", "read_positions", "real", "write_program"]

_POS_KEYS = ("X", "Y", "Z", "A", "B", "C")


def read_positions(path: str | Path, *, frames: bool = False, strict: bool = False) -> dict[str, dict[str, Any]]:
    """The positions of a KRL file (:func:`read_krl`'s ``points``, plus its ``frames`` with ``frames=True``).

    Returns:
        Point name -> ``{X, Y, Z, A, B, C, S, T}`` (floats [mm, deg]; S, T ints 0..255, None when
        absent) for E6POS/POS, ``{A1, ..., A6}`` [deg] for E6AXIS/AXIS (E1..E6 when written), in
        file order; ``{X .. C}`` for FRAMEs with ``frames=True``. Lines that cannot be used are left
        out (``read_krl(path).skipped`` lists them), or raise with ``strict=True``.

    Raises:
        InputError: the file cannot be read or is binary; with ``strict=True``, any unusable line.
    """
    d = read_krl(path, strict=strict)
    out: dict[str, dict[str, Any]] = dict(d.points)
    if frames:
        out.update(d.frames)
    return out


def pose_of(point: dict[str, Any]) -> NDArray[np.float64]:
    """The 4x4 pose [m] of a parsed E6POS/FRAME (``read_krl`` entry).

    Raises:
        InputError: the entry is not a Cartesian position (an E6AXIS).
    """
    if not all(k in point for k in _POS_KEYS):
        raise InputError(f"not a Cartesian position (X, Y, Z, A, B, C): {sorted(point)}")
    return from_kuka(*(point[k] for k in _POS_KEYS))
