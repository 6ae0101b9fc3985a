"""``kr16kin program`` and ``--base-frame`` on ``fk``/``ik``: files written, read back, and the E6POS
checked against FK with the tool and base given on the command line."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest

from kr16kin.cli import main
from kr16kin.export.krl import read_krl, read_positions
from kr16kin.motion.tracking import track_path
from kr16kin.poses import from_kuka, to_kuka
from kr16kin.study.demo import HOME, demo_paths

TOOL = ["0", "0", "100", "0", "0", "0"]
BASE = ["600", "-100", "500", "90", "0", "0"]


def test_program_line_with_tool_and_base(tmp_path, capsys, kr16):
    out = tmp_path / "weld1.src"
    rc = main(["program", "line", "--branch", "front/up/noflip", "-o", str(out), "--tool", *TOOL, "--tool-no", "1",
               "--base-frame", *BASE, "--base-no", "2", "--vel", "0.4", "--points", "11"])
    text = capsys.readouterr().out
    assert rc == 0 and "cycle time along the path: time-optimal" in text and str(out) in text
    src = out.read_text()
    assert "DEF weld1( )" in src and "BAS(#CP_PARAMS,0.4)" in src and src.count("\nLIN XP") == 10
    assert "INTERRUPT ON 3" in src and "Tool[1] Base[2]" in src
    d = read_krl(out.with_suffix(".dat"))
    assert {(v["TOOL_NO"], v["BASE_NO"]) for k, v in d.data.items() if k.startswith("FP")} == {("1", "2")}
    pts = d.points
    robot = kr16.with_tool(from_kuka(*map(float, TOOL)))
    tr = track_path(robot, demo_paths(robot)["line"], 11, q_start=HOME)
    q = tr.branches[0].q
    T = robot.fk(q, base_frame=from_kuka(*map(float, BASE)))
    for k in range(2, 12):
        p = pts[f"XP{k}"]
        np.testing.assert_allclose([p[c] for c in "XYZ"], to_kuka(T[k - 1])[:3], atol=1e-3)


def test_program_from_its_own_dat_and_a_csv(tmp_path, capsys):
    first = tmp_path / "a.src"
    assert main(["program", "arc", "--branch", "6", "-o", str(first), "--base-frame", *BASE, "--base-no", "1"]) == 0
    assert "CIRC XP2, XP3 C_DIS" in first.read_text()
    again = tmp_path / "b.src"
    assert main(["program", str(first.with_suffix(".dat")), "--branch", "back/down/noflip", "-o", str(again),
                 "--base-frame", *BASE, "--base-no", "1"]) == 0
    decl = [ln for ln in first.with_suffix(".dat").read_text().splitlines() if ln.startswith("DECL E6")]
    assert decl == [ln for ln in again.with_suffix(".dat").read_text().splitlines() if ln.startswith("DECL E6")]
    pts = read_positions(first.with_suffix(".dat"))
    rows = [",".join(str(pts[f"XP{k}"][c]) for c in "XYZABC") for k in range(2, 22)]
    csv = tmp_path / "poses.csv"
    csv.write_bytes(("\ufeff# from Excel\r\nx_mm,y_mm,z_mm,a_deg,b_deg,c_deg\r\n" + "\r\n".join(rows) + "\r\n")
                    .encode())
    capsys.readouterr()
    assert main(["program", str(csv), "--branch", "6", "-o", str(tmp_path / "c.src"), "--base-frame", *BASE,
                 "--base-no", "1"]) == 0
    assert "20 points" in capsys.readouterr().out
    got = read_positions(tmp_path / "c.dat")
    for k in range(2, 21):  # the CSV's first row is the program's XP1
        assert all(abs(got[f"XP{k}"][c] - pts[f"XP{k + 1}"][c]) < 1e-3 for c in "XYZABC")


def test_program_from_a_hand_written_dat_without_fdat(tmp_path, capsys):
    """A .dat of plain E6POS (no FDAT): its points are TCP poses in --base-frame, as a CSV's are."""
    f = tmp_path / "plain.dat"
    f.write_text("DEFDAT plain\n" + "".join(f"DECL E6POS XP{k}={{X {-35.0 + 5 * k},Y 45.0,Z 157.5,A 180,B -40,C 180,"
                                             f"S 2,T 43}}\n" for k in range(1, 6)) + "ENDDAT\n")
    assert main(["program", str(f), "--branch", "front/up/noflip", "-o", str(tmp_path / "p.src"), "--expert",
                 "--base-frame", "500", "0", "800", "0", "0", "0"]) == 0
    got = read_krl(tmp_path / "p.src").dat
    assert [round(got.points[f"XP{k}"]["X"], 3) for k in range(2, 6)] == [-25.0, -20.0, -15.0, -10.0]
    assert got.frames["FBASE"]["Z"] == 800.0


def test_program_errors(tmp_path, capsys):
    assert main(["program", "line", "--branch", "front/down/noflip", "-o", str(tmp_path / "x.src")]) == 1
    assert "cannot follow the whole path" in capsys.readouterr().err
    assert main(["program", "line", "--branch", "sideways", "-o", str(tmp_path / "x.src")]) == 2  # usage
    assert "unknown branch 'sideways'" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("x_mm,y_mm,z_mm,a_deg,b_deg\n1,2,3,4,5\n")
    assert main(["program", str(bad), "--branch", "0", "-o", str(tmp_path / "x.src")]) == 3  # input file
    assert "does not name the unit of C" in capsys.readouterr().err
    assert main(["program", "line", "--branch", "0", "-o", str(tmp_path / "9lives.src")]) == 2  # usage
    assert "KRL identifier" in capsys.readouterr().err


@pytest.mark.parametrize("cmd", ["fk", "ik"])
def test_base_frame_flag(cmd, capsys):
    if cmd == "fk":
        assert main(["fk", "0", "-90", "90", "0", "0", "0", "--deg", "--base-frame", "1000", "0", "1000", "0", "0",
                     "0"]) == 0
        assert "KUKA  X 88.000  Y 0.000  Z 320.000 mm" in capsys.readouterr().out  # flange at home: 1088, 0, 1320
    else:
        assert main(["ik", "88", "0", "320", "0", "90", "0", "--kuka", "--base-frame", "1000", "0", "1000", "0",
                     "0", "0"]) == 0
        assert "   0.0000   -90.0000    90.0000" in capsys.readouterr().out


DATA = Path(__file__).parent / "data" / "krl"


def _snapshot(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir() if p.is_file()}


def test_program_never_overwrites_an_input_and_writes_a_pair_or_nothing(tmp_path, capsys):
    a = tmp_path / "in.src"
    assert main(["program", "line", "--branch", "0", "--points", "5", "-o", str(a)]) == 0
    before = _snapshot(tmp_path)
    capsys.readouterr()
    assert main(["program", str(tmp_path / "in.dat"), "--branch", "1", "-o", str(a)]) == 4  # its .dat is the input
    err = capsys.readouterr().err
    assert "is also an input" in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert _snapshot(tmp_path) == before
    (tmp_path / "x.src").write_text("keep me")
    (tmp_path / "x.dat").mkdir()  # the .dat cannot be written: the existing .src stays as it was
    assert main(["program", "line", "--branch", "0", "--points", "5", "-o", str(tmp_path / "x.src")]) == 4
    assert (tmp_path / "x.src").read_text() == "keep me" and "is a folder" in capsys.readouterr().err
    assert main(["program", "line", "--branch", "0", "--points", "5", "-o", str(tmp_path / "no" / "p.src")]) == 4
    assert "does not exist" in capsys.readouterr().err and not (tmp_path / "no").exists()
    assert main(["program", "line", "--branch", "0", "--points", "5", "-o", "/dev/null"]) == 4
    assert "not a regular file" in capsys.readouterr().err and not Path("/dev/null.src").exists()
    assert main(["program", "line", "--branch", "0", "--points", "5", "-o", str(tmp_path / "p.txt")]) == 4
    assert main(["program", "line", "--branch", "0", "--points", "5", "-o", str(tmp_path / "in.src"),
                 "--no-clobber"]) == 4
    assert not [p for p in tmp_path.iterdir() if ".kr16kin-" in p.name]  # no temporaries after any error
    assert _snapshot(tmp_path) == {**before, "x.src": hashlib.sha256(b"keep me").hexdigest()}


def test_pair_is_restored_when_the_second_rename_fails(tmp_path, monkeypatch, capsys):
    import os

    out = tmp_path / "p.src"
    out.write_text("old src")
    out.with_suffix(".dat").write_text("old dat")
    real_replace = os.replace
    calls = []

    def failing(a, b):
        calls.append((a, b))
        if str(b).endswith("p.dat") and ".kr16kin-" in str(a) and "-old-" not in str(a):  # the new .dat only
            raise OSError(28, "No space left on device")
        return real_replace(a, b)

    monkeypatch.setattr("kr16kin.cli.outputs.os.replace", failing)
    assert main(["program", "line", "--branch", "0", "--points", "5", "-o", str(out)]) == 4
    assert "No space left on device" in capsys.readouterr().err
    assert out.read_text() == "old src" and out.with_suffix(".dat").read_text() == "old dat"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.dat", "p.src"]


def test_csv_field_over_128_kib_is_one_line(tmp_path, capsys):
    f = tmp_path / "big.csv"
    f.write_text("x_mm,y_mm,z_mm,a_deg,b_deg,c_deg\n1,2,3,4,5,6\n\"" + "9" * 140_000 + "\",2,3,4,5,6\n")
    assert main(["program", str(f), "--branch", "0", "-o", str(tmp_path / "p.src")]) == 3
    err = capsys.readouterr().err
    assert "field larger than field limit" in err and len(err.strip().splitlines()) == 1
    f.write_text("x_mm,y_mm,z_mm,a_deg,b_deg,c_deg\n1,2,3,4,5,6\n4_65.0,2,3,4,5,6\n")
    assert main(["program", str(f), "--branch", "0", "-o", str(tmp_path / "p.src")]) == 3
    assert "line 3: expected numbers X Y Z A B C (ASCII digits), got '4_65.0'" in capsys.readouterr().err


def test_program_from_a_src_in_several_bases(tmp_path, capsys):
    for name in ("palletise.src", "palletise.dat", "config.dat"):
        shutil.copy(DATA / name, tmp_path / name)
    src = tmp_path / "palletise.src"
    src.write_text(src.read_text().replace("LIN XNOWHERE\n", "").replace("LIN MasterSackPos[1, 2]\n", "")
                   .replace("PTP {A1 0.0,A2 -90.0,A3 90.0,A4 0.0,A5 0.0,A6 0.0}\n", ""))
    out = tmp_path / "again.src"
    assert main(["program", str(src), "--branch", "front/up/noflip", "-o", str(out)]) == 3
    assert "XHOME is declared in none of" in capsys.readouterr().err  # XHOME and the frames are in $config.dat
    assert main(["program", str(src), "--config", str(tmp_path / "config.dat"), "--branch", "0", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "3 paths in different tools or bases (never merged)" in err and "--segment" in err
    assert "path 3: 4 points (lines 50-62) in tool TOOL_DATA[1], base BASE_DATA[2]" in err
    assert main(["program", str(src), "--config", str(tmp_path / "config.dat"), "--segment", "3", "--branch",
                 "front/up/noflip", "-o", str(out)]) == 0
    d = read_krl(out)
    assert [(m.tool, m.base) for m in d.motions] == [(1, 2)] * 4  # the input's tool and base numbers
    pin, pout = read_krl(src).dat.points, d.dat.points
    for a, b in (("XP4", "XP2"), ("XP5", "XP3"), ("MasterSackPos[1,1]", "XP4")):  # the same poses in the same frames
        assert all(abs(pout[b][c] - pin[a][c]) < 1e-3 for c in "XYZABC")
    assert "XNOWHERE" not in src.read_text() and not out.with_name("again.dat").read_text().count("E1 ")


def test_program_speeds_against_the_machine_limits(tmp_path, capsys):
    out = tmp_path / "p.src"
    assert main(["program", "line", "--branch", "0", "--points", "5", "-o", str(out), "--vel", "3.5"]) == 2
    assert "$VEL.CP = 3.5 m/s is above the machine's limit 3 m/s (the KR 16's $VEL_MA.CP)" in capsys.readouterr().err
    m = tmp_path / "machine.dat"
    m.write_text("&ACCESS RVP\nDEFDAT $MACHINE PUBLIC\n$VEL_MA={CP 2.0,ORI1 400.0,ORI2 400.0}\nENDDAT\n")
    assert main(["program", "line", "--branch", "0", "--points", "5", "-o", str(out), "--vel", "2.5",
                 "--machine", str(m)]) == 2
    assert f"above the machine's limit 2 m/s ($VEL_MA/$ACC_MA of {m})" in capsys.readouterr().err
    assert main(["program", "line", "--branch", "0", "--points", "5", "-o", str(out), "--tool", *TOOL]) == 2
    assert "--tool needs --tool-no N" in capsys.readouterr().err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["machine.dat"]
