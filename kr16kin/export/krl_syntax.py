"""The pieces of KRL's grammar that the reader needs: comments, numbers, literals, aggregates.

KRL (KUKA Robot Language, KSS 5 to 8) as controllers and people write it:

* a statement per line; ``;`` starts a comment except inside a ``"string"``;
* names and keywords are case-insensitive; names are letters, digits, ``_`` and ``$``;
* numbers: ASCII digits with an optional sign, decimal point and exponent (``-12.5``, ``.5``,
  ``1E3``, ``2.0e-4``); nothing else (no ``_`` separators, no Unicode digits, no ``inf``/``nan``);
* integer literals: decimal, ``'B0101'`` (binary) and ``'H1F'`` (hexadecimal), quotes required by
  the language but often omitted in hand-written S/T values (both are read);
* aggregates: ``{KEY value, KEY value, ...}`` with nested aggregates (``CM {X 0,...}``), enums
  (``#BASE``), booleans, strings and an optional type prefix (``{E6POS: X 1, ...}``).

Every function here raises :class:`KrlSyntaxError` (a message without the file and line, which the
reader adds) on text it cannot use.
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["KrlSyntaxError", "parse_aggregate", "parse_int", "parse_real", "split_comment"]


class KrlSyntaxError(ValueError):
    """A piece of KRL text that is not valid (the reader names the file and line)."""


_REAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
_INT = re.compile(r"[+-]?[0-9]+", re.ASCII)
_BIN = re.compile(r"'?[bB]([01]+)'?", re.ASCII)
_HEX = re.compile(r"'?[hH]([0-9A-Fa-f]+)'?", re.ASCII)
_KEY = re.compile(r"[A-Za-z_$][A-Za-z0-9_$]*(?:\[\])?", re.ASCII)


def split_comment(line: str) -> tuple[str, str]:
    """``(code, comment)``: the line cut at the first ``;`` outside a string (comment without the ``;``)."""
    if ";" not in line:
        return line, ""
    if '"' not in line:
        i = line.index(";")
        return line[:i], line[i + 1:]
    inside = False
    for i, ch in enumerate(line):
        if ch == '"':
            inside = not inside
        elif ch == ";" and not inside:
            return line[:i], line[i + 1:]
    return line, ""


def parse_real(text: str) -> float:
    """A KRL REAL (or INT) literal as a float.

    Raises:
        KrlSyntaxError: not a number in KRL's grammar (``4_65.0``, ``1,5``, Unicode digits, ``inf``).
    """
    t = text.strip()
    if not _REAL.fullmatch(t):
        raise KrlSyntaxError(f"{text.strip()!r} is not a KRL number (ASCII digits, sign, point, exponent)")
    return float(t)


def parse_int(text: str) -> int:
    """A KRL INT literal: decimal, ``'B...'`` binary or ``'H...'`` hexadecimal.

    Raises:
        KrlSyntaxError: anything else (``2.5``, ``S ²``, ``'B012'``).
    """
    t = text.strip()
    if _INT.fullmatch(t):
        return int(t)
    m = _BIN.fullmatch(t)
    if m:
        return int(m.group(1), 2)
    m = _HEX.fullmatch(t)
    if m:
        return int(m.group(1), 16)
    raise KrlSyntaxError(f"{t!r} is not a KRL integer (decimal, 'B...' or 'H...')")


def parse_aggregate(text: str) -> tuple[dict[str, Any], str]:
    """Parse an aggregate at the start of ``text``: ``({KEY: value-text or nested dict}, rest)``.

    Keys are upper-cased; values are kept as their text (numbers are checked by the caller, who
    knows which keys are numbers); nested aggregates are dicts. A type prefix (``{E6POS: ...}``) is
    returned under the key ``":type"``.

    Raises:
        KrlSyntaxError: unbalanced braces, an unterminated string, a key without a value, a
            duplicate key, a missing comma.
    """
    s = text.lstrip()
    if not s.startswith("{"):
        raise KrlSyntaxError("expected an aggregate '{...}'")
    m = _FLAT.match(s)
    if m is not None:  # no nested aggregate, no string holding ',' or braces: one split (most lines)
        out = _flat(m.group(1))
        if out is not None:
            return out, s[m.end():]
    out, pos = _aggregate(s, 0)
    return out, s[pos:]


_FLAT = re.compile(r'\{([^{}"]*(?:"[^",{}]*"[^{}"]*)*)\}')  # unrolled: linear, also on unclosed text
_TYPE = re.compile(r"\s*([A-Za-z_$][A-Za-z0-9_$]*)\s*:")
_FLAT_BODY = re.compile(r"\s*[A-Za-z_$][A-Za-z0-9_$]*(?:\[\])?\s+[^,\s][^,]*"
                        r"(?:,\s*[A-Za-z_$][A-Za-z0-9_$]*(?:\[\])?\s+[^,\s][^,]*)*", re.ASCII)


def _flat(body: str) -> dict[str, Any] | None:
    """A flat aggregate's body as a dict, or None where the careful parser must say what is wrong."""
    out: dict[str, Any] = {}
    if ":" in body:
        m = _TYPE.match(body)
        if m:
            out[":type"] = m.group(1).upper()
            body = body[m.end():]
    if not body.strip():
        return out
    if not _FLAT_BODY.fullmatch(body):
        return None
    items = [item.split(None, 1) for item in body.split(",")]
    out.update({k.upper(): v.rstrip() for k, v in items})
    return out if len(out) == len(items) + (":type" in out) else None


def _aggregate(s: str, pos: int) -> tuple[dict[str, Any], int]:
    n = len(s)
    pos += 1  # the '{'
    out: dict[str, Any] = {}
    m = re.compile(r"\s*([A-Za-z_$][A-Za-z0-9_$]*)\s*:").match(s, pos)
    if m:
        out[":type"] = m.group(1).upper()
        pos = m.end()
    first = True
    while True:
        while pos < n and s[pos] in " \t":
            pos += 1
        if pos >= n:
            raise KrlSyntaxError("unbalanced braces: the aggregate is not closed with '}'")
        if s[pos] == "}":
            return out, pos + 1
        if not first:
            if s[pos] != ",":
                raise KrlSyntaxError(f"expected ',' or '}}' at {s[pos:pos + 12]!r}")
            pos += 1
            while pos < n and s[pos] in " \t":
                pos += 1
        first = False
        km = _KEY.match(s, pos)
        if not km:
            raise KrlSyntaxError(f"expected a component name at {s[pos:pos + 12]!r}")
        key = km.group(0).upper()
        pos = km.end()
        while pos < n and s[pos] in " \t":
            pos += 1
        if pos >= n:
            raise KrlSyntaxError(f"unbalanced braces: {key} has no value and the aggregate is not closed")
        value: Any
        if s[pos] == "{":
            value, pos = _aggregate(s, pos)
        elif s[pos] == '"':
            end = s.find('"', pos + 1)
            if end < 0:
                raise KrlSyntaxError(f"{key}: unterminated string")
            value, pos = s[pos:end + 1], end + 1
        else:
            start = pos
            while pos < n and s[pos] not in ",}{":
                pos += 1
            value = s[start:pos].strip()
            if not value:
                raise KrlSyntaxError(f"{key} has no value")
        if key in out:
            raise KrlSyntaxError(f"component {key} is given twice in one aggregate")
        out[key] = value
