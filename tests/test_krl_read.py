"""read_krl on KRL written the way controllers and people write it (tests/data/krl/, typed from KRL's
syntax, not by the project's writer): every value checked against the text, every position-like line
returned or listed as skipped, motions with their tool and base, bad input as one-line errors."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from kr16kin.errors import InputError
from kr16kin.export.krl import extra_bits, read_krl, read_positions

DATA = Path(__file__).parent / "data" / "krl"


def _position_like(path: Path) -> set[int]:
    """Lines holding a position/frame/load aggregate or a motion, found by a crude pattern of their own."""
    out = set()
    text = path.read_bytes().decode("utf-8")
    for no, line in enumerate(text.split("\n"), start=1):
        code = line.split(";", 1)[0]
        if re.search(r"[{,]\s*(X|A1|M)\s", code, re.I) or re.match(r"\s*(PTP|LIN|CIRC)(_REL)?\s", code, re.I):
            out.add(no)
    return out


def _accounted(d) -> set[int]:
    names = {**d.points, **d.frames, **d.loads}
    return ({d.lines[n] for n in names} | {m.line for m in d.motions} | {ln for ln, _ in d.skipped}
            | {d.lines[n] for n in d.data if n in d.lines})


@pytest.mark.parametrize("name", ["palletise.dat", "palletise.src", "config.dat"])
def test_every_position_like_line_is_returned_or_skipped(name):
    d = read_krl(DATA / name)
    want = _position_like(DATA / name)
    assert len(want) >= 6
    assert want - _accounted(d) == set()


def test_values_as_written_in_a_krc4_dat():
    d = read_krl(DATA / "palletise.dat")
    p = d.points
    assert p["XP1"]["X"] == 1125.30103 and p["XP1"]["C"] == 4.40000057 and p["XP1"]["E6"] == 0.0
    assert p["XP1"]["S"] == 18 and p["XP1"]["T"] == 42 and extra_bits(p["XP1"]) == (16, 0)  # S 18: bit 4 kept
    assert p["XP2"]["S"] == 0b00010010 == 18 and p["XP2"]["T"] == 0x22 and extra_bits(p["XP2"]) == (16, 0)
    assert p["MasterSackPos[1,1]"]["X"] == 644.222 and p["MasterSackPos[1,2]"]["X"] == 606.915  # "[1, 2]": [1,2]
    assert p["masterSackPos[2,1]"]["Z"] == 400.0 and p["masterSackPos[2,1]"]["T"] == 50  # lower-case keys
    assert "E1" not in p["MasterSackPos[1,2]"]
    assert p["XNODECL"]["X"] == 900.0 and p["XGLOB"]["A"] == 10.0 and p["PGLOB2"]["S"] is None
    assert p["XCONST"] == {"A1": 10.0, "A2": -80.0, "A3": 100.0, "A4": 0.0, "A5": 45.0, "A6": -10.0}
    assert d.frames["FWORK"] == {"X": 150.0, "Y": -25.0, "Z": 0.5, "A": 0.0, "B": 0.0, "C": -90.0}
    assert d.data["FP3"]["BASE_NO"] == "2" and d.data["LCPDAT1"]["ORI_TYP"] == "#VAR"
    assert "XOLD" not in p and "XUNSET" not in p
    why = {ln: r for ln, r in d.skipped}
    lines = (DATA / "palletise.dat").read_text(encoding="utf-8").split("\n")
    at = {re.search(r"\b(X(?:BAD\d|P1|UNSET|TRUNC))\b", lines[i - 1]).group(1): i for i in why}
    assert "unbalanced braces" in why[at["XBAD1"]]  # X 465;0: the ';' starts a comment
    assert "'4_65.0' is not a KRL number" in why[at["XBAD2"]]
    assert "component X is given twice" in why[at["XBAD3"]]
    assert "'²' is not a KRL integer" in why[at["XBAD4"]]
    assert "is not a KRL number" in why[at["XBAD5"]] and "is not a KRL number" in why[at["XBAD6"]]
    assert "out of range: expected 0 .. 255" in why[at["XBAD7"]]
    assert "unknown type MYPOS" in why[at["XBAD8"]]
    assert "given a value twice (first at line 12" in why[at["XP1"]] and p["XP1"]["X"] == 1125.30103
    assert "E6AXIS lacks A6" in why[at["XBAD9"]]
    assert "declared without a value" in why[at["XUNSET"]]
    assert "unbalanced braces" in why[at["XTRUNC"]]
    assert len(d.skipped) == 12  # XBAD1..9, the second XP1, XUNSET, XTRUNC
    with pytest.raises(InputError, match=rf"palletise.dat:{at['XBAD1']}: XBAD1: unbalanced braces"):
        read_krl(DATA / "palletise.dat", strict=True)
    assert set(read_positions(DATA / "palletise.dat")) == set(p)


def test_config_dat_frames_loads_and_global_points():
    d = read_krl(DATA / "config.dat")
    assert d.frames["TOOL_DATA[1]"] == {"X": 12.5, "Y": -4.0, "Z": 180.0, "A": 0.0, "B": 30.0, "C": 0.0}
    assert d.frames["BASE_DATA[2]"]["A"] == 35.0 and d.frames["BASE_DATA[2]"]["C"] == 180.0
    assert d.loads["LOAD_DATA[1]"] == {"M": 12.5, "CM": {"X": 0.0, "Y": 0.0, "Z": 80.0, "A": 0.0, "B": 0.0, "C": 0.0},
                                       "J": {"X": 0.05, "Y": 0.05, "Z": 0.02}}
    assert d.loads["LOAD_DATA[2]"]["M"] == -1.0  # the controller's "no load given"
    assert d.points["XHOME"]["A2"] == -90.0 and d.data["FHOME"]["TOOL_NO"] == "0" and d.skipped == []


def test_motions_of_a_src_with_inline_forms_and_expert_krl():
    d = read_krl(DATA / "palletise.src")
    assert d.dat is not None and d.dat.path.endswith("palletise.dat")
    got = [(m.kind, m.target, m.aux, m.tool, m.base, m.velocity, m.approximation, m.fdat) for m in d.motions]
    assert got == [
        ("PTP", "XHOME", None, None, None, 100.0, None, "FHOME"),  # FHOME lives in $config.dat: not known here
        ("PTP", "XP1", None, 1, 0, 100.0, None, "FP1"),
        ("LIN", "XP2", None, 1, 0, 2.0, "C_DIS", "FP2"),
        ("LIN", "XP3", None, 1, 2, 0.5, None, "FP3"),
        ("CIRC", "XP5", "XP4", 1, 2, 0.5, None, "FP5"),
        ("LIN", "MasterSackPos[1,1]", None, 1, 2, 0.2, "C_DIS", "FP5"),
        ("LIN", "MasterSackPos[1,2]", None, 1, 2, 0.2, None, "FP5"),
        ("PTP", f"<line {d.motions[7].line}>", None, 1, 2, 100.0, None, "FP5"),
        ("LIN", "XNOWHERE", None, 1, 2, 0.2, None, "FP5"),
    ]
    assert d.points[d.motions[7].target]["A2"] == -90.0
    assert [r for _, r in d.skipped] == ["PTP_REL: relative motions are not read (their target depends on where "
                                         "the robot is)"]


def test_frames_set_by_variables_are_unknown_not_stale(tmp_path):
    f = tmp_path / "v.src"
    f.write_text("DEF v( )\nBAS(#TOOL,2)\nBAS(#BASE,3)\nLIN XP1\nBAS(#TOOL,nTool)\n$BASE=BASE_DATA[nBase]\nLIN XP2\n"
                 "$TOOL=TOOL_DATA[4]\n$BASE=$NULLFRAME\n$VEL.CP=vel\nLIN XP3\nEND\n")
    d = read_krl(f, strict=True)
    assert [(m.tool, m.base, m.velocity) for m in d.motions] == [(2, 3, None), (None, None, None), (4, 0, None)]


def test_krc2_file_lowercase_cp1252_crlf_and_bom(tmp_path):
    krc2 = ("&ACCESS RVP\r\n&REL 4\r\n&PARAM TEMPLATE = C:\\KRC\\Roboter\\Template\\vorgabe\r\nDEFDAT  mill\r\n"
            ";FOLD EXTERNAL DECLARATIONS;%{PE}%V3.2.0,%MKUKATPBASIS,%CEXT,%VCOMMON,%P\r\n"
            ";ENDFOLD (EXTERNAL DECLARATIONS)\r\n; Fräser Ø 12 mm, 45° angestellt\r\n"
            "decl pos p1={x 10.5,y -2,z 1e3,a 0,b 45,c 0,s 'b010',t 'b000010'}\r\n"
            "DECL E6POS XP2 = { X 1.0 , Y 2.0 , Z 3.0 , A 4.0 , B 5.0 , C 6.0 , S 6 , T 27 }\r\n"
            "DECL FDAT FP2={TOOL_NO 3,BASE_NO 1,IPO_FRAME #BASE}\r\nENDDAT\r\n")
    f = tmp_path / "mill.dat"
    f.write_bytes(krc2.encode("cp1252"))
    d = read_krl(f)
    assert d.points["p1"] == {"X": 10.5, "Y": -2.0, "Z": 1000.0, "A": 0.0, "B": 45.0, "C": 0.0, "S": 2, "T": 2}
    assert d.points["XP2"]["C"] == 6.0 and d.points["XP2"]["T"] == 27 and d.skipped == []
    assert d.lines["XP2"] == 9
    f.write_bytes(b"\xef\xbb\xbf" + krc2.replace("Fräser Ø 12 mm, 45°", "x").encode("utf-8"))
    assert read_krl(f).points["p1"]["S"] == 2


def test_bad_files_are_one_line_errors(tmp_path):
    f = tmp_path / "bin.dat"
    f.write_bytes(b"DEFDAT bin\nDECL E6POS P1={X 1}\n\x00\x01\x02garbage")
    with pytest.raises(InputError, match=r"bin.dat:3: a NUL byte: a binary file"):
        read_krl(f)
    big = tmp_path / "big.dat"
    with big.open("wb") as fh:
        fh.truncate(100 * 2**20)
    with pytest.raises(InputError, match="bytes; at most"):
        read_krl(big)
    with pytest.raises(InputError, match="does not exist"):
        read_krl(tmp_path / "missing.src")
    with pytest.raises(InputError, match="is a folder"):
        read_krl(tmp_path)
    with pytest.raises(InputError, match="is a device; expected a regular file"):
        read_krl("/dev/zero")
    trunc = tmp_path / "t.dat"
    trunc.write_bytes(b"DEFDAT t\r\nDECL E6POS XP1={X 1.0,Y 2.0,Z 3.0,A 0,B 0,C 0,S 2,T 2}\r\nDECL E6POS XP2={X 1.0,Y")
    d = read_krl(trunc)
    assert list(d.points) == ["XP1"] and d.skipped == [(3, "XP2: unbalanced braces: Y has no value and the "
                                                           "aggregate is not closed")]
    braces = tmp_path / "b.dat"
    braces.write_text("DECL E6POS XP1={X 1.0,Y 2.0,Z 3.0,A 0,B 0,C 0,S 2,T 2}}\nDECL E6POS XP2={X 1,Y 2,Z 3,A 0,B 0,C {X 0}}\n")
    d = read_krl(braces)
    assert d.points == {} and [ln for ln, _ in d.skipped] == [1, 2]
    assert "text after the aggregate" in d.skipped[0][1] and "C must be a number" in d.skipped[1][1]


def test_reading_is_one_pass(tmp_path):
    """10^5 declarations read completely (the time is measured in docs/krl.md; tests never assert timings)."""
    n = 100_000
    rng = np.random.default_rng(3)
    x = rng.uniform(-1000, 1000, n).round(3)
    text = "DEFDAT big\n" + "".join(f"DECL E6POS XP{k}={{X {v},Y 1.0,Z 2.0,A 3.0,B 4.0,C 5.0,S 2,T 10}}\n"
                                    for k, v in enumerate(x)) + "ENDDAT\n"
    digits = "1" * 30
    hostile = ("DECL E6POS XH1={" + ",".join(f"X{k} {digits}" for k in range(300)) + "\n"  # never closed
               "DECL E6POS XH2={X " + ",".join([digits] * 300) + ",1x}\n"  # a bad number at the end
               "DECL E6POS XH3={X " + ",".join([digits] * 300) + "}\n")
    f = tmp_path / "big.dat"
    f.write_text(text + hostile)
    d = read_krl(f)
    assert len(d.points) == n and [ln for ln, _ in d.skipped] == [n + 3, n + 4, n + 5]
    np.testing.assert_array_equal([d.points[f"XP{k}"]["X"] for k in range(n)], x)
