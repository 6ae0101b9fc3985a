"""The paper's Section 5: position errors of a real arm.

Measurement campaigns (:mod:`.campaign`), a simulated imperfect arm (:mod:`.simulate`),
kinematic parameters (:mod:`.kinparams`), position-error models (:mod:`.errormodel`,
:mod:`.jointerrors`), calibration (:mod:`.calibration`) and compensated IK
(:mod:`.compensation`)."""

from __future__ import annotations

from . import jointerrors  # noqa: F401  (registers the joint_fourier kind with errormodel.load_model)
