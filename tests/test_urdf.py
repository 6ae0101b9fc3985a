"""The bundled URDF: shipped with the package, generated from the documented estimates, physically valid."""

from __future__ import annotations

import importlib.metadata
import importlib.util
import json
import sys
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from kr16kin.robot import bundled_urdf

ROOT = Path(__file__).parent.parent

#: The data sheet's robot mass and the documented estimate of the fixed base (tools/make_kr16_urdf.py).
ROBOT_MASS_KG = 235.0
BASE_MASS_KG = 50.0


def _bundled() -> Path:
    return Path(str(bundled_urdf()))


def test_package_data_exists():
    assert _bundled().is_file()
    assert (resources.files("kr16kin") / "py.typed").is_file()


def test_installed_distribution_ships_the_urdf():
    """The installed kr16kin (wheel or editable) carries the URDF as package data kr16kin.urdf.

    Checked on the distribution's own record, not by importing: ``python -m pytest`` from the
    repository imports the checkout's kr16kin/ ahead of the installed one.
    """
    # the installed record (a dist-info with RECORD), not a checkout's egg-info found through sys.path
    installed = [d for d in importlib.metadata.distributions()
                 if (d.metadata["Name"] or "").lower() == "kr16kin" and d.read_text("RECORD")]
    assert installed, "kr16kin is not installed (pip install .)"
    dist = installed[0]
    direct = json.loads(dist.read_text("direct_url.json") or "{}")
    if direct.get("dir_info", {}).get("editable"):
        # an editable install maps kr16kin.urdf onto the checkout's urdf/ (setuptools package-dir)
        assert any("__editable__" in str(f) for f in dist.files or []), dist.files
        assert (ROOT / "urdf" / "kr16_2.urdf").is_file()
    else:
        shipped = {str(f).replace("\\", "/") for f in dist.files or []}
        assert {"kr16kin/urdf/kr16_2.urdf", "kr16kin/urdf/__init__.py"} <= shipped
        installed = Path(str(dist.locate_file("kr16kin/urdf/kr16_2.urdf")))
        assert installed.read_text() == (ROOT / "urdf" / "kr16_2.urdf").read_text()


def test_committed_file_is_what_the_generator_writes():
    spec = importlib.util.spec_from_file_location("make_kr16_urdf", ROOT / "tools" / "make_kr16_urdf.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    try:
        spec.loader.exec_module(mod)
    finally:
        del sys.modules[spec.name]
    assert (ROOT / "urdf" / "kr16_2.urdf").read_text() == mod.urdf()


def test_total_mass(kr16):
    moving = pin.computeTotalMass(kr16.model)
    assert abs(moving - (ROBOT_MASS_KG - BASE_MASS_KG)) <= 0.05 * (ROBOT_MASS_KG - BASE_MASS_KG)
    root = ET.parse(_bundled()).getroot()
    base = float(root.find("link[@name='base_link']/inertial/mass").get("value"))
    assert abs(moving + base - ROBOT_MASS_KG) <= 0.05 * ROBOT_MASS_KG


def _links():
    root = ET.parse(_bundled()).getroot()
    return [lk for lk in root.findall("link") if lk.find("inertial") is not None]


#: Links whose estimated centre of mass lies outside the real shape (documented in
#: tools/make_kr16_urdf.py: the mass estimate predates the meshes and is kept unchanged).
COM_OUTSIDE_REAL_SHAPE = {"link_2", "link_6"}


def _hull(link_name):
    """The link's collision mesh as coal's convex hull, loaded directly from the STL."""
    import coal

    bvh = coal.MeshLoader().load(str(ROOT / "urdf" / "meshes" / "collision" / f"{link_name}.stl"), np.ones(3))
    bvh.buildConvexHull(True, "Qt")
    return bvh.convex


def _signed_distance_to_hull(link_name, point):
    import coal

    T = coal.Transform3s()
    T.setTranslation(np.asarray(point, dtype=float))
    return coal.distance(_hull(link_name), coal.Transform3s(), coal.Sphere(1e-9), T,
                         coal.DistanceRequest(), coal.DistanceResult())


@pytest.mark.parametrize("link", _links(), ids=lambda lk: lk.get("name"))
def test_inertia_physically_valid(link):
    inertial = link.find("inertial")
    m = float(inertial.find("mass").get("value"))
    i = inertial.find("inertia")
    g = {k: float(i.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]])
    assert m > 0
    ev = np.linalg.eigvalsh(inertia)
    assert ev.min() > 0, "inertia must be positive definite"
    a, b, c = ev
    assert a + b >= c and a + c >= b and b + c >= a, "principal moments must satisfy the triangle inequality"
    com = np.array([float(x) for x in inertial.find("origin").get("xyz").split()])
    d = _signed_distance_to_hull(link.get("name"), com)
    if link.get("name") in COM_OUTSIDE_REAL_SHAPE:
        assert d > 0, "the estimate was documented as outside the real shape; update the docstring and this list"
    else:
        assert d < 0, f"COM {com} outside the link's real shape by {d * 1e3:.1f} mm"


def test_geometry_is_the_shipped_meshes():
    """Every link with mass collides as its ROS-I STL and is drawn as its DAE, in its own frame."""
    for lk in _links():
        name = lk.get("name")
        col, vis = lk.findall("collision"), lk.findall("visual")
        assert [c.find("geometry/mesh").get("filename") for c in col] == [f"meshes/collision/{name}.stl"]
        assert [v.find("geometry/mesh").get("filename") for v in vis] == [f"meshes/visual/{name}.dae"]
        for el in col + vis:
            assert el.find("origin").get("xyz") == "0 0 0" and el.find("origin").get("rpy") == "0 0 0"
            assert (_bundled().parent / el.find("geometry/mesh").get("filename")).is_file()


def test_every_link_has_a_visual():
    root = ET.parse(_bundled()).getroot()
    for lk in root.findall("link"):
        if lk.get("name") in ("base", "tool0"):
            continue
        assert lk.findall("visual"), lk.get("name")
        assert all(v.find("material") is not None for v in lk.findall("visual"))
