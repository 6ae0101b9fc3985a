"""Named layouts of the flat float arrays that carry constants into the compiled kernels.

A compiled call costs less with one contiguous float array than with many arguments or a
structured array, so every kernel takes its constants as one ``float64`` vector. A
:class:`Layout` names its fields once: :meth:`Layout.pack` builds the vector from keyword
values (every field given, each shape checked), and ``layout.at`` is a namedtuple of
slices (array fields) and indices (scalar fields) that the kernels index with, e.g.
``c[C.W].reshape(6, 3, 10)`` or ``c[C.phi]`` (numba freezes the namedtuple as a constant;
:mod:`kr16kin.jit` recompiles the kernels when a layout changes). Integer fields (branch
order, winding counts) are stored as floats, exactly.
"""

from __future__ import annotations

from collections import namedtuple
from math import prod
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Layout"]


class Layout:
    """The fields (name -> shape; ``()`` for a scalar) of one constants vector, in order."""

    def __init__(self, name: str, **shapes: int | tuple[int, ...]) -> None:
        self.name = name
        self.shapes: dict[str, tuple[int, ...]] = {k: (v,) if isinstance(v, int) else tuple(v)
                                                   for k, v in shapes.items()}
        at, n = {}, 0
        for k, shape in self.shapes.items():
            size = prod(shape)
            at[k] = n if shape == () else slice(n, n + size)
            n += size
        self.size = n
        #: For the kernels: ``c[at.field]``.
        self.at = namedtuple(f"{name}_fields", list(self.shapes))(**at)

    def extend(self, name: str, **shapes: int | tuple[int, ...]) -> Layout:
        """This layout's fields first (so that kernels reading only them work on both), then ``shapes``."""
        clash = set(shapes) & set(self.shapes)
        if clash:
            raise ValueError(f"layout {name}: fields {sorted(clash)} already in {self.name}")
        return Layout(name, **self.shapes, **shapes)

    def pack(self, **values: ArrayLike) -> NDArray[np.float64]:
        """The vector holding ``values`` (every field, each of its declared shape).

        Raises:
            ValueError: a field missing, unknown, or of another shape.
        """
        missing, extra = set(self.shapes) - set(values), set(values) - set(self.shapes)
        if missing or extra:
            raise ValueError(f"layout {self.name}: missing {sorted(missing)}, unknown {sorted(extra)}")
        out = np.empty(self.size)
        for k, shape in self.shapes.items():
            v = np.asarray(values[k], dtype=float)
            if v.shape != shape:
                raise ValueError(f"layout {self.name}: field {k} has shape {v.shape}, expected {shape}")
            out[self.at._asdict()[k]] = v.ravel() if shape else v
        return out

    def get(self, c: NDArray[np.float64], name: str) -> Any:
        """Field ``name`` of the vector ``c`` (a view of its shape, or a float)."""
        where = self.at._asdict()[name]
        return float(c[where]) if isinstance(where, int) else c[where].reshape(self.shapes[name])
