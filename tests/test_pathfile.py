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


def _kuka_by_scipy(rows_mm_deg):
    """Poses [m] of rows X Y Z [mm] A B C [deg] by scipy (R = Rz(A) Ry(B) Rx(C)), not by kr16kin."""
    rows = np.asarray(rows_mm_deg, dtype=float)
    T = np.tile(np.eye(4), (len(rows), 1, 1))
    T[:, :3, :3] = Rotation.from_euler("ZYX", rows[:, 3:], degrees=True).as_matrix()
    T[:, :3, 3] = rows[:, :3] / 1000.0
    return T


# what a spreadsheet, a script and kr16kin program's users write: Excel "CSV UTF-8" (BOM, CRLF,
# semicolons in a German locale), a plain csv.writer file with the program's header and extra
# columns, tabs, metres and radians
_WRITTEN = {
    "excel_semicolons.csv": ("\ufeffx_mm;y_mm;z_mm;a_deg;b_deg;c_deg\r\n" + "".join(
        ";".join(map(str, r)) + "\r\n" for r in ROWS)).encode("utf-8"),
    "program_header.csv": ("name,x_mm,y_mm,z_mm,a_deg,b_deg,c_deg,note\r\n" + "".join(
        f'"P{k}",' + ",".join(map(str, r)) + ',"weld; seam"\r\n' for k, r in enumerate(ROWS))).encode("utf-8"),
    "tabs.tsv": ("".join("\t".join(map(str, r)) + "\n" for r in ROWS)).encode("ascii"),
    "metres_radians.csv": ("X_M,Y_M,Z_M,A_RAD,B_RAD,C_RAD\n" + "".join(
        ",".join(repr(v / 1000.0) for v in r[:3]) + "," + ",".join(repr(float(np.radians(v))) for v in r[3:]) + "\n"
        for r in ROWS)).encode("ascii"),
}


@pytest.mark.parametrize("name", sorted(_WRITTEN))
def test_pose_rows_of_files_as_others_write_them(tmp_path, name):
    from kr16kin.cli.program import read_path_file as program_reader
    from kr16kin.motion.pathfile import read_pose_rows

    f = tmp_path / name
    f.write_bytes(_WRITTEN[name])
    want = _kuka_by_scipy(ROWS)
    assert np.abs(read_pose_rows(f) - want).max() < 1e-12
    assert np.abs(program_reader(f) - want).max() < 1e-12  # kr16kin program reads the same file the same way
    assert np.abs(read_path_file(f).poses([0.0, 1.0]) - want[[0, -1]]).max() < 1e-12


def test_pose_rows_keep_points_that_only_turn_the_tool(tmp_path):
    from kr16kin.motion.pathfile import read_pose_rows

    rows = [ROWS[0], ROWS[0][:3] + [30, -140, 0], ROWS[1]]  # accuracy points: the same position, turned
    f = tmp_path / "turn.csv"
    f.write_text("x_mm,y_mm,z_mm,a_deg,b_deg,c_deg\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    assert np.abs(read_pose_rows(f) - _kuka_by_scipy(rows)).max() < 1e-12
    with pytest.raises(InputError, match="same position"):  # not a path of the TCP
        read_path_file(f)


@pytest.mark.parametrize(("text", "message"), [
    ("x_mm;y_mm;z_mm;a_deg;b_deg;c_deg\r\n450,5;50;950;0;-140;0\r\n600;0;1100;0;-140;0\r\n",
     r"line 2: '450,5' has a decimal comma"),
    ("x_mm,x_m,y_mm,z_mm,a_deg,b_deg,c_deg\n1,0.001,2,3,4,5,6\n7,0.007,8,9,0,1,1\n", "X is named twice"),
    ("x_mm,y_mm,z_mm,a_deg,b_deg\n1,2,3,4,5\n6,7,8,9,0\n", "does not name the unit of C"),
    ('x_mm,y_mm,z_mm,a_deg,b_deg,c_deg\n1,2,3,4,5,6\n"' + "9" * 140_000 + '",2,3,4,5,6\n',
     "line 3: cannot be read as CSV .field larger than field limit"),
])
def test_pose_rows_refused_with_one_line(tmp_path, text, message):
    from kr16kin.motion.pathfile import read_pose_rows

    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(InputError, match=message) as exc:
        read_pose_rows(f)
    assert len(str(exc.value).splitlines()) == 1


def test_write_csv_reads_back_with_the_csv_module(tmp_path):
    import csv

    from kr16kin.motion.pathfile import write_csv

    f = write_csv(tmp_path / "t.csv", ["k", "t_s", "name"], [[0, 0.1, "front/up"], [1, 1 / 3, "back"]])
    raw = f.read_bytes()
    assert raw.count(b"\r\n") == 3  # the csv module's (and Excel's) line ends
    with f.open(newline="") as fh:
        got = list(csv.reader(fh))
    assert got == [["k", "t_s", "name"], ["0", "0.1", "front/up"], ["1", "0.333333333333", "back"]]
