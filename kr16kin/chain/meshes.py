"""Mesh files for collision: resolving a URDF's mesh references, loading and validating them.

One place for every mesh kr16kin checks collisions with: a URDF's ``<collision><mesh>``
(:meth:`kr16kin.Robot.collision_model`) and a scene's :class:`kr16kin.cell.scene.Mesh` obstacle.

* :func:`resolve` finds the file of a URDF ``filename``: ``package://pkg/rest`` in each
  folder of ``package_dirs`` (``dir/pkg/rest``, or ``dir/rest`` when ``dir`` is the package
  itself, ROS layout), ``file:///abs/path``, an absolute path, or a path relative to the
  URDF's folder (then to each package folder). Not found: :class:`~kr16kin.errors.URDFError`
  naming the file and every folder searched.
* :func:`load` reads a mesh (STL, OBJ, DAE, ... through coal's assimp loader) once per
  (file, modification time, scale) and validates it before any collision code sees it: a
  regular file under the ``"mesh"`` size limit (:mod:`kr16kin.files`), at most
  :data:`MAX_TRIANGLES` triangles, at least 4 finite vertices spanning a volume. Anything
  else is a one-line :class:`~kr16kin.errors.InputError` naming the file (no library build
  path in it). :attr:`LoadedMesh.hull` is the convex hull (a solid ``coal.Convex``),
  :attr:`LoadedMesh.bvh` the exact triangle surface.
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import coal
import numpy as np
from numpy.typing import NDArray

from ..errors import InputError, URDFError
from ..files import check_input_file

__all__ = ["LoadedMesh", "load", "resolve", "MAX_TRIANGLES"]

#: Meshes with more triangles are refused (a robot link's collision mesh has hundreds to a few
#: ten thousand; a scan of a million is decimated first).
MAX_TRIANGLES = 200_000

_CACHE: dict[tuple[str, int, int, tuple[float, float, float]], LoadedMesh] = {}
_LOCK = threading.Lock()


@dataclass(frozen=True, eq=False)
class LoadedMesh:
    """A validated mesh, scaled to metres.

    Attributes:
        path: the file.
        vertices: ``(V, 3)`` [m], in the mesh's own frame.
        bvh: coal's ``BVHModelOBBRSS`` (the triangle surface).
        hull: coal's ``Convex`` of the vertices (a solid).
        hull_vertices: ``(H, 3)`` the hull's vertices; ``hull_equations``: ``(F, 4)`` its facet
            planes ``n . x + d <= 0`` inside (unit ``n``); ``hull_edges``: ``(E, 2)`` vertex
            index pairs of its edges.
    """

    path: Path
    vertices: NDArray[np.float64]
    bvh: Any
    hull: Any
    hull_vertices: NDArray[np.float64]
    hull_equations: NDArray[np.float64]
    hull_edges: NDArray[np.int64]


def resolve(filename: str, *, base_dir: str | Path | None, package_dirs: Sequence[str | Path] = (),
            where: str = "<string>") -> Path:
    """The file a URDF mesh ``filename`` names (see the module docstring).

    Raises:
        URDFError: not found (the message names ``filename`` and the folders searched).
    """
    dirs = [Path(d) for d in package_dirs]
    tried: list[str] = []
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        pkg, _, sub = rest.partition("/")
        cands = []
        for d in dirs:
            cands.append(d / pkg / sub)
            if d.name == pkg:
                cands.append(d / sub)
        tried = [str(d) for d in dirs]
    elif filename.startswith("file://"):
        cands = [Path(filename[len("file://"):])]
        tried = [str(cands[0].parent)]
    else:
        p = Path(filename)
        if p.is_absolute():
            cands = [p]
            tried = [str(p.parent)]
        else:
            roots = ([Path(base_dir)] if base_dir is not None else []) + dirs
            cands = [r / p for r in roots]
            tried = [str(r) for r in roots]
    for c in cands:
        if c.is_file():
            return c
    raise URDFError(where, f"mesh {filename!r} not found (folders searched: {', '.join(tried) or 'none'}; "
                           "give Robot.from_urdf(path, package_dirs=[...]))")


def _edges(simplices: NDArray[np.int64]) -> NDArray[np.int64]:
    e = np.concatenate([simplices[:, [0, 1]], simplices[:, [1, 2]], simplices[:, [0, 2]]])
    e.sort(axis=1)
    return np.unique(e, axis=0)


def _count_triangles(p: Path) -> int:
    """The triangle count an STL or OBJ file announces, read before assimp parses it (0: not known)."""
    suffix = p.suffix.lower()
    size = p.stat().st_size
    if suffix == ".stl" and size >= 84:
        with open(p, "rb") as f:
            head = f.read(84)
        if not head.lstrip().startswith(b"solid") or size == 84 + 50 * int.from_bytes(head[80:84], "little"):
            return int.from_bytes(head[80:84], "little")  # binary: the count is in the header
    if suffix in (".stl", ".obj") and size > 2**20:  # a text file: count its facets / faces
        key = b"endfacet" if suffix == ".stl" else b"\nf "
        n, tail = 0, b""
        with open(p, "rb") as f:
            while chunk := f.read(2**22):
                n += (tail + chunk).count(key)
                tail = chunk[-(len(key) - 1):]
        return n
    return 0


def load(path: str | Path, scale: Sequence[float] | float = 1.0, *, what: str = "mesh") -> LoadedMesh:
    """The validated mesh of ``path`` with its vertices times ``scale`` (see the module docstring).

    Args:
        path: the mesh file.
        scale: one number or three, from file units to metres.
        what: how to name the file in a message (e.g. ``"collision mesh of link_2"``).

    Raises:
        InputError: not a regular readable file, over the size limit, not a mesh, too many
            triangles, non-finite vertices, fewer than 4 vertices or no volume.
    """
    p = check_input_file(path, kind="mesh", what=what)
    s = np.broadcast_to(np.asarray(scale, dtype=float), (3,))
    key_scale = (float(s[0]), float(s[1]), float(s[2]))
    st = os.stat(p)
    key = (str(p.resolve()), st.st_mtime_ns, st.st_size, key_scale)
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is not None:
        return hit
    m = _load(p, np.array(key_scale), what)
    with _LOCK:
        if len(_CACHE) > 256:
            _CACHE.clear()
        _CACHE[key] = m
    return m


def _load(p: Path, scale: NDArray[np.float64], what: str) -> LoadedMesh:
    from scipy.spatial import ConvexHull, QhullError  # here: scipy.spatial takes 0.3 s to import (`kr16kin ik` loads no mesh)

    name = f"{what} {str(p)!r}"
    n = _count_triangles(p)
    if n > MAX_TRIANGLES:
        raise InputError(f"{name} has {n} triangles; at most {MAX_TRIANGLES} are accepted (decimate it)")
    try:
        bvh = coal.MeshLoader().load(str(p), scale)
    except Exception:  # noqa: BLE001 - assimp's message names its build paths
        raise InputError(f"{name} is not a mesh file coal can read (STL, OBJ, DAE, ...)") from None
    if bvh.num_tris == 0 or bvh.num_vertices == 0:
        raise InputError(f"{name} holds no triangles")
    if bvh.num_tris > MAX_TRIANGLES:
        raise InputError(f"{name} has {bvh.num_tris} triangles; at most {MAX_TRIANGLES} are accepted (decimate it)")
    V = np.array(bvh.vertices(), dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(V)):
        raise InputError(f"{name} has non-finite (NaN or inf) vertex coordinates")
    U = np.unique(V, axis=0)
    if len(U) < 4:
        raise InputError(f"{name} has {len(U)} distinct vertices; a solid needs at least 4")
    extent = float(np.ptp(U, axis=0).max())
    if not 0 < extent <= 1e4:
        raise InputError(f"{name} spans {extent:g} m; expected a size between 0 and 10 km (check its scale)")
    sv = np.linalg.svd(U - U.mean(axis=0), compute_uv=False)
    if sv[-1] <= 1e-9 * max(sv[0], 1e-300):
        raise InputError(f"{name} has no volume (its vertices lie in a plane or on a line)")
    try:
        h = ConvexHull(U)
    except QhullError:
        raise InputError(f"{name} has no volume (its convex hull is degenerate)") from None
    if not h.volume > 1e-12 * extent ** 3:
        raise InputError(f"{name} has no volume (convex hull {h.volume:g} m^3)")
    HV = U[h.vertices]
    remap = np.full(len(U), -1, dtype=np.int64)
    remap[h.vertices] = np.arange(len(h.vertices))
    tris = remap[h.simplices]
    try:
        bvh.buildConvexHull(True, "Qt")
    except Exception:  # noqa: BLE001 - qhull through coal
        raise InputError(f"{name} has no volume (its convex hull is degenerate)") from None
    hull = bvh.convex
    eq = np.asarray(h.equations, dtype=float)
    return LoadedMesh(p, V, bvh, hull, np.ascontiguousarray(HV), np.ascontiguousarray(eq), _edges(tris))
