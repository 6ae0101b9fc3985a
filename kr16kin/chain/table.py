"""The chain's joints as tables: the joints a URDF declares, their axes, placements and mimics.

:class:`JointTable` holds every movable chain joint (axes, placements in the previous joint's
frame, the Rodrigues tables that the compiled chain kernel :mod:`kr16kin.chain.kernel` multiplies);
:class:`Chain` is what :func:`kr16kin.chain.urdf.load_chain` found in a URDF, the input of
:class:`kr16kin.chain.model.Arm`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

__all__ = ["Chain", "ChainJoint", "JointTable", "Mimic"]


@dataclass(frozen=True)
class Mimic:
    """A joint that follows another: ``q = multiplier * q_leader + offset`` [rad]."""

    joint: str  # the leader's name
    multiplier: float = 1.0
    offset: float = 0.0  # [rad]


@dataclass(frozen=True)
class ChainJoint:
    """One movable joint of the base-to-tip chain as the URDF declares it."""

    name: str
    type: str  # "revolute" or "continuous" (as written in the URDF)
    parent: str
    child: str
    mimic: Mimic | None = None


@dataclass(frozen=True, eq=False)
class JointTable:
    """Every movable joint of the chain (mimic joints included), base to tip, ``n >= 6`` rows.

    Attributes:
        names: the joints' names.
        axes: ``(n, 3)`` unit rotation axis of each joint in its own frame.
        placements: ``(n, 4, 4)`` each joint's frame in the previous joint's frame at zero angle
            (the first in Pinocchio's world frame): Pinocchio's ``jointPlacements``.
        source: ``(n,)`` the independent joint (index into ``q``, 0..5) driving each row.
        scaling, offset: ``(n,)`` row ``i`` turns by ``scaling[i] * q[source[i]] + offset[i]`` [rad]
            (1 and 0 for the independent joints).
        rodrigues: ``(n, 3, 10)`` per row ``[A0 | A1 | A2 | p]``: the joint's rotation composed with
            its placement is ``R(t) = A0 + sin t A1 + cos t A2`` (Rodrigues) and ``p`` its placement's
            translation, so that a chain product costs two multiply-adds per entry.
        independent: ``(6,)`` the rows of the independent joints.
    """

    names: tuple[str, ...]
    axes: NDArray[np.float64]
    placements: NDArray[np.float64]
    source: NDArray[np.int64]
    scaling: NDArray[np.float64]
    offset: NDArray[np.float64]
    rodrigues: NDArray[np.float64]
    independent: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.names)

    @property
    def has_mimic(self) -> bool:
        return len(self.names) > len(self.independent)

    def angles(self, Q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The rotation angle of every row for configurations ``Q`` ``(..., 6)``: ``(..., n)``."""
        if not self.has_mimic:
            return Q
        return Q[..., self.source] * self.scaling + self.offset

    def origin_in(self, Q: NDArray[np.float64], i: int, j: int) -> NDArray[np.float64]:
        """Origin of row ``j``'s frame in row ``i``'s frame (after row ``i``'s rotation), ``(K, 3)``,
        for configurations ``Q`` ``(K, 6)``; ``i < j``. Vectorised over ``K`` (no loop over it)."""
        Q = np.atleast_2d(Q)
        A = self.angles(Q)
        W = self.rodrigues
        v = np.broadcast_to(W[j, :, 9], (len(Q), 3))
        for r in range(j - 1, i, -1):
            s, c = np.sin(A[:, r])[:, None], np.cos(A[:, r])[:, None]
            v = W[r, :, 9] + v @ W[r, :, 0:3].T + s * (v @ W[r, :, 3:6].T) + c * (v @ W[r, :, 6:9].T)
        return v

    @classmethod
    def from_model(cls, model: pin.Model, axes: NDArray[np.float64]) -> JointTable:
        """The table of a serial Pinocchio model whose joints ``1..njoints-1`` have the unit ``axes``."""
        n = model.njoints - 1
        src, scale, off, indep = np.zeros(n, np.int64), np.ones(n), np.zeros(n), []
        for i in range(1, n + 1):
            jm = model.joints[i]
            if jm.shortname() == "JointModelMimic":
                mm = jm.extract()
                src[i - 1], scale[i - 1], off[i - 1] = model.idx_qs[i], float(mm.scaling), float(mm.offset)
            else:
                src[i - 1] = model.idx_qs[i]
                indep.append(i - 1)
        W = np.empty((n, 3, 10))
        P = np.empty((n, 4, 4))
        for k in range(n):
            a = axes[k]
            K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            M = model.jointPlacements[k + 1]
            R = M.rotation
            W[k, :, 0:3] = R @ (np.eye(3) + K @ K)  # Rodrigues: Rot = I + sin t K + (1 - cos t) K^2
            W[k, :, 3:6] = R @ K
            W[k, :, 6:9] = -R @ K @ K
            W[k, :, 9] = M.translation
            P[k] = M.homogeneous
        arrays = [np.asarray(axes, dtype=float), P, src, scale, off, W, np.array(indep, np.int64)]
        for a in arrays:
            a.flags.writeable = False
        return cls(tuple(model.names[1:]), *arrays)


@dataclass(frozen=True, eq=False)
class Chain:
    """What :func:`load_chain` found: the chain, its Pinocchio models and frames.

    Attributes:
        name: the URDF's robot name.
        where: the file (or ``"<string>"``) for messages.
        base_link, tip_link: the chain's ends.
        joints: the 6 independent joints, base to tip; ``mimics``: the chain's mimic joints.
        xml: the URDF as loaded (continuous chain joints rewritten as revolute on [-pi, pi],
            axes normalised, mimic elements off the chain removed).
        full_model: Pinocchio model of the whole URDF; ``locked``: its joint ids locked at zero.
        model: the chain's model (``nq = 6``); ``table``: its :class:`JointTable`.
        base_frame, tip_frame: Pinocchio frame ids of the base and tip links in ``model``.
        T_world_base: ``(4, 4)`` the base link in Pinocchio's world frame.
        T_last_joint_tip: ``(4, 4)`` the tip link in the last chain joint's frame.
        mimic: the models were built with Pinocchio's mimic joints.
    """

    name: str
    where: str
    base_link: str
    tip_link: str
    joints: tuple[ChainJoint, ...]
    mimics: tuple[ChainJoint, ...]
    xml: str
    full_model: pin.Model
    locked: tuple[int, ...]
    model: pin.Model
    table: JointTable
    base_frame: int
    tip_frame: int
    T_world_base: NDArray[np.float64]
    T_last_joint_tip: NDArray[np.float64]
    mimic: bool
