"""The interface every closed-form family provides, and a family as detected on one robot.

A family (OPW: :mod:`.opw`, UR: :mod:`.ur`) is one :class:`FamilyType`: the same small set
of functions, so that :mod:`.detect` and :mod:`.solver` never branch on which family it is:

* ``derive(geometry, tol) -> (params, T_base_family, T_family_tip)``: the exact family model
  nearest the robot's zero-pose geometry, or :class:`~kr16kin.errors.KinematicsError` naming
  the structural check that fails beyond ``tol`` and its measured value;
* ``forward(params, q) -> (N, 4, 4)``: that model's FK in the family frames (numpy,
  independent of Pinocchio: :mod:`.detect` compares it with the robot's);
* ``inverse(params, T, q1_free, qw_free) -> (Q (N, 8, 6), singular (N, 8))``: the numpy
  reference of the inverse, robot joint convention, NaN for a missing branch;
* ``reach_message(params, T) -> str``: why a family-frame pose has no solution;
* ``kernel_fields(params) -> dict``: the family's constants (its kernel layout's fields);
* ``kernel_module``: the name of the sibling module holding the compiled entries ``single``,
  ``batch`` and their constants' ``LAYOUT`` (:mod:`.kernels` documents their arguments);
  :meth:`FamilyType.kernels` imports it on first use;
* ``free_wrist``: the joint a wrist singularity leaves free (A4 on OPW arms, A6 on UR arms);
* ``free_base``: the joint left free when the wrist centre is on the first axis of the family's chain (A1;
  A6 on a family solved on the reversed chain, whose first axis is the robot's sixth);
* ``min_rows_per_thread``: the fewest poses per thread for which ``ik_batch`` splits a batch over
  threads (:func:`kr16kin.parallel.run_rows`, or :func:`~kr16kin.parallel.run_claims` for the subproblem families'
  kernels, which claim their rows): those take microseconds a
  pose, so a thread hand-off (tens of microseconds) pays from a few dozen poses on.

Frames: ``T_tip = T_base_family @ forward(params, q) @ T_family_tip`` is the tip link's pose
in the robot's base frame (tool excluded).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Callable, ClassVar

import numpy as np
from numpy.typing import NDArray

from ...parallel import MIN_ROWS_PER_THREAD

__all__ = ["ZeroGeometry", "FamilyType", "Family", "Snap", "FlatParameters", "SUBPROBLEM_ROWS_PER_THREAD"]

#: ``min_rows_per_thread`` of the subproblem families (3-6 us of CPU a pose; a thread hand-off measured
#: 36 us median on the shared 2-core machine): a 200-pose batch runs on 2 threads of 100 poses.
SUBPROBLEM_ROWS_PER_THREAD = 64


class FlatParameters:
    """Base of a family's parameters printed as flat lists of floats (``kr16kin info``): the fields
    named by ``PRINTED``, in that order, booleans as 0/1 and arrays row-major."""

    PRINTED: ClassVar[tuple[str, ...]] = ()

    def as_dict(self) -> dict[str, list[float]]:
        """The ``PRINTED`` fields by name, each a flat list of floats."""
        return {n: np.ravel(np.asarray(getattr(self, n), dtype=float)).tolist() for n in self.PRINTED}


@dataclass(frozen=True)
class ZeroGeometry:
    """The robot at ``q = 0`` in its base frame: what a family is derived from.

    Attributes:
        points: ``(6, 3)`` [m] a point of each joint axis (the joint origin).
        axes: ``(6, 3)`` unit joint axes (the URDF's directions).
        tip: ``(4, 4)`` pose of the tip link (tool excluded).
    """

    points: NDArray[np.float64]
    axes: NDArray[np.float64]
    tip: NDArray[np.float64]


@dataclass(frozen=True)
class FamilyType:
    """One closed-form family: the interface of the module docstring."""

    kind: str
    label: str
    free_wrist: int
    derive: Callable[[ZeroGeometry, float], tuple[Any, NDArray[np.float64], NDArray[np.float64]]]
    forward: Callable[[Any, Any], NDArray[np.float64]]
    inverse: Callable[..., tuple[NDArray[np.float64], NDArray[np.bool_]]]
    reach_message: Callable[[Any, NDArray[np.float64]], str]
    kernel_fields: Callable[[Any], dict[str, Any]]
    kernel_module: str
    min_rows_per_thread: int = MIN_ROWS_PER_THREAD
    free_base: int = 0

    def kernels(self, refined: bool = False) -> tuple[Any, Any, Any]:
        """``(LAYOUT, single, batch)`` of :attr:`kernel_module` (imported here: compiling is paid on first
        use); for a ``refined`` family its ``single_snapped`` and ``batch_snapped`` where it has them (an
        exact family's kernels then compile no Newton refinement)."""
        module = importlib.import_module(f"{__package__}.{self.kernel_module}")
        if refined:
            return (module.LAYOUT, getattr(module, "single_snapped", module.single),
                    getattr(module, "batch_snapped", module.batch))
        return module.LAYOUT, module.single, module.batch


@dataclass(frozen=True)
class Snap:
    """How far the family model (snapped onto the family's exact geometry) is from the robot's.

    Attributes:
        position: [m] max tip-link position difference over the check's sample of configurations.
        orientation: [rad] max tip rotation angle between the two over the sample.
    """

    position: float
    orientation: float


@dataclass(frozen=True, eq=False)
class Family:
    """A family as detected on one robot (:func:`kr16kin.ik.closed_form.detect.detect`).

    Attributes:
        type: the :class:`FamilyType`.
        params: its parameters for this robot.
        T_base_family, T_family_tip: the frames mapping the family model onto the robot.
        order: ``(8,)`` slot ``i`` of the solver's output holds raw branch ``order[i]``, so that
            slot ``i`` is the :class:`~kr16kin.ik.result.Branch` of index ``i`` at generic poses.
        snap: how far the family model is from the robot's FK (check 8, measured).
        refined: the model is not exactly of the family (``snap`` beyond ``TOL.family_fk``):
            the closed form runs on the snapped model, and every branch is refined by Newton
            steps on the exact model (:mod:`kr16kin.ik.refine`) before it is returned.
        check_time_s: [s] what the load-time checks took.
    """

    type: FamilyType
    params: Any
    T_base_family: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    T_family_tip: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    order: NDArray[np.int_] = field(default_factory=lambda: np.arange(8))
    snap: Snap = Snap(0.0, 0.0)
    refined: bool = False
    check_time_s: float = 0.0

    @property
    def kind(self) -> str:
        """``"opw"``, ``"ur"``, ``"spherical"``, ``"parallel3"``, ``"parallel123"`` (each of the last three
        also ``..._reversed``)."""
        return self.type.kind

    @cached_property
    def _frames_inv(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.linalg.inv(self.T_base_family), np.linalg.inv(self.T_family_tip)

    def to_family(self, T_tip: NDArray[np.float64]) -> NDArray[np.float64]:
        """Tip-link poses (base frame) -> the family model's end-frame poses."""
        B, E = self._frames_inv
        return B @ T_tip @ E

    def forward(self, q: Any) -> NDArray[np.float64]:
        """Tip-link poses ``(N, 4, 4)`` of the family model in the robot's base frame."""
        return self.T_base_family @ self.type.forward(self.params, q) @ self.T_family_tip

    def inverse(self, T_tip: NDArray[np.float64], q_seed: NDArray[np.float64] | None = None,
                ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """The numpy reference: raw branches ``(N, 8, 6)`` (NaN: missing) of the family model
        for tip-link poses ``(N, 4, 4)`` (base frame), in slot order, and ``singular`` ``(N, 8)``.

        ``q_seed`` (``(6,)``) supplies the joints left free at singularities (A1 with the wrist
        on the A1 axis, :attr:`FamilyType.free_wrist` at a wrist singularity); 0 without it.
        """
        seed = np.zeros(6) if q_seed is None else np.asarray(q_seed, dtype=float)
        with np.errstate(all="ignore"):  # a degenerate model (a zero link) divides by zero: NaN marks the branch
            Q, sing = self.type.inverse(self.params, self.to_family(np.asarray(T_tip, dtype=float).reshape(-1, 4, 4)),
                                        q1_free=seed[self.type.free_base], qw_free=seed[self.type.free_wrist])
        return Q[:, self.order], sing[:, self.order]

    def reach_message(self, T_tip: NDArray[np.float64]) -> str:
        """Why the tip pose ``T_tip`` (4x4) has no geometric solution, with the distance when known."""
        return self.type.reach_message(self.params, self.to_family(T_tip))

    def as_dict(self) -> dict[str, Any]:
        """What ``kr16kin info`` prints: kind, parameters, frames, refinement and snap distance."""
        p = self.params.as_dict()
        return {"kind": self.kind, "params": p, "T_base_family": self.T_base_family.tolist(),
                "T_family_tip": self.T_family_tip.tolist(), "refined": self.refined,
                "snap_position_m": self.snap.position, "snap_orientation_rad": self.snap.orientation,
                "check_time_s": self.check_time_s}

    def describe(self) -> str:
        """One line: the family and whether (and how far) its model was snapped."""
        if not self.refined:
            return f"{self.type.label}: exact (model reproduces FK to {self.snap.position:.1g} m)"
        return (f"{self.type.label}: closed form on a snapped copy (moved {self.snap.position:.3g} m / "
                f"{self.snap.orientation:.3g} rad), every branch refined by Newton steps on the exact model")



def closest_points(p1: NDArray, d1: NDArray, p2: NDArray, d2: NDArray) -> tuple[NDArray, NDArray, float]:
    """The points of the lines ``p1 + s d1`` and ``p2 + t d2`` (unit directions) nearest each
    other, and their distance; for parallel lines ``p1`` and its foot on the second line."""
    w = p2 - p1
    n = np.cross(d1, d2)
    nn = float(n @ n)
    if nn < 1e-24:  # parallel
        a = p1
        b = p2 - d2 * (d2 @ w)
        return a, b, float(np.linalg.norm(a - b))
    s = float(np.cross(w, d2) @ n) / nn
    t = float(np.cross(w, d1) @ n) / nn
    a, b = p1 + s * d1, p2 + t * d2
    return a, b, float(np.linalg.norm(a - b))
