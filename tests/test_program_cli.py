"""``kr16kin program`` and ``--base-frame`` on ``fk``/``ik``: files written, read back, and the E6POS
checked against FK with the tool and base given on the command line."""

from __future__ import annotations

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


def test_program_errors(tmp_path, capsys):
    assert main(["program", "line", "--branch", "front/down/noflip", "-o", str(tmp_path / "x.src")]) == 1
    assert "cannot follow the whole path" in capsys.readouterr().err
    assert main(["program", "line", "--branch", "sideways", "-o", str(tmp_path / "x.src")]) == 2  # usage
    assert "unknown branch 'sideways'" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("x_mm,y_mm,z_mm,a_deg,b_deg\n1,2,3,4,5\n")
    assert main(["program", str(bad), "--branch", "0", "-o", str(tmp_path / "x.src")]) == 3  # input file
    assert "lacks a c_deg or c_rad column" in capsys.readouterr().err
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
