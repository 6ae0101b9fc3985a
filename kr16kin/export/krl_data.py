"""What :func:`kr16kin.export.krl_read.read_krl` returns: :class:`KrlData` (points, frames, loads, data,
motions, skipped lines) and :class:`KrlMotion`; :func:`decode_krl` (the text of KRL file bytes) and
:func:`extra_bits` (the bits of S and T beyond the posture)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError

__all__ = ["KrlData", "KrlMotion", "decode_krl", "extra_bits"]


@dataclass(frozen=True)
class KrlMotion:
    """One motion instruction of a ``.src``, in program order.

    Attributes:
        kind: ``"PTP"``, ``"LIN"`` or ``"CIRC"`` (spline forms ``SPTP``... are given as their kind).
        target: the end point's name (a key of ``points`` of this file, its ``.dat`` or a
            ``$config.dat``); an aggregate written in the motion is stored as point ``"<line N>"``.
        aux: a CIRC's auxiliary point (None otherwise).
        line: the line of the motion statement.
        tool, base: the tool and base in force: an int (``TOOL_DATA[n]``/``BASE_DATA[n]``; 0 is the
            flange / ``$WORLD``), a FRAME variable's name, or None when the program does not set it.
        velocity: PTP: percent of the axis speeds; LIN/CIRC: CP speed [m/s]; None when not set.
        approximation: ``"C_PTP"``, ``"C_DIS"``, ``"C_VEL"``, ``"C_ORI"`` or None (exact stop).
        fdat: the FDAT in force (``FDAT_ACT = FP1``), or None.
    """

    kind: str
    target: str
    aux: str | None
    line: int
    tool: int | str | None
    base: int | str | None
    velocity: float | None
    approximation: str | None
    fdat: str | None = None


@dataclass
class KrlData:
    """What :func:`read_krl` found in one file.

    Attributes:
        path: the file.
        points: name -> ``{X, Y, Z, A, B, C, S, T}`` (mm, deg; S and T ints 0..255 as written, None
            when absent) for E6POS/POS, ``{A1..A6}`` [deg] for E6AXIS/AXIS; ``E1..E6`` as extra keys
            when written.
        frames: name -> ``{X, Y, Z, A, B, C}`` for FRAMEs (``BASE_DATA[1]``, ``TOOL_DATA[2]``, ...).
        loads: name -> ``{M [kg], CM {X..C} [mm, deg], J {X, Y, Z} [kg m^2]}`` (``LOAD_DATA[n]``).
        data: name -> the raw aggregate of other data (FDAT, PDAT, LDAT, ``$VEL_MA``...), values as text.
        motions: the motion instructions of a ``.src``, in order.
        skipped: ``(line, reason)`` for every position-like line that could not be used.
        lines: name -> the line its value was read from.
        types: name (upper case; arrays by their base name) -> declared type.
        dat: for a ``.src``, the :class:`KrlData` of the ``.dat`` beside it (None if there is none).
    """

    path: str
    points: dict[str, dict[str, Any]] = field(default_factory=dict)
    frames: dict[str, dict[str, float]] = field(default_factory=dict)
    loads: dict[str, dict[str, Any]] = field(default_factory=dict)
    data: dict[str, dict[str, Any]] = field(default_factory=dict)
    motions: list[KrlMotion] = field(default_factory=list)
    skipped: list[tuple[int, str]] = field(default_factory=list)
    lines: dict[str, int] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    dat: KrlData | None = None

    def point(self, name: str) -> dict[str, Any] | None:
        """The point ``name`` (case-insensitive) of this file or its ``.dat``."""
        for d in (self, self.dat):
            if d is not None:
                key = d._key(name, d.points)
                if key is not None:
                    return d.points[key]
        return None

    def lookup(self, name: str, table: str) -> dict[str, Any] | None:
        """Entry ``name`` (case-insensitive; ``$`` prefix optional) of ``points``/``frames``/``loads``/``data``."""
        for d in (self, self.dat):
            if d is not None:
                t = getattr(d, table)
                for cand in (name, "$" + name, name.lstrip("$")):
                    key = d._key(cand, t)
                    if key is not None:
                        return t[key]
        return None

    def _key(self, name: str, table: dict[str, Any]) -> str | None:
        if name in table:
            return name
        up = _canon(name).upper()
        index = self.__dict__.setdefault("_index", {})
        sub = index.get(id(table))
        if sub is None or len(sub) != len(table):
            sub = index[id(table)] = {k.upper(): k for k in table}
        return sub.get(up)


def extra_bits(point: dict[str, Any]) -> tuple[int, int]:
    """The bits of a point's S and T beyond the posture (S above bit 2, T above bit 5), 0 when absent."""
    s, t = point.get("S"), point.get("T")
    return (s & ~7 if isinstance(s, int) else 0), (t & ~63 if isinstance(t, int) else 0)


def decode_krl(data: bytes, where: str) -> str:
    """KRL file bytes as text: UTF-8 (a BOM dropped), else Windows-1252/Latin-1 as KUKA controllers write them.

    Raises:
        InputError: a NUL byte (a binary file), naming its line.
    """
    nul = data.find(b"\x00")
    if nul >= 0:
        line = data[:nul].count(b"\n") + 1
        raise InputError(f"{where}:{line}: a NUL byte: a binary file, not KRL text")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        try:
            text = data.decode("cp1252")
        except UnicodeDecodeError:
            text = data.decode("latin-1")
    return text[1:] if text.startswith("\ufeff") else text


def _canon(name: str) -> str:
    """A name as written with the spaces in its indices removed (``P[1, 2]`` -> ``P[1,2]``)."""
    return re.sub(r"\s+", "", name) if (" " in name or "\t" in name) else name
