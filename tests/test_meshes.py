"""kr16kin.chain.meshes: URDF mesh references resolved, bad meshes refused with one clear line."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from kr16kin import Robot
from kr16kin.errors import InputError, URDFError
from kr16kin.cell.scene import Mesh, Scene


def _stl(path, tris) -> None:
    """A binary STL written the way the format says (80-byte header, count, 50-byte records)."""
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(tris)))
        for t in tris:
            f.write(struct.pack("<12fH", 0, 0, 0, *np.ravel(t), 0))


TETRA = [[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 0], [0, 1, 0], [0, 0, 1]],
         [[0, 0, 0], [0, 0, 1], [1, 0, 0]], [[1, 0, 0], [0, 1, 0], [0, 0, 1]]]


def _one_link_urdf(tmp_path, filename: str) -> object:
    f = tmp_path / "arm.urdf"
    links = "".join(f'<link name="l{i}"/>' for i in range(1, 7))
    joints = "".join(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
                     f'<origin xyz="0 0 0.1"/><axis xyz="0 {i % 2} {1 - i % 2}"/>'
                     '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>' for i in range(1, 7))
    f.write_text(f'<robot name="arm"><link name="l0"><collision><geometry><mesh filename="{filename}"/>'
                 f'</geometry></collision></link>{links}{joints}</robot>')
    return f


@pytest.mark.parametrize("kind", ["nan", "three_points", "flat", "not_a_mesh", "million"])
def test_bad_meshes_are_one_line_errors_naming_the_file(tmp_path, kind):
    p = tmp_path / f"{kind}.stl"
    if kind == "nan":
        _stl(p, [[[np.nan, 0, 0], [1, 0, 0], [0, 1, 0]]] + TETRA)
    elif kind == "three_points":
        _stl(p, [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    elif kind == "flat":
        _stl(p, [[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[1, 1, 0], [1, 0, 0], [0, 1, 0]]])
    elif kind == "not_a_mesh":
        p.write_bytes(b"this is not a mesh\n" * 10)
    else:  # a header announcing a million triangles: refused before reading them
        with open(p, "wb") as f:
            f.write(b"\0" * 80 + struct.pack("<I", 1_000_000) + b"\0" * 50 * 1000)
    with pytest.raises(InputError) as e:
        Mesh(p, name="m").geometry()
    msg = str(e.value)
    assert str(p) in msg and "\n" not in msg and "/build" not in msg and ".cpp" not in msg
    robot = Robot.from_urdf(_one_link_urdf(tmp_path, p.name))
    with pytest.raises(URDFError) as e2:
        robot.in_collision(np.zeros(6), Scene())
    assert p.name in str(e2.value) and "\n" not in str(e2.value)


def test_package_file_and_relative_paths_resolve_and_missing_names_the_folders(tmp_path):
    pkg = tmp_path / "ws" / "my_pkg" / "meshes"
    pkg.mkdir(parents=True)
    _stl(pkg / "t.stl", TETRA)
    for name, dirs in (("package://my_pkg/meshes/t.stl", [str(tmp_path / "ws")]),
                       (f"file://{pkg / 't.stl'}", None), ("ws/my_pkg/meshes/t.stl", None)):
        r = Robot.from_urdf(_one_link_urdf(tmp_path, name), package_dirs=dirs)
        g = r.collision_model()
        assert type(g.geometryObjects[0].geometry).__name__ == "Convex"
    r = Robot.from_urdf(_one_link_urdf(tmp_path, "package://other/x.stl"), package_dirs=[str(tmp_path / "ws")])
    with pytest.raises(URDFError, match=r"'package://other/x.stl' not found \(folders searched: .*ws"):
        r.in_collision(np.zeros(6))
