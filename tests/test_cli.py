"""The command line: info and fk (other commands are tested beside their modules)."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest

from kr16kin.cli import main
from kr16kin.poses import from_kuka


def test_info_text(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "base -> tool0, 6 revolute joints" in out
    assert "joint_a4" in out and "-350.0" in out
    assert "KUKA  X 1768.000  Y 0.000  Z 640.000 mm" in out


def test_info_json(capsys, kr16):
    assert main(["info", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert [j["name"] for j in d["joints"]] == kr16.joint_names
    np.testing.assert_allclose(np.array(d["zero_pose_flange"])[:3, 3], [1.768, 0, 0.64], atol=1e-12)
    assert d["moving_mass_kg"] == pytest.approx(sum(j["mass_kg"] for j in d["joints"]))


def test_fk_json_matches_robot(capsys, kr16):
    q_deg = [10, -80, 95, 30, 40, -60]
    assert main(["fk", *map(str, q_deg), "--deg", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    T = kr16.fk(np.radians(q_deg))
    np.testing.assert_allclose(d["pose"], T, atol=1e-12)
    k = d["kuka"]
    np.testing.assert_allclose(from_kuka(k["X_mm"], k["Y_mm"], k["Z_mm"], k["A_deg"], k["B_deg"], k["C_deg"]), T,
                               atol=1e-12)
    assert d["within_limits"] is True


def test_fk_text_flags_out_of_limits(capsys):
    assert main(["fk", "0", "1", "0", "0", "0", "0"]) == 0  # A2 = 1 rad > 35 deg
    assert "outside joint limits" in capsys.readouterr().out


def test_bad_urdf_is_an_error_message(capsys, tmp_path):
    p = tmp_path / "bad.urdf"
    p.write_text("<robot")
    assert main(["info", "--urdf", str(p)]) == 1
    err = capsys.readouterr().err
    assert "bad.urdf" in err and "not valid XML" in err


def test_console_script():
    assert shutil.which("kr16kin"), "the kr16kin console script is not on PATH: install the package"
    out = subprocess.run(["kr16kin", "fk", "0", "0", "0", "0", "0", "0", "--json"], capture_output=True, text=True,
                         check=True).stdout
    np.testing.assert_allclose(np.array(json.loads(out)["pose"])[:3, 3], [1.768, 0, 0.64], atol=1e-12)
