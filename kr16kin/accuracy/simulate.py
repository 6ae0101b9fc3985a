"""A simulated "real" arm and laser-tracker campaigns on it, with known, seeded errors.

:class:`SimulatedArm` is the nominal robot with

1. perturbed geometry (:mod:`kr16kin.accuracy.kinparams`): every joint origin moved by a few tenths of
   a millimetre (``length_mm``), rotated about its joint axis by hundredths of a degree (the
   joint zero offsets, ``zero_deg``) and tilted by thousandths of a degree (axis misalignment,
   ``tilt_deg``); all normal with those standard deviations;
2. cyclic transmission errors on every joint: the true joint angle is
   ``q_i + sum_h a_ih sin(h q_i) + b_ih cos(h q_i)`` for ``h = 1..len(transmission_arcsec)``,
   amplitudes normal with standard deviation ``transmission_arcsec[h-1]`` arcseconds;
3. measurement noise: normal, ``noise_um`` micrometres per axis.

Everything is drawn from ``numpy.random.default_rng(seed)``: the same seed gives the same
arm. Campaigns have their own seed (configurations and noise), so a training and a test
campaign on one arm are disjoint and reproducible.

Configurations are drawn uniformly inside 90 % of each joint range, keeping those whose TCP
is at least ``min_height`` above the base plane (a tracker cannot see through the floor).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .campaign import Campaign
from ..errors import InputError
from .kinparams import ParametricChain, perturbed_robot
from ..joints import check_q
from ..chain.model import Arm, user_class

__all__ = ["SimulatedArm", "sample_configurations"]

ARCSEC = np.pi / (180 * 3600)  # [rad]


def sample_configurations(robot: Arm, n: int, seed: int, *, fraction: float = 0.9,
                          min_height: float = 0.3) -> NDArray[np.float64]:
    """``n`` configurations uniform in the central ``fraction`` of each joint range, TCP z >= ``min_height``.

    Raises:
        InputError: ``n < 1`` or no configuration satisfies the height condition.
    """
    if n < 1:
        raise InputError(f"number of configurations must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    mid, half = (robot.upper + robot.lower) / 2, (robot.upper - robot.lower) / 2 * fraction
    out: list[NDArray] = []
    have = 0
    for _ in range(50):
        q = rng.uniform(mid - half, mid + half, size=(max(2 * n, 64), robot.dof))
        q = q[robot.fk_position_batch(q)[:, 2] >= min_height]
        out.append(q)
        have += len(q)
        if have >= n:
            return np.concatenate(out)[:n]
    raise InputError(f"could not draw {n} configurations with the TCP above z = {min_height} m")


@dataclass
class SimulatedArm:
    """A "real" arm: known geometric and transmission errors, and a noisy laser tracker.

    Build one with :meth:`create`. Attributes:
        nominal: the nominal :class:`Robot` (what the controller believes).
        truth: the perturbed geometry as a :class:`Robot` (no transmission errors).
        chain: the :class:`ParametricChain` of ``nominal``; ``parameters``: the true values (vector).
        transmission: ``(6, H, 2)`` sine / cosine amplitudes [rad] of harmonic ``h`` of each joint.
        noise: measurement noise standard deviation per axis [m].
    """

    nominal: Arm
    truth: Arm
    chain: ParametricChain
    parameters: NDArray[np.float64]
    transmission: NDArray[np.float64]
    noise: float
    seed: int = 0
    settings: dict = field(default_factory=dict)

    @classmethod
    def create(cls, robot: Arm | None = None, *, seed: int = 0, length_mm: float = 0.3, zero_deg: float = 0.02,
               tilt_deg: float = 0.005, transmission_arcsec: tuple[float, ...] = (6.0, 3.0, 1.5),
               noise_um: float = 10.0) -> SimulatedArm:
        """Draw a simulated arm (default: a KR 16-2 with the issue's error magnitudes).

        Args:
            robot: the nominal robot (default :meth:`Robot.kr16`).
            seed: seeds every error of the arm.
            length_mm: std of each origin translation error [mm].
            zero_deg: std of each joint zero offset [deg].
            tilt_deg: std of each axis misalignment angle [deg].
            transmission_arcsec: std of the harmonic amplitudes ``h = 1, 2, ...`` [arcsec].
            noise_um: tracker noise std per axis [micrometre].

        Raises:
            InputError: a negative magnitude.
        """
        mags = dict(length_mm=length_mm, zero_deg=zero_deg, tilt_deg=tilt_deg, noise_um=noise_um)
        for k, v in mags.items():
            if not v >= 0:
                raise InputError(f"{k} must be >= 0, got {v}")
        if any(not a >= 0 for a in transmission_arcsec):
            raise InputError(f"transmission_arcsec must be >= 0, got {transmission_arcsec}")
        robot = robot or user_class().kr16()
        chain = ParametricChain(robot)
        rng = np.random.default_rng(seed)
        sd = np.array([length_mm * 1e-3 if not p.rotation else
                       np.radians(zero_deg) if p.kind == "zero" else np.radians(tilt_deg)
                       for p in chain.parameters])
        x = rng.normal(0.0, 1.0, chain.size) * sd
        H = len(transmission_arcsec)
        tr = rng.normal(0.0, 1.0, (robot.dof, H, 2)) * (np.asarray(transmission_arcsec, float) * ARCSEC)[None, :, None]
        return cls(robot, perturbed_robot(chain, x), chain, x, tr, noise_um * 1e-6, seed,
                   dict(mags, transmission_arcsec=tuple(transmission_arcsec)))

    def parameter_dict(self) -> dict[str, float]:
        """The true geometric parameters by name (m, rad)."""
        return dict(zip(self.chain.names, self.parameters.tolist()))

    def transmission_error(self, q: ArrayLike) -> NDArray[np.float64]:
        """The joint-angle error of the transmissions at readings ``q``, ``(N, 6)`` [rad]."""
        Q = np.atleast_2d(check_q(q, self.nominal.dof))
        h = np.arange(1, self.transmission.shape[1] + 1)
        hq = Q[:, :, None] * h  # (N, 6, H)
        return (np.sin(hq) * self.transmission[None, :, :, 0] + np.cos(hq) * self.transmission[None, :, :, 1]).sum(-1)

    def true_positions(self, q: ArrayLike) -> NDArray[np.float64]:
        """Noise-free TCP positions [m] of the real arm at joint readings ``q``, ``(N, 3)``."""
        Q = np.atleast_2d(check_q(q, self.nominal.dof))
        return self.truth.fk_position_batch(Q + self.transmission_error(Q))

    def measure(self, q: ArrayLike, seed: int) -> NDArray[np.float64]:
        """Tracker measurements of the TCP at readings ``q``: true positions plus seeded noise."""
        p = self.true_positions(q)
        return p + np.random.default_rng(seed).normal(0.0, self.noise, p.shape)

    def campaign(self, n: int, seed: int, **sampling: float) -> Campaign:
        """A campaign of ``n`` configurations (:func:`sample_configurations`) and their measurements.

        The configurations and the noise both come from ``seed`` (different streams).
        """
        q = sample_configurations(self.nominal, n, seed, **sampling)
        return Campaign(q, self.measure(q, seed + 7_919_000),
                        (f"simulated {self.nominal.name}: arm seed {self.seed}, campaign seed {seed}, "
                         f"errors {self.settings}",))
