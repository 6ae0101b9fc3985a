"""Read KRL files as controllers and people write them: positions, frames, loads, motions, and what was skipped.

:func:`read_krl` reads one ``.src`` or ``.dat`` (a ``.src`` also reads the ``.dat`` of the same name
beside it, for its FDAT/PDAT/LDAT data) in one pass over its lines (linear time), with the grammar
of :mod:`.krl_syntax`. What it understands:

* declarations with or without ``DECL``, with ``GLOBAL`` and ``CONST``, of ``E6POS``/``POS``,
  ``E6AXIS``/``AXIS``, ``FRAME``, ``LOAD`` and the motion data ``FDAT``/``PDAT``/``LDAT``; arrays
  with any number of indices (``DECL E6POS MasterSackPos[10,5]``) and their elements assigned later
  (``MasterSackPos[1,1]={X ...}``, named as written with the spaces removed); ``TOOL_DATA[n]``,
  ``BASE_DATA[n]`` (frames) and ``LOAD_DATA[n]`` (loads) of a ``$config.dat``; positions assigned in a
  ``.src`` body (``P1={X ...}``); ``DEFDAT name PUBLIC``, ``&ACCESS``/``&REL``/``&PARAM`` headers;
* in a ``.src``: ``PTP``/``LIN``/``CIRC`` (and ``SPTP``/``SLIN``/``SCIRC``) to a named point or an
  aggregate, with the approximation (``C_PTP``, ``C_DIS``, ``C_VEL``, ``C_ORI``), the tool and base
  in force (from ``FDAT_ACT``, ``BAS(#TOOL, n)``/``BAS(#BASE, n)``, ``$TOOL = TOOL_DATA[n]``,
  ``$BASE = BASE_DATA[n]`` or a FRAME variable), and the velocity (``BAS(#PTP_PARAMS, %)``,
  ``BAS(#CP_PARAMS, m/s)``, ``$VEL.CP``, ``$VEL_AXIS[1]``). Inline forms (``;FOLD PTP P1 Vel=100 %
  PDAT1 Tool[1] Base[0];%{PE}...``) are read through the KRL lines inside them; the fold's
  ``Tool[n]``/``Base[n]`` are used when the FDAT is not found.

S and T are INTs 0..255 (decimal, ``'B...'``, ``'H...'``) kept as written: bits 0-2 of S and 0-5 of T
choose the posture (:func:`kr16kin.ik.kuka.ik_kuka`); the other bits (bit 4 of S: the controller's
``S 18``, ``S 'B00010110'``) are kept in the value and named by :func:`extra_bits`.

Nothing position-like is dropped silently: a line holding a position, frame or load aggregate, or a
motion, that cannot be used is listed in :attr:`KrlData.skipped` as ``(line, reason)``; with
``strict=True`` the first such line is an :class:`InputError` naming ``file:line``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..files import read_input_bytes
from .krl_data import KrlData, KrlMotion, _canon, decode_krl, extra_bits
from .krl_syntax import KrlSyntaxError, parse_aggregate, parse_int, parse_real, split_comment

__all__ = ["KrlData", "KrlMotion", "decode_krl", "extra_bits", "read_krl"]

POS_KEYS = ("X", "Y", "Z", "A", "B", "C")
AXIS_KEYS = ("A1", "A2", "A3", "A4", "A5", "A6")
EXT_KEYS = ("E1", "E2", "E3", "E4", "E5", "E6")
_POINT_TYPES = {"E6POS", "POS", "E6AXIS", "AXIS"}
_POSITION_TYPES = _POINT_TYPES | {"FRAME", "LOAD"}
_DATA_TYPES = _POSITION_TYPES | {"FDAT", "PDAT", "LDAT"}
_SIMPLE = {"INT", "REAL", "BOOL", "CHAR", "SIGNAL"}
_MOTIONS = {"PTP": "PTP", "LIN": "LIN", "CIRC": "CIRC", "SPTP": "PTP", "SLIN": "LIN", "SCIRC": "CIRC"}
_REL_MOTIONS = {"PTP_REL", "LIN_REL", "CIRC_REL", "SPTP_REL", "SLIN_REL", "SCIRC_REL"}
_APPROX = {"C_PTP", "C_DIS", "C_VEL", "C_ORI", "C_SPL"}
_NOT_TYPES = {"DEF", "DEFFCT", "DEFDAT", "END", "ENDDAT", "ENDFCT", "IF", "ELSE", "ENDIF", "FOR", "ENDFOR", "WHILE",
              "ENDWHILE", "LOOP", "ENDLOOP", "REPEAT", "UNTIL", "WAIT", "HALT", "RETURN", "EXIT", "GOTO",
              "SWITCH", "CASE", "DEFAULT", "ENDSWITCH", "INTERRUPT", "TRIGGER", "EXT", "EXTFCT", "STRUC",
              "ENUM", "CONTINUE", "BRAKE", "ANIN", "ANOUT", "PULSE", "GLOBAL", "DECL", "CONST", "PUBLIC",
              "SPLINE", "ENDSPLINE", "TIME_BLOCK", "CONST_VEL", *_MOTIONS, *_REL_MOTIONS}
_NAME = r"[A-Za-z_$][A-Za-z0-9_$]*"
_DECL = re.compile(rf"^((?:(?:DECL|GLOBAL|CONST)\s+)*)({_NAME})\s+({_NAME}\s*(?:\[[^\]]*\])?(?:\s*,\s*{_NAME}"
                   rf"\s*(?:\[[^\]]*\])?)*)\s*(?:=\s*(.*))?$", re.IGNORECASE | re.ASCII)
_ASSIGN = re.compile(rf"^({_NAME})\s*(\[[^\]]*\])?((?:\.{_NAME})*)\s*=(?!=)\s*(.*)$", re.IGNORECASE | re.ASCII)
_BAS = re.compile(r"^BAS\s*\(\s*#(\w+)\s*(?:,\s*([^)]*))?\)\s*$", re.IGNORECASE | re.ASCII)
_INDEX = re.compile(rf"^({_NAME})\s*\[\s*([^\]]*)\]$", re.ASCII)
_FOLD_MOVE = re.compile(r"^\s*FOLD\s+S?(PTP|LIN|CIRC)\b(.*)$", re.IGNORECASE)
_FOLD_TOOL = re.compile(r"\bTool\s*\[\s*(\d+)\s*\]", re.IGNORECASE | re.ASCII)
_FOLD_BASE = re.compile(r"\bBase\s*\[\s*(\d+)\s*\]", re.IGNORECASE | re.ASCII)
_KNOWN = {t: {*(AXIS_KEYS if t in ("E6AXIS", "AXIS") else POS_KEYS), *EXT_KEYS, ":type",
              *(("S", "T") if t in ("E6POS", "POS") else ())} for t in ("E6POS", "POS", "E6AXIS", "AXIS", "FRAME")}
_KNOWN["FRAME"] -= set(EXT_KEYS)
_NUM = r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"  # one way to match a number: no backtracking
_REALS = re.compile(rf"{_NUM}(?:,{_NUM})*", re.ASCII)
_POSITION_LIKE = re.compile(r"[{,:]\s*(?:X|A1)\s", re.IGNORECASE | re.ASCII)


def _default_type(base: str) -> str | None:
    b = base.upper().lstrip("$")
    return {"TOOL_DATA": "FRAME", "BASE_DATA": "FRAME", "LOAD_DATA": "LOAD", "MACHINE_DEF": None}.get(b)


class _Reader:
    """One pass over the lines of one file (see :func:`read_krl`)."""

    def __init__(self, path: str, strict: bool, dat: KrlData | None) -> None:
        self.out = KrlData(path, dat=dat)
        self.strict = strict
        self.where = path
        self.first: dict[str, int] = {}  # upper-case name -> line of its value
        self.state: dict[str, Any] = {"tool": None, "base": None, "fdat": None, "ptp": None, "cp": None}
        self.fold: dict[str, Any] | None = None  # the inline form (motion fold) being read
        self.depth = 0  # fold nesting

    def skip(self, no: int, reason: str) -> None:
        if self.strict:
            raise InputError(f"{self.where}:{no}: {reason}")
        self.out.skipped.append((no, reason))

    # ------------------------------------------------------------------ lines

    def line(self, no: int, raw: str) -> None:
        code, comment = split_comment(raw)
        if comment:
            self._comment(no, comment)
        code = code.strip()
        if not code or code.startswith("&"):
            return
        first = code.split(None, 1)[0].split("(", 1)[0].upper()
        if first in _MOTIONS:
            self._motion(no, _MOTIONS[first], code[len(first):].strip())
            return
        if first in _REL_MOTIONS:
            self.skip(no, f"{first}: relative motions are not read (their target depends on where the robot is)")
            return
        if first == "BAS":
            self._bas(no, code)
            return
        m = _DECL.match(code)
        if m and self._is_decl(m):
            self._decl(no, m)
            return
        m = _ASSIGN.match(code)
        if m:
            self._assign(no, m.group(1), m.group(2), m.group(3), m.group(4))
            return
        if "{" in code and _POSITION_LIKE.search(code):
            self.skip(no, "a position aggregate outside a declaration or assignment")

    def _is_decl(self, m: re.Match[str]) -> bool:
        kw, typ = m.group(1), m.group(2).upper()
        if typ in _NOT_TYPES:
            return False
        return bool(kw.strip()) or typ in _DATA_TYPES or typ in _SIMPLE or m.group(4) is not None

    def _comment(self, no: int, comment: str) -> None:
        c = comment.strip()
        up = c.upper()
        if up.startswith("ENDFOLD"):
            self.depth = max(self.depth - 1, 0)
            if self.fold is not None and self.depth < self.fold["depth"]:
                self.fold = None
            return
        if not up.startswith("FOLD"):
            return
        self.depth += 1
        m = _FOLD_MOVE.match(c.split(";%{", 1)[0])
        if m:
            head = m.group(2)
            t, b = _FOLD_TOOL.search(head), _FOLD_BASE.search(head)
            self.fold = {"depth": self.depth, "line": no, "tool": int(t.group(1)) if t else None,
                         "base": int(b.group(1)) if b else None, "fdat": False}

    # ------------------------------------------------------------------ declarations and assignments

    def _decl(self, no: int, m: re.Match[str]) -> None:
        typ = m.group(2).upper()
        names = ([n.strip() for n in re.split(r",(?![^\[]*\])", m.group(3))] if "," in m.group(3)
                 else [m.group(3).strip()])
        value = m.group(4)
        for n in names:
            im = _INDEX.match(n)
            base = im.group(1) if im else n
            self.out.types[base.upper()] = typ
        if value is None:
            if typ in _POSITION_TYPES:
                for n in names:
                    if not _INDEX.match(n):
                        self.skip(no, f"{typ} {n} is declared without a value")
            return
        if len(names) != 1:
            self.skip(no, f"one value for several names {', '.join(names)}")
            return
        self._value(no, _canon(names[0]), typ, value)

    def _assign(self, no: int, base: str, index: str | None, member: str, value: str) -> None:
        name = base + (_canon(index) if index else "")
        up_base = base.upper()
        if member:
            if up_base == "$VEL" and member.upper() == ".CP":
                self._state_real(no, "cp", value)
            elif up_base in self.out.types and self.out.types[up_base] in _POINT_TYPES and _POSITION_LIKE.search(value):
                self.skip(no, f"{name}{member}: a component assignment, not a whole position")
            return
        if up_base == "$VEL_AXIS" and index and _canon(index) == "[1]":
            self._state_real(no, "ptp", value)
            return
        if up_base in ("$TOOL", "$BASE") or up_base in ("FDAT_ACT", "PDAT_ACT", "LDAT_ACT"):
            self._act(no, up_base, value.strip())
            return
        typ = self.out.types.get(up_base) or (self.out.dat.types.get(up_base) if self.out.dat else None)
        typ = typ or _default_type(base)
        if value.lstrip().startswith("{"):
            self._value(no, name, typ, value)
        elif typ in _POSITION_TYPES and _POSITION_LIKE.search(value):
            self.skip(no, f"{name}: cannot read its value {value.strip()[:40]!r}")

    def _act(self, no: int, what: str, value: str) -> None:
        v = value.upper()
        if what in ("$TOOL", "$BASE"):
            key = "tool" if what == "$TOOL" else "base"
            im = _INDEX.match(_canon(value))
            if im and im.group(1).upper().lstrip("$") in ("TOOL_DATA", "BASE_DATA"):
                try:
                    self.state[key] = parse_int(im.group(2))
                except KrlSyntaxError:
                    self.state[key] = None  # an index variable: not known from the text
            elif v in ("$NULLFRAME", "$WORLD", "$ROBROOT"):
                self.state[key] = 0
            elif re.fullmatch(_NAME, value, re.ASCII):
                self.state[key] = value
            else:
                self.state[key] = None
        elif what == "FDAT_ACT":
            if value.startswith("{"):
                self._value(no, f"<line {no}>", "FDAT", value)
                self._fdat(no, f"<line {no}>")
            else:
                self._fdat(no, value)
        else:  # PDAT_ACT / LDAT_ACT: their VEL is the motion's speed until a BAS call sets it
            d = self.out.lookup(value, "data")
            if d is not None and "VEL" in d:
                try:
                    self.state["ptp" if what == "PDAT_ACT" else "cp"] = parse_real(d["VEL"])
                except KrlSyntaxError as exc:
                    self.skip(no, f"{value}.VEL: {exc}")

    def _fdat(self, no: int, name: str) -> None:
        self.state["fdat"] = name
        d = self.out.lookup(name, "data")
        if d is None:
            return
        if self.fold is not None:
            self.fold["fdat"] = True
        for key, comp in (("tool", "TOOL_NO"), ("base", "BASE_NO")):
            if comp in d:
                try:
                    self.state[key] = parse_int(d[comp])
                except KrlSyntaxError as exc:
                    self.skip(no, f"{name}.{comp}: {exc}")

    def _state_real(self, no: int, key: str, value: str) -> None:
        try:
            self.state[key] = parse_real(value)
        except KrlSyntaxError:
            self.state[key] = None  # an expression: the velocity is not known

    def _bas(self, no: int, code: str) -> None:
        m = _BAS.match(code)
        if not m:
            return
        cmd, arg = m.group(1).upper(), (m.group(2) or "").strip()
        key = {"PTP_PARAMS": "ptp", "VEL_PTP": "ptp", "CP_PARAMS": "cp", "VEL_CP": "cp", "TOOL": "tool",
               "BASE": "base"}.get(cmd)
        if key is None:
            return
        try:
            self.state[key] = parse_int(arg) if key in ("tool", "base") else parse_real(arg)
        except KrlSyntaxError:
            self.state[key] = None  # a variable as argument: not known from the text

    # ------------------------------------------------------------------ values

    def _value(self, no: int, name: str, typ: str | None, text: str) -> None:
        text = text.strip()
        position_like = typ in _POSITION_TYPES or bool(_POSITION_LIKE.search(text))
        if not text.startswith("{"):
            if position_like:
                self.skip(no, f"{name}: value {text[:40]!r} is not an aggregate")
            return
        try:
            agg, rest = parse_aggregate(text)
            if rest.strip():
                raise KrlSyntaxError(f"text after the aggregate: {rest.strip()[:30]!r}")
        except KrlSyntaxError as exc:
            if position_like or typ in _DATA_TYPES:
                self.skip(no, f"{name}: {exc}")
            return
        if typ is None:
            keys = set(agg)
            typ = ("E6AXIS" if "A1" in keys else "E6POS" if keys & {"S", "T"} else
                   "FRAME" if keys >= set(POS_KEYS) else None)
            if typ is None and position_like:
                self.skip(no, f"{name}: an incomplete position of unknown type ({', '.join(sorted(keys))})")
                return
        elif typ not in _DATA_TYPES and typ not in _SIMPLE and position_like:
            self.skip(no, f"{name}: unknown type {typ} (positions are E6POS, POS, E6AXIS, AXIS, FRAME)")
            return
        up = name.upper()
        if typ in _POSITION_TYPES:
            if up in self.first:
                self.skip(no, f"{name} is given a value twice (first at line {self.first[up]}; "
                              f"KRL names are case-insensitive)")
                return
            try:
                value, table = self._convert(typ, agg)
            except KrlSyntaxError as exc:
                self.skip(no, f"{name}: {exc}")
                return
            getattr(self.out, table)[name] = value
        else:
            if up in self.first and typ in _DATA_TYPES:
                self.skip(no, f"{name} is given a value twice (first at line {self.first[up]})")
                return
            self.out.data[name] = agg
        self.first[up] = no
        self.out.lines[name] = no

    def _convert(self, typ: str, agg: dict[str, Any]) -> tuple[dict[str, Any], str]:
        if typ == "LOAD":
            load: dict[str, Any] = {"M": _real(agg, "M")}
            for sub, sub_keys in (("CM", POS_KEYS), ("J", ("X", "Y", "Z"))):
                v = agg.get(sub)
                if v is None:
                    load[sub] = None
                elif not isinstance(v, dict):
                    raise KrlSyntaxError(f"{sub} must be an aggregate, got {v!r}")
                else:
                    load[sub] = {k: _real(v, k, sub) for k in sub_keys if k in v}
            return load, "loads"
        keys = AXIS_KEYS if typ in ("E6AXIS", "AXIS") else POS_KEYS
        missing = [k for k in keys if k not in agg]
        if missing:
            raise KrlSyntaxError(f"{typ} lacks {', '.join(missing)}")
        known = _KNOWN[typ]
        unknown = [k for k in agg if k not in known]
        if unknown:
            raise KrlSyntaxError(f"{typ} has no component {', '.join(unknown)}")
        nums = [k for k in agg if k in keys or k in EXT_KEYS]
        text = ",".join(v if isinstance(v, str) else "{" for v in (agg[k] for k in nums))
        fast = _REALS.fullmatch(text) is not None  # every number valid at once (one regex per line)
        out: dict[str, Any] = {k: float(agg[k]) if fast else _real(agg, k) for k in keys}
        if typ in ("E6POS", "POS"):
            for k in ("S", "T"):
                if k in agg:
                    n = parse_int(_text(agg, k))
                    if not 0 <= n <= 255:
                        raise KrlSyntaxError(f"{k} = {agg[k]} is out of range: expected 0 .. 255")
                    out[k] = n
                else:
                    out[k] = None
        if typ != "FRAME":
            for k in EXT_KEYS:
                if k in agg:
                    out[k] = float(agg[k]) if fast else _real(agg, k)
        return out, ("frames" if typ == "FRAME" else "points")

    # ------------------------------------------------------------------ motions

    def _motion(self, no: int, kind: str, rest: str) -> None:
        rest_up = rest.upper()
        approx = None
        words = rest.replace(",", " , ").split()
        while words and words[-1].upper() in _APPROX:
            approx = words.pop().upper()
        args_text = " ".join(words)
        if " WITH " in f" {rest_up} ":
            args_text = re.split(r"\bWITH\b", args_text, flags=re.IGNORECASE)[0].strip()
        targets: list[str] = []
        text = args_text
        while text:
            text = text.lstrip(" ,")
            if not text:
                break
            if text.startswith("{"):
                try:
                    agg_text_end = _balanced_end(text)
                except KrlSyntaxError as exc:
                    self.skip(no, f"{kind}: {exc}")
                    return
                pname = f"<line {no}>" if not targets else f"<line {no} aux>"
                self._value(no, pname, None, text[:agg_text_end])
                if pname not in self.out.points:
                    if not any(ln == no for ln, _ in self.out.skipped):
                        self.skip(no, f"{kind}: its target aggregate is not a position")
                    return
                targets.append(pname)
                text = text[agg_text_end:]
            else:
                m = re.match(rf"({_NAME}(?:\s*\[[^\]]*\])?)", text, re.ASCII)
                if not m:
                    self.skip(no, f"{kind}: cannot read the target {text[:30]!r}")
                    return
                word = m.group(1)
                if word.upper() == "CA":
                    break
                targets.append(_canon(word))
                text = text[m.end():]
                if re.match(r"\s*CA\b", text, re.IGNORECASE):
                    break
        if kind == "CIRC" and len(targets) >= 2:
            aux, target = targets[0], targets[1]
        elif kind != "CIRC" and len(targets) == 1:
            aux, target = None, targets[0]
        else:
            self.skip(no, f"{kind} {args_text[:40]}: expected {'an auxiliary and an end point' if kind == 'CIRC' else 'one target'}")
            return
        tool, base = self.state["tool"], self.state["base"]
        if self.fold is not None and not self.fold["fdat"]:  # no FDAT found: the inline form's Tool[n] Base[n]
            fold = self.fold
            tool = fold["tool"] if fold["tool"] is not None else tool
            base = fold["base"] if fold["base"] is not None else base
        vel = self.state["ptp"] if kind == "PTP" else self.state["cp"]
        self.out.motions.append(KrlMotion(kind, target, aux, no, tool, base, vel, approx, self.state["fdat"]))


def _balanced_end(text: str) -> int:
    depth = 0
    inside = False
    for i, ch in enumerate(text):
        if ch == '"':
            inside = not inside
        elif not inside and ch == "{":
            depth += 1
        elif not inside and ch == "}":
            depth -= 1
            if depth == 0:
                return i + 1
    raise KrlSyntaxError("unbalanced braces: the aggregate is not closed with '}'")


def _text(agg: dict[str, Any], key: str) -> str:
    v = agg[key]
    if isinstance(v, dict):
        raise KrlSyntaxError(f"{key} must be a number, got an aggregate")
    return str(v)


def _real(agg: dict[str, Any], key: str, within: str = "") -> float:
    if key not in agg:
        raise KrlSyntaxError(f"lacks {within + '.' if within else ''}{key}")
    try:
        return parse_real(_text(agg, key))
    except KrlSyntaxError as exc:
        raise KrlSyntaxError(f"{within + '.' if within else ''}{key}: {exc}") from None


def _read(path: Path, strict: bool, dat: KrlData | None) -> KrlData:
    where = str(path)
    text = decode_krl(read_input_bytes(path, kind="krl", what="KRL file"), where)
    r = _Reader(where, strict, dat)
    for no, raw in enumerate(text.split("\n"), start=1):  # lines as editors count them (CRLF, LF)
        r.line(no, raw.rstrip("\r"))
    return r.out


def _sibling_dat(src: Path) -> Path | None:
    for cand in (src.with_suffix(".dat"), src.with_suffix(".DAT")):
        if cand.is_file():
            return cand
    try:
        for p in src.parent.iterdir():
            if p.stem.lower() == src.stem.lower() and p.suffix.lower() == ".dat" and p.is_file():
                return p
    except OSError:
        return None
    return None


def read_krl(path: str | Path, *, strict: bool = False) -> KrlData:
    """Read a KRL ``.src`` or ``.dat`` (see the module docstring); a ``.src`` also reads its ``.dat``.

    Args:
        path: the file (a regular file within the size limit of :mod:`kr16kin.files`).
        strict: raise on the first position-like line that cannot be used instead of listing it in
            :attr:`KrlData.skipped`.

    Returns:
        The :class:`KrlData` of the file (its ``.dat``'s under :attr:`KrlData.dat`).

    Raises:
        InputError: the file (or the ``.dat``) cannot be read, is binary, is too large; with
            ``strict=True``, any skipped line (``file:line: reason``).
    """
    p = Path(path)
    dat = None
    if p.suffix.lower() == ".src":
        d = _sibling_dat(p)
        if d is not None:
            dat = _read(d, strict, None)
    return _read(p, strict, dat)
