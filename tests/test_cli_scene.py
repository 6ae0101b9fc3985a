"""``--scene cell.toml`` on ``kr16kin ik`` and ``kr16kin view``, checked against robot.ik and direct queries."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest

from kr16kin.cli import main
from kr16kin.poses import to_kuka
from kr16kin.study.cell import demo_cell
from kr16kin.study.demo import demo_paths

CELL = str(resources.files("kr16kin.study") / "cell.toml")


@pytest.fixture(scope="module")
def pose_mm_deg(kr16):
    T = demo_paths(kr16)["line"].poses(np.array([0.5]))[0]
    return [f"{x:.6f}" for x in to_kuka(T)]


def test_ik_json_flags_each_solution(kr16, pose_mm_deg, capsys):
    assert main(["ik", *pose_mm_deg, "--kuka", "--scene", CELL, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    cell = demo_cell()
    assert d["solutions"]
    for s in d["solutions"]:
        hits = kr16.collisions(np.array(s["q_rad"]), cell)
        assert (s["collision"] is None) == (not hits)
        assert s["collision"] is None or tuple(s["collision"]) in hits


def test_ik_table_and_collision_free(kr16, pose_mm_deg, capsys):
    assert main(["ik", *pose_mm_deg, "--kuka", "--scene", CELL]) == 0
    out = capsys.readouterr().out
    assert "collision" in out and "link_2 vs pillar" in out and "free" in out
    assert main(["ik", *pose_mm_deg, "--kuka", "--scene", CELL, "--collision-free"]) == 0
    out = capsys.readouterr().out
    assert "solutions dropped as colliding (link_2 vs pillar:" in out and "link_2 vs pillar  " not in out


def test_bad_scene_file_is_an_error_not_a_traceback(tmp_path, pose_mm_deg, capsys):
    f = tmp_path / "cell.toml"
    f.write_text('[[obstacle]]\ntype = "box"\nsize = [1, 1, 1]\n')
    assert main(["ik", *pose_mm_deg, "--kuka", "--scene", str(f)]) == 3  # input file
    err = capsys.readouterr().err
    assert "kr16kin ik: error:" in err and "declare the units" in err


def test_view_ik_and_track_draw_the_cell(tmp_path, pose_mm_deg, capsys):
    out = tmp_path / "b.html"
    assert main(["view", "ik", *pose_mm_deg, "--kuka", "--scene", CELL, "--layout", "overlay", "-o", str(out)]) == 0
    text = out.read_text()
    for name in ("table", "pillar", "collision: link_2 vs pillar"):
        assert name in text
    out = tmp_path / "t.html"
    assert main(["view", "track", "--path", "arc", "--scene", CELL, "-o", str(out), "--samples", "60"]) == 0
    assert "no collision in KR 16-2 demo cell (60 samples)" in out.read_text()


def test_docs_example_runs(tmp_path, monkeypatch):
    """The Python example of docs/collisions.md runs as written."""
    import re
    from pathlib import Path

    text = (Path(__file__).parent.parent / "docs" / "collisions.md").read_text()
    monkeypatch.chdir(tmp_path)
    for code in re.findall(r"```python\n(.*?)```", text, re.S):
        exec(compile(code, "docs/collisions.md", "exec"), {})
