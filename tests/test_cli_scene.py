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
    """The table's collision column is robot.ik's flag per solution; --collision-free drops the flagged ones."""
    T = demo_paths(kr16)["line"].poses(np.array([0.5]))[0]
    r = kr16.ik(T, scene=demo_cell())
    labels = [("free" if c is None else f"{c[0]} vs {c[1]}") for c in r.collisions]
    assert main(["ik", *pose_mm_deg, "--kuka", "--scene", CELL]) == 0
    rows = [ln for ln in capsys.readouterr().out.splitlines() if ln[:3].strip().isdigit()]
    assert [ln.split("  ")[-1].strip() for ln in rows] == labels
    assert main(["ik", *pose_mm_deg, "--kuka", "--scene", CELL, "--collision-free"]) == 0
    out = capsys.readouterr().out
    n_hit = sum(lb != "free" for lb in labels)
    if n_hit:
        assert f"{n_hit} of {len(labels)} solutions dropped as colliding (" in out
    assert sum(ln[:3].strip().isdigit() for ln in out.splitlines()) == len(labels) - n_hit


def test_bad_scene_file_is_an_error_not_a_traceback(tmp_path, pose_mm_deg, capsys):
    f = tmp_path / "cell.toml"
    f.write_text('[[obstacle]]\ntype = "box"\nsize = [1, 1, 1]\n')
    assert main(["ik", *pose_mm_deg, "--kuka", "--scene", str(f)]) == 3  # input file
    err = capsys.readouterr().err
    assert "kr16kin ik: error:" in err and "declare the units" in err


def test_view_ik_and_track_draw_the_cell(kr16, tmp_path, pose_mm_deg, capsys):
    out = tmp_path / "b.html"
    assert main(["view", "ik", *pose_mm_deg, "--kuka", "--scene", CELL, "--layout", "overlay", "-o", str(out)]) == 0
    text = out.read_text()
    r = kr16.ik(demo_paths(kr16)["line"].poses(np.array([0.5]))[0], scene=demo_cell())
    hits = {f"collision: {c[0]} vs {c[1]}" for c in r.collisions if c}
    assert "table" in text and hits and all(h in text for h in hits)  # the labels are robot.ik's flags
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


def test_ik_clearance_mm_counts_near_as_colliding(kr16, pose_mm_deg, capsys):
    """--clearance 8: each solution is flagged exactly when robot.distance (coal, signed) is under 8 mm."""
    assert main(["ik", *pose_mm_deg, "--kuka", "--scene", CELL, "--json", "--clearance", "8"]) == 0
    d = json.loads(capsys.readouterr().out)
    cell = demo_cell()
    for s in d["solutions"]:
        q = np.array(s["q_rad"])
        near = kr16.collisions(q, cell, clearance=0.008)
        assert (s["collision"] is None) == (not near)
        assert (not near) == (kr16.distance(q, cell).distance >= 0.008 - 1e-6)
    with pytest.raises(SystemExit) as e:
        main(["ik", *pose_mm_deg, "--kuka", "--scene", CELL, "--clearance", "-1"])
    assert e.value.code == 2
