"""Path files (CSV rows X Y Z A B C, JSON path objects) and the pose polyline they become.

Oracles: the rows themselves (the path passes every row's pose at its arc-length parameter),
the rotation angle between rows (slerp turns uniformly: half-way in arc length is half the
angle), the demo's paths written and read back, and ``kr16kin view track`` on the file.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import kr16kin.motion.paths as paths_module
from kr16kin.cli import main
from kr16kin.errors import InputError
from kr16kin.motion.pathfile import path_from_dict, path_to_dict, read_path_file
from kr16kin.motion.paths import PosePolyline
from kr16kin.poses import from_kuka, orientation_distance
from kr16kin.study.demo import demo_paths

ROWS = [[450, 50, 950, 0, -140, 0], [600, 0, 1100, 10, -140, 5], [750, -50, 1000, 0, -130, 0]]


def test_path_class_no_longer_shadows_pathlib():
    ns: dict = {}
    exec("from kr16kin.motion.paths import *", ns)  # noqa: S102 - what user code does
    assert "Path" not in ns and "CartesianPath" in ns
    assert not hasattr(paths_module, "Path")


def test_csv_rows_as_excel_writes_them(tmp_path):
    text = "\ufeffX [mm];Y [mm];Z [mm];A [deg];B [deg];C [deg]\r\n" + "".join(
        ";".join(map(str, r)) + "\r\n" for r in ROWS)
    f = tmp_path / "p.csv"
    f.write_bytes(text.encode("utf-8"))
    p = read_path_file(f)
    T = from_kuka(np.array(ROWS, dtype=float))
    assert isinstance(p, PosePolyline)
    seg = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1)
    s_rows = np.concatenate([[0], np.cumsum(seg)]) / seg.sum()
    assert abs(p.length - seg.sum()) < 1e-12
    assert np.abs(p.poses(s_rows) - T).max() < 1e-12  # the path passes every row's pose
    # half-way along a segment, half of the rotation between its two rows
    s_mid = 0.5 * (s_rows[0] + s_rows[1])
    full = orientation_distance(T[0], T[1])
    assert abs(orientation_distance(T[0], p.poses([s_mid])[0]) - full / 2) < 1e-12
    # the same rows with commas, spaces and a comment
    g = tmp_path / "q.txt"
    g.write_text("# demo\n" + "".join(" ".join(map(str, r)) + "\n" for r in ROWS))
    assert np.abs(read_path_file(g).poses(s_rows) - T).max() < 1e-12


@pytest.mark.parametrize(("text", "message"), [
    ("1,2,3,4,5,6\n", "at least 2 rows"),
    ("1,2,3,4,5,6\n1,2,3,4,5\n", "line 2: expected 6 finite numbers"),
    ("1,2,3,4,5,6\n7,8,9,x,1,1\n", "line 2: expected numbers X Y Z A B C"),
    ("X,Y,Z,A,B,C\n1,2,3,4,5,6\n7,8,9,0,1,1\n",
     "line 1: the header 'X,Y,Z,A,B,C' does not name the unit of X, Y, Z, A, B, C"),
    ("1,2,3,4,5,6\n1,2,3,9,9,9\n", "poses 0 and 1 are at the same position"),
    ("1,2,3,nan,5,6\n7,8,9,0,1,1\n", "line 1: expected numbers X Y Z A B C .ASCII digits., got 'nan'"),
])
def test_bad_csv_rows(tmp_path, text, message):
    f = tmp_path / "p.csv"
    f.write_text(text)
    with pytest.raises(InputError, match=message):
        read_path_file(f)


def test_a_header_with_units_sets_them(tmp_path):
    """Metres and radians by name, columns in another order, an extra column: the same path as mm/deg rows
    (what ``kr16kin program`` reads, too)."""
    T = from_kuka(np.array(ROWS, dtype=float))
    abc = np.radians(np.array(ROWS, dtype=float)[:, 3:])
    f = tmp_path / "m.csv"
    f.write_text("point,c_rad,x_m,y_m,z_m,a_rad,b_rad\n" + "".join(
        f"p{k},{float(abc[k, 2])!r},{float(T[k, 0, 3])!r},{float(T[k, 1, 3])!r},{float(T[k, 2, 3])!r},"
        f"{float(abc[k, 0])!r},{float(abc[k, 1])!r}\n"
        for k in range(len(ROWS))))
    p = read_path_file(f)
    q = read_path_file(_csv(tmp_path))
    s = np.linspace(0, 1, 21)
    assert np.abs(p.poses(s) - q.poses(s)).max() < 1e-12


def test_not_utf8_path_file(tmp_path):
    f = tmp_path / "p.csv"
    f.write_bytes("# Bahn Köln\n1,2,3,0,0,0\n4,5,6,0,0,0\n".encode("latin-1"))
    with pytest.raises(InputError, match="not UTF-8"):
        read_path_file(f)


def test_demo_paths_round_trip_through_json(tmp_path, kr16):
    s = np.linspace(0, 1, 101)
    for name, path in demo_paths(kr16).items():
        d = path_to_dict(path)
        assert d["format"] == "kr16kin.path" and d["type"] == name
        f = tmp_path / f"{name}.json"
        f.write_text(json.dumps(d))
        back = read_path_file(f)
        assert type(back) is type(path) and abs(back.length - path.length) < 1e-12
        assert np.abs(back.poses(s) - path.poses(s)).max() < 1e-12
    poly = read_path_file(_csv(tmp_path))
    back = path_from_dict(json.loads(json.dumps(path_to_dict(poly))))
    assert np.abs(back.poses(s) - poly.poses(s)).max() < 1e-12


def test_hand_written_json_objects(kr16):
    R = Rotation.from_euler("ZYX", [0, -140, 0], degrees=True).as_matrix()
    arc = path_from_dict({"type": "arc", "through_m": [[0.45, 0.05, 1.0], [0.6, 0.0, 1.12], [0.75, -0.05, 1.0]],
                          "rotation_abc_deg": [0, -140, 0]})
    ref = demo_paths(kr16)["arc"]
    assert abs(arc.length - ref.length) < 1e-12 and np.abs(arc.rotations([0.3])[0] - R).max() < 1e-12
    with pytest.raises(InputError, match="needs the key 'end_m'"):
        path_from_dict({"type": "line", "start_m": [0, 0, 1]})
    with pytest.raises(InputError, match="'type' must be"):
        path_from_dict({"type": "spline"})
    with pytest.raises(InputError, match="'start_m' must be 3 finite numbers"):
        path_from_dict({"type": "line", "start_m": [0, 0], "end_m": [1, 0, 0]})
    with pytest.raises(InputError, match="not a path"):
        path_from_dict({"format": "kr16kin.ik", "type": "line"})


def _csv(tmp_path):
    f = tmp_path / "rows.csv"
    f.write_text("".join(",".join(map(str, r)) + "\n" for r in ROWS))
    return f


def test_view_track_follows_a_path_file(tmp_path, capsys):
    out = tmp_path / "t.html"
    assert main(["view", "track", "--path", str(_csv(tmp_path)), "--points", "7", "--samples", "40",
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "rows.csv, branch" in text and out.stat().st_size > 10_000
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2\n")
    assert main(["view", "track", "--path", str(bad), "-o", str(tmp_path / "u.html")]) == 3
    assert "line 1" in capsys.readouterr().err and not (tmp_path / "u.html").exists()


def test_view_track_default_speed_is_the_demos():
    from kr16kin.cli import build_parser
    from kr16kin.study.demo import DEFAULT_SPEED

    args = build_parser().parse_args(["view", "track"])
    demo = build_parser().parse_args(["demo"])
    assert args.speed == DEFAULT_SPEED == demo.speed
