"""The URDF's geometry models (visual, collision) for an arm's chain, with every mesh resolved and checked.

:func:`geometry_model` is what :meth:`kr16kin.chain.model.Arm.visual_model` and
:meth:`~kr16kin.chain.model.Arm.collision_model` build: each ``<mesh>`` of the URDF found
(``package://``, ``file://``, absolute or relative to the URDF, :func:`kr16kin.chain.meshes.resolve`),
its scale checked, collision meshes validated (:func:`kr16kin.chain.meshes.load`), Pinocchio's
geometry model built and reduced like the chain's model (joints off the chain locked).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import InputError, URDFError
from .meshes import load as load_mesh
from .meshes import resolve as resolve_mesh
from .table import Chain

__all__ = ["geometry_model"]


def _mesh_reason(exc: BaseException) -> str:
    """The reason in a Pinocchio/coal mesh error, without its C++ file/function/line preamble."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    keep = [ln.removeprefix("message: ") for ln in lines
            if not ln.startswith(("From file:", "in function:", "at line:", "Hint:"))]
    return "; ".join(keep) or type(exc).__name__


def _resolved_xml(chain: Chain, kind: pin.GeometryType, urdf_path: Path | None,
                  package_dirs: list[str]) -> tuple[str, list[tuple[Path, NDArray[np.float64]]]]:
    """The URDF text with every mesh of ``kind`` given by its resolved absolute path, and those meshes."""
    tag = "collision" if kind == pin.GeometryType.COLLISION else "visual"
    where = str(urdf_path) if urdf_path else "<string>"
    root = ET.fromstring(chain.xml)
    base_dir = urdf_path.parent if urdf_path is not None else None
    found: list[tuple[Path, NDArray[np.float64]]] = []
    for el in root.iter(tag):
        for mesh in el.iter("mesh"):
            name = mesh.get("filename")
            if not name:
                raise URDFError(where, f"a <{tag}> <mesh> has no filename")
            p = resolve_mesh(name, base_dir=base_dir, package_dirs=package_dirs, where=where).resolve()
            mesh.set("filename", str(p))
            try:
                sc = np.array([float(x) for x in (mesh.get("scale") or "1 1 1").split()])
            except ValueError:
                sc = np.zeros(0)
            if sc.shape != (3,) or not np.all(np.isfinite(sc)) or np.any(sc == 0):
                raise URDFError(where, f"mesh {name!r} has scale {mesh.get('scale')!r}; expected 3 non-zero numbers")
            found.append((p, sc))
    return ET.tostring(root, encoding="unicode"), found


def geometry_model(chain: Chain, kind: pin.GeometryType, urdf_path: Path | None, package_dirs: list[str],
                   collision_meshes: str = "hull") -> pin.GeometryModel:
    """The URDF's geometry of ``kind`` (visual or collision) for ``chain.model``, reduced like it.

    Collision meshes are loaded and validated by :func:`kr16kin.chain.meshes.load` before Pinocchio's
    loader sees them, then used as their convex hull (``collision_meshes="hull"``) or their triangle
    surface (``"exact"``, a BVH).

    Raises:
        URDFError: a mesh is missing, unreadable or invalid (the file named, with the folders
            searched or the reason).
    """
    c = chain
    where = str(urdf_path) if urdf_path else "<string>"
    xml, found = _resolved_xml(chain, kind, urdf_path, package_dirs)
    loaded = {}
    if kind == pin.GeometryType.COLLISION:
        for p, sc in found:  # validated before Pinocchio's loader sees them
            try:
                loaded[str(p)] = load_mesh(p, tuple(float(x) for x in sc), what="collision mesh")
            except InputError as exc:
                raise URDFError(where, str(exc)) from None
    try:
        geom = pin.buildGeomFromUrdfString(c.full_model, xml, kind, package_dirs=package_dirs)
    except (ValueError, RuntimeError) as exc:  # Pinocchio/coal: a mesh that is not a mesh
        raise URDFError(where, f"its {str(kind).rsplit('.', 1)[-1].lower()} geometry cannot "
                        f"be loaded: {_mesh_reason(exc)}") from None
    if c.locked:
        _, geom = pin.buildReducedModel(c.full_model, geom, list(c.locked), pin.neutral(c.full_model))
    if kind == pin.GeometryType.COLLISION:
        for o in geom.geometryObjects:
            m = loaded.get(str(o.meshPath)) if o.meshPath else None
            if m is not None:
                o.geometry = m.bvh if collision_meshes == "exact" else m.hull
    return geom
