"""The arm's chain, URDF to model: :mod:`.urdf` (:func:`load_chain`: the 6-joint chain of a URDF, load-time
checks), :mod:`.table` (:class:`JointTable`, :class:`Chain`), :mod:`.kernel` (the compiled chain kernel),
:mod:`.meshes` (mesh files), :mod:`.model` (:class:`~kr16kin.chain.model.Arm`: the Pinocchio model with FK,
Jacobians and limits, below everything that computes with an arm).
"""

from __future__ import annotations

from .table import Chain, ChainJoint, JointTable, Mimic
from .urdf import MAX_DEPTH, PREFERRED_TIPS, load_chain

__all__ = ["Chain", "ChainJoint", "JointTable", "Mimic", "load_chain", "MAX_DEPTH", "PREFERRED_TIPS"]
