"""kr16kin.cell.scene: obstacles, the mount, TOML cells (units declared), checked against hand conversions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kr16kin.errors import InputError, SceneError
from kr16kin.poses import from_kuka, pose
from kr16kin.cell.scene import Box, Cylinder, Mesh, Scene, Sphere
from kr16kin.study.cell import demo_cell

CUBE_STL = """solid cube
""" + "".join(
    "facet normal 0 0 0\nouter loop\n" + "".join(f"vertex {x} {y} {z}\n" for x, y, z in tri) + "endloop\nendfacet\n"
    for tri in [((0, 0, 0), (1, 0, 0), (1, 1, 0)), ((0, 0, 0), (1, 1, 0), (0, 1, 0)),
                ((0, 0, 1), (1, 1, 1), (1, 0, 1)), ((0, 0, 1), (0, 1, 1), (1, 1, 1)),
                ((0, 0, 0), (1, 0, 1), (1, 0, 0)), ((0, 0, 0), (0, 0, 1), (1, 0, 1)),
                ((0, 1, 0), (1, 1, 0), (1, 1, 1)), ((0, 1, 0), (1, 1, 1), (0, 1, 1)),
                ((0, 0, 0), (0, 1, 0), (0, 1, 1)), ((0, 0, 0), (0, 1, 1), (0, 0, 1)),
                ((1, 0, 0), (1, 1, 1), (1, 1, 0)), ((1, 0, 0), (1, 0, 1), (1, 1, 1))]) + "endsolid cube\n"

MM_DEG = """\ufeffname = "bench"\r
[units]\r
length = "mm"\r
angle = "deg"\r
[robot]\r
mount = { xyz = [1500, 2000, 0], abc = [90, 0, 0] }\r
[[obstacle]]\r
name = "table"\r
type = "box"\r
size = [700, 900, 750]\r
xyz = [800.000000, 0, 375]\r
rpy = [0, 0, 30]\r
[[obstacle]]\r
name = "post"\r
type = "cylinder"\r
radius = 80\r
length = 2400\r
xyz = [-100, -360, 1200]\r
abc = [10, 20, 30]\r
[[obstacle]]\r
name = "ball"\r
type = "sphere"\r
radius = 150\r
xyz = [200, 900, 1800]\r
[[obstacle]]\r
name = "part"\r
type = "mesh"\r
path = "cube.stl"\r
scale = 100\r
xyz = [0, 0, 0]\r
"""


def _m_rad_text(mesh: Path) -> str:
    """The same cell as MM_DEG, converted by hand to metres and radians."""
    d = np.pi / 180
    return f"""
[units]
length = "m"
angle = "rad"
[robot]
mount = {{ xyz = [1.5, 2.0, 0], abc = [{90 * d!r}, 0, 0] }}
[[obstacle]]
name = "table"
type = "box"
size = [0.7, 0.9, 0.75]
xyz = [0.8, 0, 0.375]
rpy = [0, 0, {30 * d!r}]
[[obstacle]]
name = "post"
type = "cylinder"
radius = 0.08
length = 2.4
xyz = [-0.1, -0.36, 1.2]
abc = [{10 * d!r}, {20 * d!r}, {30 * d!r}]
[[obstacle]]
name = "ball"
type = "sphere"
radius = 0.15
xyz = [0.2, 0.9, 1.8]
[[obstacle]]
name = "part"
type = "mesh"
path = "{mesh.as_posix()}"
scale = 0.1
"""


def _close(a: Scene, b: Scene, tol: float = 1e-12) -> None:
    assert a.names == b.names
    np.testing.assert_allclose(a.mount, b.mount, atol=tol)
    for x, y in zip(a, b):
        assert type(x) is type(y)
        np.testing.assert_allclose(x.pose, y.pose, atol=tol)
        for k, v in x._params().items():
            if isinstance(v, (tuple, float)):
                np.testing.assert_allclose(v, y._params()[k], atol=tol, rtol=0)
            else:
                assert v == y._params()[k]


def test_shapes_validate_and_name_the_bad_value():
    with pytest.raises(InputError, match=r"size\[1\] of box 't'"):
        Box((1, -2, 3), name="t")
    with pytest.raises(InputError, match="3 edge lengths"):
        Box((1, 2), name="t")
    with pytest.raises(InputError, match="radius of sphere"):
        Sphere(float("nan"))
    with pytest.raises(InputError, match="length of cylinder 'p'"):
        Cylinder(0.1, 0.0, name="p")
    with pytest.raises(InputError, match="pose of box"):
        Box((1, 1, 1), np.ones((4, 4)))
    with pytest.raises(InputError, match="not found"):
        Mesh("/nonexistent/part.stl")
    with pytest.raises(InputError, match="unique.*'a'"):
        Scene([Sphere(0.1, name="a"), Box((1, 1, 1), name="a")])
    with pytest.raises(InputError, match="must be a Box"):
        Scene(["table"])  # type: ignore[list-item]


def test_unnamed_obstacles_get_their_kind_and_place():
    s = Scene([Box((1, 1, 1)), Sphere(0.2), Cylinder(0.1, 1.0, name="post")])
    assert s.names == ["box_1", "sphere_2", "post"]
    assert s["post"].radius == 0.1
    with pytest.raises(KeyError, match="no obstacle 'nope'"):
        s["nope"]


def test_poses_in_base_are_inv_mount_times_pose():
    mount = from_kuka(1500, 2000, 0, 90, 0, 0)
    T = pose([1.5, 2.8, 0.375], rpy=[0.1, 0.2, 0.3])
    s = Scene([Box((0.9, 0.7, 0.75), T, "table")], mount)
    # by hand: A = 90 deg maps base x to cell y, so cell (1.5, 2.8) is base (0.8, 0)
    expected = np.linalg.inv(mount) @ T
    np.testing.assert_allclose(s.poses_in_base()[0], expected, atol=1e-15)
    np.testing.assert_allclose(s.poses_in_base()[0][:3, 3], [0.8, 0.0, 0.375], atol=1e-12)


def test_toml_mm_deg_equals_m_rad_by_hand(tmp_path):
    (tmp_path / "cube.stl").write_text(CUBE_STL)
    f = tmp_path / "cell.toml"
    f.write_bytes(MM_DEG.encode("utf-8"))  # BOM and CRLF, as an editor on Windows writes it
    a = Scene.load(f)
    b = Scene.loads(_m_rad_text(tmp_path / "cube.stl"))
    _close(a, b)
    assert a.name == "bench"
    # KUKA abc = (A, B, C) is rpy = (C, B, A)
    R = Rotation.from_euler("xyz", np.radians([30, 20, 10])).as_matrix()
    np.testing.assert_allclose(a["post"].pose[:3, :3], R, atol=1e-15)
    np.testing.assert_allclose(a["part"].scale, (0.1, 0.1, 0.1))
    assert a["part"].geometry().num_tris == 12


def test_round_trip_through_toml(tmp_path):
    (tmp_path / "cube.stl").write_text(CUBE_STL)
    f = tmp_path / "cell.toml"
    f.write_bytes(MM_DEG.encode("utf-8"))
    a = Scene.load(f)
    for units in ({"length": "mm", "angle": "deg"}, {"length": "m", "angle": "rad"}):
        b = Scene.load(a.save(tmp_path / "again.toml", **units))
        _close(a, b, 1e-12)


@pytest.mark.parametrize("text, match", [
    ('[[obstacle]]\ntype = "box"\nsize = [1, 1, 1]', "declare the units"),
    ('[units]\nlength = "inch"\nangle = "deg"', "units.length"),
    ('[units]\nlength = "mm"\nangle = "grad"', "units.angle"),
    ('[units]\nlength = "mm"\nangle = "deg"\n[[obstacle]]\nname = "x"\ntype = "cone"', "type must be one of"),
    ('[units]\nlength = "mm"\nangle = "deg"\n[[obstacle]]\nname = "x"\ntype = "box"', r"obstacle 0 \('x'\): a box needs size"),
    ('[units]\nlength = "mm"\nangle = "deg"\n[[obstacle]]\ntype = "sphere"\nradius = -1', "radius of sphere"),
    ('[units]\nlength = "mm"\nangle = "deg"\n[[obstacle]]\ntype = "sphere"\nradius = 1\ncolour = 3', "unknown field"),
    ('[units]\nlength = "mm"\nangle = "deg"\n[[obstacle]]\ntype = "sphere"\nradius = 1\nxyz = [1, 2]', "xyz must be 3"),
    ('[units]\nlength = "mm"\nangle = "deg"\n[[obstacle]]\ntype = "sphere"\nradius = 1\nrpy = [0,0,0]\nabc = [0,0,0]',
     "rpy or abc, not both"),
    ('[units]\nlength = "mm"\nangle = "deg"\n[robot]\nbase = 1', r"\[robot\]"),
    ('units = [', "not valid TOML"),
])
def test_bad_cell_files_say_what_is_wrong(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(SceneError, match=match) as e:
        Scene.load(f)
    assert str(f) in str(e.value)


def test_missing_file():
    with pytest.raises(SceneError, match="cannot read"):
        Scene.load("/nonexistent/cell.toml")


def test_demo_cell_in_the_base_frame():
    """The packaged cell (mm, deg, robot mounted at (1500, 2000) turned 90 deg) against its docstring."""
    c = demo_cell()
    assert c.names == ["floor", "table", "pillar", "fence", "fixture"]
    P = {o.name: T for o, T in zip(c, c.poses_in_base())}
    np.testing.assert_allclose(P["table"][:3, 3], [0.8, 0.0, 0.375], atol=1e-12)
    np.testing.assert_allclose(P["pillar"][:3, 3], [-0.10, -0.42, 1.2], atol=1e-12)
    np.testing.assert_allclose(P["fence"][:3, 3], [-1.3, 0.0, 1.2], atol=1e-12)
    # the table's 900 mm cell-x edge lies along the base's y axis
    np.testing.assert_allclose(np.abs(P["table"][:3, :3]) @ np.array(c["table"].size), [0.7, 0.9, 0.75],
                               atol=1e-12)
