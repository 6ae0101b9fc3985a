"""Measurement campaigns: joint readings and measured TCP positions, and their CSV files.

A campaign is what a laser tracker session gives: ``N`` configurations ``q (N, 6)`` [rad] as
read by the controller, and the measured TCP positions ``(N, 3)`` [m] in the robot's base
frame (the tracker frame already registered to the base; a residual registration error is
absorbed by the first joint's origin parameters in :mod:`kr16kin.accuracy.calibration`).

CSV layout (one header row naming the units; lines starting with ``#`` are comments)::

    # kr16kin measurement campaign
    q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm
    10.0,-90.0,90.0,0.0,45.0,0.0,1234.567,-12.345,1100.0

Joint columns are ``q1_deg .. q6_deg`` or ``q1_rad .. q6_rad``, position columns ``x_mm,
y_mm, z_mm`` or ``x_m, y_m, z_m`` (one unit per group, columns in any order, extra columns
ignored). Rows holding NaN, inf, empty or non-numeric fields are rejected, all of them at
once, with their line numbers. Files are UTF-8, with or without a byte-order mark (Excel's
"CSV UTF-8"), LF or CRLF line ends, fields separated by commas (or semicolons, when the
header has no comma), optionally quoted. The rows are parsed by numpy's compiled reader
(``np.loadtxt``) into the final array (``tools/bench_campaign.py`` measures time and memory).
"""

from __future__ import annotations

import codecs
import csv
import io
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["Campaign", "read_campaign", "write_campaign"]

_Q = [f"q{i}" for i in range(1, 7)]
_X = ["x", "y", "z"]


@dataclass(frozen=True)
class Campaign:
    """A measurement campaign.

    Attributes:
        q: ``(N, 6)`` joint readings [rad].
        positions: ``(N, 3)`` measured TCP positions [m], base frame.
        comments: header comment lines (without ``#``).
    """

    q: NDArray[np.float64]
    positions: NDArray[np.float64]
    comments: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        q = np.asarray(self.q, dtype=float)
        p = np.asarray(self.positions, dtype=float)
        if q.ndim != 2 or q.shape[1] != 6 or p.shape != (len(q), 3):
            raise InputError(f"a campaign needs q (N, 6) and positions (N, 3), got {q.shape} and {p.shape}")
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "positions", p)

    def __len__(self) -> int:
        return len(self.q)

    def split(self, n_first: int) -> tuple[Campaign, Campaign]:
        """The first ``n_first`` rows and the rest."""
        return (Campaign(self.q[:n_first], self.positions[:n_first], self.comments),
                Campaign(self.q[n_first:], self.positions[n_first:], self.comments))


def _units(header: list[str], where: str) -> tuple[list[int], float, list[int], float]:
    cols = [h.strip().lower() for h in header]

    def find(names: list[str], units: dict[str, float], what: str) -> tuple[list[int], float]:
        for suffix, scale in units.items():
            wanted = [f"{n}_{suffix}" for n in names]
            if all(w in cols for w in wanted):
                return [cols.index(w) for w in wanted], scale
        forms = " or ".join(",".join(f"{n}_{s}" for n in names) for s in units)
        raise InputError(f"{where}: header {','.join(header)!r} lacks the {what} columns ({forms})")

    qi, qs = find(_Q, {"deg": np.pi / 180, "rad": 1.0}, "joint")
    xi, xs = find(_X, {"mm": 1e-3, "m": 1.0}, "position")
    return qi, qs, xi, xs


def read_campaign(source: str | Path | io.TextIOBase) -> Campaign:
    """Read a campaign CSV (see the module docstring for the layout).

    The data rows are parsed by numpy's compiled reader (``np.loadtxt``) straight into the
    ``(N, 9)`` float array: memory about the size of that array (0.4x the file for
    ``repr``-formatted values), not of the text. UTF-8 with or without a byte-order mark
    (Excel's "CSV UTF-8"), LF or CRLF line ends, comma- or semicolon-separated. A file that
    does not parse is read again line by line to name every bad line.

    Args:
        source: a path, or an open text file.

    Returns:
        The :class:`Campaign`, in radians and metres.

    Raises:
        InputError: unreadable file, not UTF-8, no header, missing unit columns, or rows with
            NaN / inf / empty / non-numeric values (every such line number is listed).
    """
    if isinstance(source, (str, Path)):
        where = str(source)
        try:
            f: io.TextIOBase = open(source, encoding="utf-8-sig", newline=None)  # noqa: SIM115 - closed below
        except OSError as exc:
            raise InputError(f"{where}: cannot read campaign ({exc.strerror or exc})") from None
        reopen = lambda: open(source, encoding="utf-8-sig", newline=None)  # noqa: E731
        path: str | Path | None = source
    else:
        where = getattr(source, "name", "<stream>")
        text = source.read()
        f = io.StringIO(text.removeprefix("\ufeff"))
        reopen = lambda: io.StringIO(text.removeprefix("\ufeff"))  # noqa: E731
        path = None
    with f:
        try:
            comments, header, delim, header_line = _header(f)
        except UnicodeDecodeError:
            raise InputError(f"{where}: {_not_utf8(path)}") from None
        if header is None:
            raise InputError(f"{where}: no header row (expected e.g. {','.join(q + '_deg' for q in _Q)},"
                             "x_mm,y_mm,z_mm)")
        qi, qs, xi, xs = _units(header, where)
        need = qi + xi
        try:
            with warnings.catch_warnings():  # "input contained no data": reported below in our words
                warnings.simplefilter("ignore", UserWarning)
                data = np.loadtxt(f, delimiter=delim, comments="#", usecols=need, ndmin=2, quotechar='"',
                                  dtype=float)
            ok = bool(np.isfinite(data).all())
        except (ValueError, UnicodeDecodeError):
            data, ok = None, False
    if not ok:
        with reopen() as g:
            _diagnose(g, where, header, need, delim, header_line, path)  # raises with the bad lines
        raise InputError(f"{where}: the campaign's rows do not parse as numbers")  # pragma: no cover - defensive
    if not len(data):
        raise InputError(f"{where}: the campaign has no data rows")
    q = data[:, :6]
    q *= qs
    p = data[:, 6:]
    p *= xs
    return Campaign(q, p, tuple(comments))


def _not_utf8(source: str | Path | None) -> str:
    """The message for a file that is not UTF-8, naming the first bad byte and its line."""
    where = ""
    if source is not None:
        dec = codecs.getincrementaldecoder("utf-8")()
        offset, lines = 0, 1
        with open(source, "rb") as b:
            for block in iter(lambda: b.read(1 << 20), b""):
                try:
                    dec.decode(block)
                except UnicodeDecodeError as exc:
                    start = max(exc.start, 0)
                    lines += block.count(b"\n", 0, start)
                    where = f" (byte 0x{block[start]:02x} at offset {offset + start}, line {lines})"
                    break
                offset += len(block)
                lines += block.count(b"\n")
    return f"not UTF-8 text{where}; save it as UTF-8 (Excel: 'CSV UTF-8')"


def _header(f: io.TextIOBase) -> tuple[list[str], list[str] | None, str, int]:
    """Read up to the header row: ``(comments, header fields, delimiter, its line number)``."""
    comments: list[str] = []
    for lineno, line in enumerate(iter(f.readline, ""), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            comments.append(s[1:].strip())
            continue
        delim = ";" if ";" in s and "," not in s else ","
        return comments, next(csv.reader([s], delimiter=delim)), delim, lineno
    return comments, None, ",", 0


def _diagnose(f: io.TextIOBase, where: str, header: list[str], need: list[int], delim: str, header_line: int,
              path: str | Path | None) -> None:
    """Stream the rows after the header and raise :class:`InputError` naming every bad line (20 shown)."""
    bad: list[str] = []
    n_bad = 0
    try:
        for lineno, line in enumerate(iter(f.readline, ""), start=1):
            s = line.strip()
            if lineno <= header_line or not s or s.startswith("#"):
                continue
            fields = next(csv.reader([s], delimiter=delim))
            try:
                vals = [float(fields[k]) for k in need]
            except (ValueError, IndexError):
                n_bad += 1
                if len(bad) < 20:
                    bad.append(f"line {lineno}: missing or non-numeric value")
                continue
            if not all(math.isfinite(v) for v in vals):
                n_bad += 1
                if len(bad) < 20:
                    names = [header[k].strip() for k, v in zip(need, vals) if not math.isfinite(v)]
                    bad.append(f"line {lineno}: NaN/inf in {', '.join(names)}")
    except UnicodeDecodeError:
        raise InputError(f"{where}: {_not_utf8(path)}") from None
    if n_bad:
        shown = "; ".join(bad) + (f"; ... ({n_bad} rows in all)" if n_bad > 20 else "")
        raise InputError(f"{where}: rejected rows: {shown}")


def write_campaign(path: str | Path, q: ArrayLike, positions: ArrayLike, *, deg: bool = True, mm: bool = True,
                   comments: list[str] | tuple[str, ...] = ()) -> Path:
    """Write a campaign CSV.

    Args:
        path: output file.
        q: ``(N, 6)`` joint readings [rad].
        positions: ``(N, 3)`` measured positions [m].
        deg: write joints in degrees (``q1_deg``...) rather than radians.
        mm: write positions in millimetres (``x_mm``...) rather than metres.
        comments: lines written first, each prefixed by ``#``.

    Raises:
        InputError: shapes that do not match, or non-finite values.
    """
    c = Campaign(np.asarray(q, dtype=float), np.asarray(positions, dtype=float))
    if not (np.all(np.isfinite(c.q)) and np.all(np.isfinite(c.positions))):
        raise InputError("write_campaign: q and positions must be finite")
    qs = np.degrees(c.q) if deg else c.q
    xs = c.positions * 1e3 if mm else c.positions
    header = [f"{n}_{'deg' if deg else 'rad'}" for n in _Q] + [f"{n}_{'mm' if mm else 'm'}" for n in _X]
    out = io.StringIO()
    for line in comments:
        out.write(f"# {line}\n")
    out.write(",".join(header) + "\n")
    for a, b in zip(qs, xs):
        out.write(",".join(repr(float(v)) for v in (*a, *b)) + "\n")
    p = Path(path)
    p.write_text(out.getvalue())
    return p
