"""``kr16kin reach``: the stored map, the summary recomputed from it, the figure and the browser page."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kr16kin.cli import main
from kr16kin.reach import capability_map, cone, open_map


def _run(capsys, *argv: str) -> dict:
    assert main(["reach", *argv]) == 0
    return json.loads(capsys.readouterr().out)


def test_reach_cli_writes_the_map_and_a_true_summary(kr16, tmp_path, capsys):
    store = tmp_path / "kr16.zarr"
    s = _run(capsys, "--resolution", "0.3", "--orientations", "8", "--down", "--cone-deg", "20", "-o", str(store),
             "--figure", str(tmp_path / "slices.png"), "--html", str(tmp_path / "map.html"), "--threads", "2",
             "--json")
    ds = open_map(store)
    ref = capability_map(kr16, resolution=0.3, orientations=cone(8, half_angle=np.radians(20)))
    assert np.array_equal(ds["index"].values, ref["index"].values)
    idx = ref["index"].values
    assert s["reachable_volume_m3"] == pytest.approx((idx > 0).sum() * 0.3**3)
    assert s["dexterous_volume_m3"] == pytest.approx((idx == 1).sum() * 0.3**3)
    per = ref["branch_index"].values
    for i, name in enumerate(ref.branch.values):
        assert s["branch_volume_m3"][name] == pytest.approx((per[..., i] > 0).sum() * 0.3**3)
    assert s["poses_solved"] == ds.attrs["poses_solved"] > 0
    assert "cone" in s["orientation_sampling"] or "given" in s["orientation_sampling"]
    assert (tmp_path / "slices.png").stat().st_size > 10_000
    page = (tmp_path / "map.html").read_text()
    assert "capability map" in page and "reached voxels" in page


def test_reach_cli_text_summary(tmp_path, capsys):
    assert main(["reach", "--resolution", "0.4", "--orientations", "4", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "reachable volume" in out and "front/up/noflip" in out and "poses solved" in out


def test_reach_cli_bad_input(capsys):
    with pytest.raises(SystemExit) as exc:  # usage, from the option's own type
        main(["reach", "--orientations", "0"])
    assert exc.value.code == 2 and "--orientations" in capsys.readouterr().err
    assert main(["reach", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "-o STORE" in capsys.readouterr().err


def test_reach_cli_outputs_are_checked_first_and_replaced_whole(tmp_path, capsys):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(__import__("kr16kin").Robot.kr16().urdf_path.read_text())
    assert main(["reach", "--urdf", str(urdf), "-o", str(urdf), "--no-progress"]) == 4  # an input: refused
    assert "input" in capsys.readouterr().err
    assert main(["reach", "--resolution", "0.4", "-o", str(tmp_path / "none" / "m.zarr"), "--no-progress"]) == 4
    assert "does not exist" in capsys.readouterr().err
    store = tmp_path / "m.zarr"
    assert main(["reach", "--resolution", "0.5", "--orientations", "2", "-o", str(store), "--no-progress"]) == 0
    assert "wrote" in capsys.readouterr().out
    first = open_map(store)["index"].values
    assert main(["reach", "--resolution", "0.5", "--orientations", "2", "-o", str(store), "--no-clobber",
                 "--no-progress"]) == 4
    assert "--no-clobber" in capsys.readouterr().err
    assert main(["reach", "--resolution", "0.4", "--orientations", "2", "-o", str(store), "--no-progress"]) == 0
    assert "replaced" in capsys.readouterr().out
    again = open_map(store)["index"].values
    assert again.shape != first.shape  # the old store was replaced, not merged into
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no staging left


@pytest.mark.slow
def test_reach_cli_on_a_local_cluster(tmp_path, capsys):
    pytest.importorskip("distributed")
    s = _run(capsys, "--resolution", "0.4", "--orientations", "4", "--workers", "1", "-o", str(tmp_path / "c.zarr"),
             "--json")
    assert "Dask workers" in s["where"]
    local = capability_map(__import__("kr16kin").Robot.kr16(), resolution=0.4, orientations=4)
    assert np.array_equal(open_map(tmp_path / "c.zarr")["index"].values, local["index"].values)
