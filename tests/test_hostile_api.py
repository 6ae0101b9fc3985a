"""Hostile input through the Python API: each refusal is the package's own exception, on one line,
naming the field; no other exception type escapes (RecursionError, TypeError, OverflowError,
MemoryError, a plain ValueError from ``float()``...).

Inputs are generated the way a hostile (or careless) user writes them: cell TOML nested 500 deep,
``type = ["box"]``, ``scale = ["a", 1, 1]``, 400-digit integers, unknown keys; path files with
Python-only number syntax (``4_65.0``, Arabic and full-width digits, which ``float()`` takes),
``x_deg`` headers, repeated JSON keys, deep or huge JSON; constructors given text, bools and nested
lists; timing options given ``"yes"``; NaN in a pose. The oracle for "is it a number" is the ASCII
grammar itself, checked against Python's ``float`` on the strings it shares with it.
"""

from __future__ import annotations

import json
import os
import sys

import numpy as np
import pytest

from kr16kin import Robot
from kr16kin.dynamics import Payload
from kr16kin.errors import InputError, SceneError
from kr16kin.motion.pathfile import MAX_ROWS, parse_number, path_from_dict, read_path_file
from kr16kin.poses import as_pose, as_poses
from kr16kin.cell.scene import MAX_EXTENT, Box, Cylinder, Mesh, Scene, Sphere

UNITS = '[units]\nlength = "mm"\nangle = "deg"\n'
BOX = '[[obstacle]]\nname = "table"\ntype = "box"\nsize = [700, 900, 750]\nxyz = [800, 0, 375]\n'


def _one_line(exc: pytest.ExceptionInfo, *words: str) -> str:
    msg = str(exc.value)
    assert "\n" not in msg, msg
    assert len(msg) < 400, msg
    for w in words:
        assert w in msg, (w, msg)
    return msg


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.kr16()


@pytest.fixture(scope="module")
def mesh_file(tmp_path_factory) -> str:
    p = tmp_path_factory.mktemp("mesh") / "tri.stl"
    p.write_text("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
                 "endloop\nendfacet\nendsolid t\n")
    return str(p)


# ---------------------------------------------------------------- cell TOML (Scene.loads / Scene.load)

CELLS = [
    ("nested 500 deep", UNITS + "x = " + "[" * 500 + "]" * 500 + "\n", "nested too deeply"),
    ("inline tables 400 deep", UNITS + "x = " + "{a = " * 400 + "1" + "}" * 400 + "\n", "nested too deeply"),
    ("type is a list", UNITS + '[[obstacle]]\ntype = ["box"]\nsize = [1, 1, 1]\n', "type"),
    ("type is a table", UNITS + '[[obstacle]]\ntype = {a = 1}\nsize = [1, 1, 1]\n', "type"),
    ("mesh scale text", UNITS + '[[obstacle]]\ntype = "mesh"\npath = "m.stl"\nscale = ["a", 1, 1]\n', "scale[0]"),
    ("400-digit size", UNITS + '[[obstacle]]\ntype = "box"\nsize = [' + "9" * 400 + ', 1, 1]\n', "size[0]"),
    ("400-digit xyz", UNITS + BOX.replace("[800, 0, 375]", "[1, " + "9" * 400 + ", 1]"), "xyz[1]"),
    ("inf radius", UNITS + '[[obstacle]]\ntype = "sphere"\nradius = inf\n', "radius"),
    ("nan xyz", UNITS + BOX.replace("[800, 0, 375]", "[nan, 0, 0]"), "xyz[0]"),
    ("1e150 m box", UNITS + '[[obstacle]]\ntype = "box"\nsize = [1e153, 1, 1]\n', "size[0]"),
    ("box far away", UNITS + BOX.replace("[800, 0, 375]", "[2e6, 0, 0]"), "position x"),
    ("mount far away", UNITS + "[robot.mount]\nxyz = [0, 0, 5e6]\n", "mount"),
    ("unknown unit key", '[units]\nlength = "mm"\nangle = "deg"\ntime = "s"\n', "[units]"),
    ("unit is a list", '[units]\nlength = ["mm"]\nangle = "deg"\n', "units.length"),
    ("unit of the wrong kind", '[units]\nlength = "deg"\nangle = "deg"\n', "units.length"),
    ("unknown mount key", UNITS + "[robot.mount]\nxyz = [0, 0, 0]\nquat = [0, 0, 0, 1]\n", "robot.mount"),
    ("unknown robot key", UNITS + "[robot]\nname = 'kr16'\n", "[robot]"),
    ("unknown top-level key", "obstacles = 3\n" + UNITS, "top level"),
    ("name is a number", "name = 5\n" + UNITS, "name must be a string"),
    ("obstacle name a list", UNITS + BOX.replace('name = "table"', "name = [1]"), "name"),
    ("size is a string", UNITS + '[[obstacle]]\ntype = "box"\nsize = "1 1 1"\n', "size"),
    ("size of bools", UNITS + '[[obstacle]]\ntype = "box"\nsize = [true, 1, 1]\n', "size[0]"),
    ("size nested", UNITS + '[[obstacle]]\ntype = "box"\nsize = [[1, 2, 3]]\n', "size"),
    ("radius text", UNITS + '[[obstacle]]\ntype = "sphere"\nradius = "0.5"\n', "radius"),
    ("convex text", UNITS + '[[obstacle]]\ntype = "mesh"\npath = "m.stl"\nconvex = "no"\n', "convex"),
    ("mesh path a number", UNITS + '[[obstacle]]\ntype = "mesh"\npath = 5\n', "path"),
    ("rpy and abc", UNITS + BOX + "rpy = [0, 0, 0]\nabc = [0, 0, 0]\n", "rpy or abc"),
    ("xyz of 2", UNITS + BOX.replace("[800, 0, 375]", "[800, 0]"), "xyz"),
    ("obstacle not a table", "obstacle = [1, 2]\n" + UNITS, "obstacle 0"),
    ("no units", BOX, "units"),
    ("duplicate key", UNITS + BOX + 'size = [1, 1, 1]\n', "not valid TOML"),
    ("not TOML", "[units\n", "not valid TOML"),
]


@pytest.mark.parametrize(("text", "field"), [c[1:] for c in CELLS], ids=[c[0] for c in CELLS])
def test_bad_cells_are_one_line_scene_errors(text, field):
    with pytest.raises(SceneError) as exc:
        Scene.loads(text)
    _one_line(exc, field)


def test_obstacle_errors_name_the_obstacle():
    with pytest.raises(SceneError) as exc:
        Scene.loads(UNITS + BOX + '[[obstacle]]\ntype = "box"\nsize = [1e9, 1, 1]\n')
    _one_line(exc, "obstacle 1", "size[0]", f"{MAX_EXTENT:g}")


def test_a_valid_cell_whose_automatic_name_clashes_loads():
    """The second (unnamed) box would be called box_2, the name the third one carries."""
    text = UNITS + ('[[obstacle]]\ntype = "box"\nsize = [1, 1, 1]\n' * 2) + \
        '[[obstacle]]\nname = "box_2"\ntype = "box"\nsize = [2, 2, 2]\n'
    s = Scene.loads(text)
    assert len(set(s.names)) == 3 and s.names[2] == "box_2" and s["box_2"].size == (0.002,) * 3
    assert Scene.loads(s.to_toml()) == s  # and it round-trips
    with pytest.raises(SceneError) as exc:  # two obstacles given one name is still refused
        Scene.loads(UNITS + BOX + BOX)
    _one_line(exc, "'table'")


def test_sizes_at_the_documented_bound_are_accepted():
    s = Scene.loads('[units]\nlength = "m"\nangle = "rad"\n[[obstacle]]\ntype = "box"\nsize = [1000, 1, 1]\n'
                    'xyz = [-1000, 1000, 0]\n')
    assert s.objects[0].size == (1000.0, 1.0, 1.0)


@pytest.mark.parametrize("make", ["fifo", "device", "folder", "missing"])
def test_cell_files_that_are_not_regular_files(tmp_path, make):
    p = tmp_path / "cell.toml"
    if make == "fifo":
        os.mkfifo(p)
    elif make == "folder":
        p.mkdir()
    elif make == "device":
        p = "/dev/zero"
    with pytest.raises(SceneError) as exc:
        Scene.load(p)
    _one_line(exc, str(p))


# ---------------------------------------------------------------- Python constructors

CONSTRUCTORS = [
    ("Box nested", lambda f: Box([[1, 2, 3]]), "size"),
    ("Box text", lambda f: Box("123"), "size"),
    ("Box 2 sizes", lambda f: Box((1, 2)), "size"),
    ("Box bool", lambda f: Box((True, 1, 1)), "size[0]"),
    ("Box text size", lambda f: Box(("1", 1, 1)), "size[0]"),
    ("Box 1e150", lambda f: Box((1e150, 1, 1)), "size[0]"),
    ("Box int 400 digits", lambda f: Box((10**400, 1, 1)), "size[0]"),
    ("Box far", lambda f: Box((1, 1, 1), np.array([[1, 0, 0, 1e150], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])),
     "position x"),
    ("Box nan pose", lambda f: Box((1, 1, 1), np.full((4, 4), np.nan)), "element [0, 0]"),
    ("Box name", lambda f: Box((1, 1, 1), name=3), "name"),
    ("Sphere text", lambda f: Sphere("0.5"), "radius"),
    ("Sphere list", lambda f: Sphere([0.5]), "radius"),
    ("Sphere negative", lambda f: Sphere(-1.0), "radius"),
    ("Cylinder bool", lambda f: Cylinder(True, 1.0), "radius"),
    ("Cylinder nan", lambda f: Cylinder(0.1, float("nan")), "length"),
    ("Mesh convex text", lambda f: Mesh(f, convex="no"), "convex"),
    ("Mesh convex 0", lambda f: Mesh(f, convex=0), "convex"),
    ("Mesh scale text", lambda f: Mesh(f, scale=["a", 1, 1]), "scale[0]"),
    ("Mesh scale nested", lambda f: Mesh(f, scale=[[1, 1, 1]]), "scale"),
    ("Mesh scale string", lambda f: Mesh(f, scale="1"), "scale"),
    ("Mesh path number", lambda f: Mesh(5), "path"),
    ("Scene objects int", lambda f: Scene(5), "objects"),
    ("Scene objects text", lambda f: Scene("box"), "objects"),
    ("Scene non-obstacle", lambda f: Scene((Box((1, 1, 1)), "x")), "object 1"),
    ("Scene name", lambda f: Scene((), name=5), "name"),
    ("Scene mount far", lambda f: Scene((), np.diag([1.0, 1, 1, 1]) + np.eye(4, k=3) * 1e9), "mount"),
    ("Payload text", lambda f: Payload("16"), "mass"),
    ("Payload bool", lambda f: Payload(True), "mass"),
    ("Payload com text", lambda f: Payload(16, ["1", "2", "3"]), "com"),
    ("Payload com bad", lambda f: Payload(16, ["a", 1, 1]), "com"),
    ("Payload inertia shape", lambda f: Payload(16, [0, 0, 0], [[1, 0], [0, 1]]), "inertia"),
]


@pytest.mark.parametrize(("make", "field"), [c[1:] for c in CONSTRUCTORS], ids=[c[0] for c in CONSTRUCTORS])
def test_constructors_refuse_wrong_types_with_input_error(mesh_file, make, field):
    with pytest.raises(InputError) as exc:
        make(mesh_file)
    _one_line(exc, field)


def test_constructors_still_take_numpy_numbers(mesh_file):
    b = Box(np.array([0.1, 0.2, 0.3]))
    assert b.size == (0.1, 0.2, 0.3) and isinstance(b.size[0], float)
    assert Sphere(np.float32(0.5)).radius == 0.5 and Cylinder(np.int64(1), 2).radius == 1.0
    m = Mesh(mesh_file, scale=np.float64(0.001), convex=np.True_)
    assert m.scale == (0.001,) * 3 and m.convex is True
    assert Payload(np.float64(16.0), np.array([0, 0, 0.1])).mass == 16.0


# ---------------------------------------------------------------- path files (CSV and JSON)

# Python's float() takes each of these; a path file's grammar takes none.
PYTHON_ONLY = ["4_65.0", "٤٦٥", "４６５", "४६५", "1_000", "inf", "-Infinity", "nan", "0x10", " 1 2"]


@pytest.mark.parametrize("word", PYTHON_ONLY)
def test_python_float_syntax_is_not_a_path_file_number(tmp_path, word):
    try:
        float(word)  # the trap: Python accepts it (except the hex and two-number cases)
    except ValueError:
        pass
    assert parse_number(word) is None
    f = tmp_path / "p.csv"
    f.write_text(f"100,200,300,0,90,0\n{word},200,300,0,90,0\n", encoding="utf-8")
    with pytest.raises(InputError) as exc:
        read_path_file(f)
    _one_line(exc, "line 2")


def test_ascii_numbers_read_as_python_reads_them():
    rng = np.random.default_rng(27)
    words = [repr(float(x)) for x in rng.normal(0, 1e3, 200)] + [f"{x:.6e}" for x in rng.normal(0, 1, 50)]
    words += ["465", "-0.5", "+.5", "5.", "1E3", "007"]
    for w in words:
        assert parse_number(w) == float(w), w


CSVS = [
    ("x in degrees", "x_deg,y_mm,z_mm,a_deg,b_deg,c_deg\n1,2,3,0,0,0\n4,5,6,0,0,0\n", "x_deg"),
    ("a in millimetres", "x_mm,y_mm,z_mm,a_mm,b_deg,c_deg\n1,2,3,0,0,0\n4,5,6,0,0,0\n", "a_mm"),
    ("x twice", "x_mm,x_m,y_mm,z_mm,a_deg,b_deg,c_deg\n1,2,3,4,0,0,0\n4,5,6,7,0,0,0\n", "named twice"),
    ("header without units", "X,Y,Z,A,B,C\n1,2,3,0,0,0\n4,5,6,0,0,0\n", "unit"),
    ("1e308 coordinate", "1e308,2,3,0,0,0\n4,5,6,0,0,0\n", "line 1"),
    ("far coordinate", "100,2,3,0,0,0\n4,5,2e7,0,0,0\n", "line 2"),
    ("400 digits", "1,2,3,0,0,0\n" + "9" * 400 + ",5,6,0,0,0\n", "line 2"),
    ("one row", "1,2,3,0,0,0\n", "at least 2 rows"),
    ("semicolon decimal comma", "1;2;3;0;0;0\n4;5;6,5;0;0;0\n", "line 2"),
]


@pytest.mark.parametrize(("text", "field"), [c[1:] for c in CSVS], ids=[c[0] for c in CSVS])
def test_bad_csv_path_files(tmp_path, text, field):
    f = tmp_path / "p.csv"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as exc:
        read_path_file(f)
    _one_line(exc, field)


def test_too_many_rows_is_refused_at_the_row(tmp_path):
    f = tmp_path / "p.csv"
    row = "500,0,900,0,90,0\n501,0,900,0,90,0\n"
    f.write_text(row * (MAX_ROWS // 2 + 1))
    with pytest.raises(InputError) as exc:
        read_path_file(f)
    _one_line(exc, f"line {MAX_ROWS + 1}", str(MAX_ROWS))


LINE = {"format": "kr16kin.path", "type": "line", "start_m": [0.45, 0.05, 0.95], "end_m": [0.75, -0.05, 1.1],
        "rotation_abc_deg": [0, -140, 0]}

JSONS = [
    ("deep arrays", '{"type": "line", "start_m": ' + "[" * 5000 + "]" * 5000 + "}", "nested"),
    ("deep objects", '{"a": ' * 3000 + "1" + "}" * 3000, "nested"),
    ("400-digit number", json.dumps(LINE).replace("0.45", "9" * 400), "start_m"),
    ("5000-digit number", json.dumps(LINE).replace("0.45", "9" * 5000), "path file"),
    ("1e400", json.dumps(LINE).replace("0.45", "1e400"), "start_m"),
    ("NaN", json.dumps(LINE).replace("0.45", "NaN"), "NaN"),
    ("repeated key", json.dumps(LINE)[:-1] + ', "end_m": [0, 0, 1]}', "end_m"),
    ("unknown key", json.dumps({**LINE, "speed": 1}), "speed"),
    ("text number", json.dumps({**LINE, "start_m": ["0.45", 0, 1]}), "start_m"),
    ("bool number", json.dumps({**LINE, "start_m": [True, 0, 1]}), "start_m"),
    ("type a list", json.dumps({**LINE, "type": ["line"]}), "type"),
    ("orientation a list", json.dumps({**LINE, "orientation": ["slerp"]}), "orientation"),
    ("angle text", json.dumps({"type": "arc", "centre_m": [0.6, 0, 1], "axis": [0, 0, 1],
                               "start_m": [0.7, 0, 1], "angle_rad": "1.5"}), "angle_rad"),
    ("ragged points", json.dumps({"type": "polyline", "points_m": [[0.5, 0, 1], [0.6, 0]]}), "points_m"),
    ("far points", json.dumps({"type": "polyline", "points_m": [[0.5, 0, 1], [0.6, 0, 1e7]]}), "points_m"),
    ("poses 1e308", json.dumps({"type": "poses", "xyzabc_mm_deg": [[1e308, 0, 0, 0, 0, 0], [1, 0, 0, 0, 0, 0]]}),
     "xyzabc_mm_deg"),
    ("not an object", "[1, 2, 3]", "JSON object"),
]


@pytest.mark.parametrize(("text", "field"), [c[1:] for c in JSONS], ids=[c[0] for c in JSONS])
def test_bad_json_path_files(tmp_path, text, field):
    f = tmp_path / "p.json"
    f.write_text(text)
    with pytest.raises(InputError) as exc:
        read_path_file(f)
    _one_line(exc, field)


def test_json_poses_past_the_row_limit():
    with pytest.raises(InputError) as exc:
        path_from_dict({"type": "poses", "xyzabc_mm_deg": [[500.0, 0, 900, 0, 90, 0]] * (MAX_ROWS + 1)})
    _one_line(exc, str(MAX_ROWS))


@pytest.mark.parametrize("make", ["fifo", "device"])
def test_path_files_that_are_not_regular_files(tmp_path, make):
    p = tmp_path / "p.csv"
    if make == "fifo":
        os.mkfifo(p)
    else:
        p = "/dev/zero"
    with pytest.raises(InputError) as exc:
        read_path_file(p)
    _one_line(exc, str(p))


# ---------------------------------------------------------------- timing, maps, poses

def _knots(robot):
    q = np.zeros((3, 6))
    q[:, 1], q[:, 2] = -1.4, 1.3
    q[1, 0], q[2, 0] = 0.3, 0.6
    return q


TIMING = [
    ("torque_limits text", dict(torque_limits="yes"), "torque_limits"),
    ("velocity text", dict(velocity_limits="1"), "velocity_limits"),
    ("velocity 1e-300", dict(velocity_limits=1e-300), "velocity_limits"),
    ("acceleration 1e300", dict(acceleration_limits=1e300), "acceleration_limits"),
    ("acceleration bool", dict(acceleration_limits=True), "acceleration_limits"),
    ("payload text", dict(payload="16"), "payload"),
]


@pytest.mark.parametrize(("kw", "field"), [c[1:] for c in TIMING], ids=[c[0] for c in TIMING])
@pytest.mark.parametrize("fn", ["time_optimal", "velocity_scaled", "point_to_point"])
def test_timing_options(robot, fn, kw, field):
    from kr16kin.motion import ptp, timing

    q = _knots(robot)
    call = {"time_optimal": lambda: timing.time_optimal(robot, q, **kw),
            "velocity_scaled": lambda: timing.velocity_scaled(robot, q, **kw),
            "point_to_point": lambda: ptp.point_to_point(robot, q[0], q[-1], **kw)}[fn]
    with pytest.raises(InputError) as exc:
        call()
    _one_line(exc, field)


@pytest.mark.parametrize(("kw", "field"), [(dict(jerk_limits=1e-300), "jerk_limits"),
                                           (dict(jerk_limits="5"), "jerk_limits"),
                                           (dict(jerk_limits=True), "jerk_limits")])
def test_point_to_point_jerk(robot, kw, field):
    from kr16kin.motion.ptp import point_to_point

    q = _knots(robot)
    with pytest.raises(InputError) as exc:
        point_to_point(robot, q[0], q[-1], **kw)
    _one_line(exc, field)


def test_numpy_true_means_the_urdf_torque_limits(robot):
    """``np.True_`` was taken for an array of ones: a 1 N m torque limit on every joint."""
    from kr16kin.motion.limits import joint_limits

    assert np.array_equal(joint_limits(robot, torque_limits=np.True_).effort, robot.effort_limits)


@pytest.mark.parametrize(("kw", "field"), [(dict(gridpoints=10**9), "gridpoints"), (dict(gridpoints=True), "gridpoints"),
                                           (dict(gridpoints=50.0), "gridpoints")])
def test_time_optimal_counts(robot, kw, field):
    from kr16kin.motion.timing import time_optimal

    with pytest.raises(InputError) as exc:
        time_optimal(robot, _knots(robot), **kw)
    _one_line(exc, field)


def test_sample_counts(robot):
    from kr16kin.motion.timing import velocity_scaled

    with pytest.raises(InputError) as exc:
        velocity_scaled(robot, _knots(robot), samples=10**8)
    _one_line(exc, "samples")


@pytest.mark.parametrize(("kw", "field"), [(dict(resolution=True), "resolution"), (dict(resolution="0.1"), "resolution"),
                                           (dict(chunk=True), "chunk"), (dict(branches="no"), "branches"),
                                           (dict(progress=5), "progress")])
def test_capability_map_argument_types(robot, kw, field):
    from kr16kin.reach.capability import capability_map

    with pytest.raises(InputError) as exc:
        capability_map(robot, **kw)
    _one_line(exc, field)


@pytest.mark.parametrize("i, j", [(0, 0), (1, 2), (2, 3), (3, 1)])
def test_nan_in_a_pose_names_the_element_on_one_line(robot, i, j):
    T = robot.fk(np.array([0.1, -1.2, 1.1, 0.2, 0.5, 0.3]))
    T[i, j] = np.nan
    for call in (lambda: as_pose(T, "target"), lambda: robot.ik(T)):
        with pytest.raises(InputError) as exc:
            call()
        _one_line(exc, f"[{i}, {j}]", "nan")
    with pytest.raises(InputError) as exc:
        as_poses(np.stack([np.eye(4), np.eye(4), T]), "targets")
    _one_line(exc, "pose 2", f"[{i}, {j}]")


@pytest.mark.parametrize("name", ['quote " and \\ backslash', "new\nline\ttab", "del \x7f", "Köln ４ 😀", ""])
def test_hostile_names_round_trip_through_toml(name):
    """The writer's strings are read back by Python's own TOML parser as they were."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib

    s = Scene((Box((1, 1, 1), name=name or "x"), Sphere(0.2)), name=name)
    text = s.to_toml()
    assert tomllib.loads(text)["name"] == name
    assert Scene.loads(text) == s


def test_cell_text_must_be_text():
    with pytest.raises(SceneError) as exc:
        Scene.loads(UNITS.encode())
    _one_line(exc, "bytes")
