"""Inverse dynamics (joint torques), payload, and forward simulation under computed torque.

The paper (Section 7, Fig. 9) reads joint forces from ADAMS for two joint solutions of one
path; here Pinocchio stands in for ADAMS:

* :func:`joint_torques`: ``tau = M(q) qdd + C(q, qd) qd + g(q)`` by the recursive
  Newton-Euler algorithm (``pin.rnea``), looped over ``(N, 6)`` samples, gravity along
  ``-z`` of the base (9.81 m/s^2), optionally with a :class:`Payload` at the flange.
* :class:`Payload`: a rigid body fixed to the tip frame (``tool0``, KUKA ``$FLANGE``):
  mass [kg], centre of mass [m] and inertia about the COM [kg m^2], both in the tip frame.
  :data:`RATED_PAYLOAD` is the KR 16-2's rated 16 kg with an *assumed* COM 0.10 m along the
  flange z axis and the inertia of a solid cylinder (radius 0.08 m, height 0.20 m) about it
  (the data sheet gives the mass only; these are documented estimates).
* :func:`model_with_payload`: a copy of the robot's model with the payload's inertia
  appended to the last joint's body at the tip frame's placement (``appendBodyToJoint``).
* :func:`torque_stats`: peak and RMS torque per joint, and the peak against the effort limits.
* :func:`simulate`: forward dynamics (``pin.aba``) of the arm driven by a computed-torque
  controller ``tau = rnea(q, qd, qdd_d + Kd (qd_d - qd) + Kp (q_d - q))`` (a continuous-time
  control law, evaluated at every stage of a classic RK4 step), optionally with a different payload in the
  controller's model than in the plant, and torque saturation at the effort limits.

Threads: the caches (payload models per robot, Pinocchio data per robot and thread) are
kept here, not on the robot; the functions are safe to call on one robot from several threads.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, short_repr
from .joints import SampledTrajectory, check_q

if TYPE_CHECKING:
    from .motion.interpolation import JointTrajectory
    from .chain.model import Arm

__all__ = ["Payload", "RATED_PAYLOAD", "rated_payload", "model_with_payload", "joint_torques", "torque_stats", "TorqueStats",
           "simulate", "Simulation"]


@dataclass(frozen=True)
class Payload:
    """A rigid load fixed to the tip frame.

    Attributes:
        mass: [kg], >= 0.
        com: centre of mass in the tip frame [m], ``(3,)``.
        inertia: ``(3, 3)`` symmetric positive semi-definite inertia about the COM [kg m^2],
            in tip-frame axes (satisfying the triangle inequality of principal moments).

    Raises:
        InputError: negative or non-finite mass, a malformed COM, an inertia that is not
            symmetric, not PSD, or violates the triangle inequality.
    """

    mass: float
    com: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    inertia: NDArray[np.float64] = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self) -> None:
        real = isinstance(self.mass, (int, float, np.integer, np.floating)) and not isinstance(self.mass, (bool, np.bool_))
        try:
            m = float(self.mass) if real else np.nan
        except OverflowError:
            m = np.inf
        if not np.isfinite(m) or m < 0:
            raise InputError(f"payload mass must be a finite number >= 0 kg, got {short_repr(self.mass)}")
        c = _reals(self.com, (3,), "payload com must be a finite 3-vector [m]")
        inertia = _reals(self.inertia, (3, 3), "payload inertia must be a finite 3x3 matrix [kg m^2]")
        scale = max(1e-12, float(np.abs(inertia).max()))
        if np.abs(inertia - inertia.T).max() > 1e-9 * scale:
            raise InputError(f"payload inertia must be symmetric, got {inertia.tolist()}")
        ev = np.linalg.eigvalsh(inertia)
        if ev[0] < -1e-12 * scale:
            raise InputError(f"payload inertia must be positive semi-definite, eigenvalues {ev.tolist()}")
        if ev[0] + ev[1] < ev[2] - 1e-9 * scale:
            raise InputError(f"payload inertia violates the triangle inequality (principal moments {ev.tolist()})")
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "com", c)
        object.__setattr__(self, "inertia", inertia)

    def key(self) -> tuple[float, ...]:
        return (self.mass, *self.com.tolist(), *self.inertia.ravel().tolist())

    def to_dict(self) -> dict[str, Any]:
        return {"mass_kg": self.mass, "com_m": self.com.tolist(), "inertia_kg_m2": self.inertia.tolist()}


def _reals(x: Any, shape: tuple[int, ...], expected: str) -> NDArray[np.float64]:
    """``x`` as a float array of ``shape`` if it holds finite real numbers (no text, no bools)."""
    try:
        raw = np.asarray(x)
        a = raw.astype(float) if raw.dtype.kind in "iuf" else None
    except (TypeError, ValueError, OverflowError):
        a = None
    if a is None or a.shape != shape or not np.all(np.isfinite(a)):
        raise InputError(f"{expected}, got {short_repr(x)}")
    return a


def _cylinder(m: float, r: float, h: float) -> NDArray[np.float64]:
    ixy = m * (3 * r * r + h * h) / 12
    return np.diag([ixy, ixy, m * r * r / 2])


#: The KR 16-2's rated payload: 16 kg, COM 0.10 m along the flange z axis (assumed), inertia of a
#: solid cylinder r = 0.08 m, h = 0.20 m about its axis along flange z (assumed).
RATED_PAYLOAD = Payload(16.0, np.array([0.0, 0.0, 0.10]), _cylinder(16.0, 0.08, 0.20))


def rated_payload(mass: float) -> Payload:
    """:data:`RATED_PAYLOAD` of another ``mass`` [kg]: the same COM, the inertia scaled by ``mass / 16 kg``.

    Raises:
        InputError: a negative or non-finite mass (:class:`Payload`'s check).
    """
    m = float(Payload(mass).mass)  # the mass checked first
    return Payload(m, RATED_PAYLOAD.com, RATED_PAYLOAD.inertia * (m / RATED_PAYLOAD.mass))


class _Caches:
    """One robot's dynamics caches: payload models (shared) and Pinocchio data/pools (per thread)."""

    def __init__(self) -> None:
        self.payload_models: dict[Any, pin.Model] = {}
        self.local = threading.local()


#: robot -> its caches; weak on the robot, so that a dropped robot frees them.
_CACHES: weakref.WeakKeyDictionary[Arm, _Caches] = weakref.WeakKeyDictionary()


def _caches(robot: Arm) -> _Caches:
    c = _CACHES.get(robot)
    if c is None:
        c = _CACHES.setdefault(robot, _Caches())
    return c


def model_with_payload(robot: Arm, payload: Payload | None) -> pin.Model:
    """The robot's Pinocchio model, or a copy with ``payload`` appended at the tip frame.

    The copy is cached per robot and payload value.

    Raises:
        InputError: ``payload`` is neither None nor a :class:`Payload`.
    """
    if payload is not None and not isinstance(payload, Payload):
        raise InputError(f"payload must be a kr16kin.dynamics.Payload or None, got {short_repr(payload)}")
    if payload is None or payload.mass == 0 and not payload.inertia.any():
        return robot.model
    cache = _caches(robot).payload_models
    key = payload.key()
    if key not in cache:
        model = pin.Model(robot.model)
        frame = model.frames[model.getFrameId(robot.tip_link)]
        inertia = pin.Inertia(payload.mass, payload.com, payload.inertia)
        model.appendBodyToJoint(frame.parentJoint, inertia, frame.placement)
        cache.setdefault(key, model)
    return cache[key]


def _thread_cache(robot: Arm, name: str) -> dict[int, tuple[pin.Model, Any]]:
    local = _caches(robot).local
    cache = getattr(local, name, None)
    if cache is None:
        cache = {}
        setattr(local, name, cache)
    return cache


def _data(model: pin.Model, robot: Arm) -> pin.Data:
    """The calling thread's Pinocchio data for ``model``."""
    cache = _thread_cache(robot, "data")
    if id(model) not in cache:
        cache[id(model)] = (model, model.createData())  # keep the model alive with its data
    return cache[id(model)][1]


def _pool(model: pin.Model, robot: Arm) -> pin.ModelPool:
    """The calling thread's Pinocchio model pool for ``model`` (``rneaInParallel``)."""
    cache = _thread_cache(robot, "pool")
    if id(model) not in cache:
        cache[id(model)] = (model, pin.ModelPool(model, 1))
    return cache[id(model)][1]


def joint_torques(robot: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike,
                  payload: Payload | None = None, *, threads: int = 1) -> NDArray[np.float64]:
    """Inverse dynamics ``tau = M(q) qdd + C(q, qd) qd + g(q)`` [N m] by Pinocchio RNEA.

    A batch runs in one call of ``pin.rneaInParallel`` (the loop over samples in C++).

    Args:
        q, qd, qdd: ``(N, 6)`` (or ``(6,)``) positions [rad], velocities [rad/s], accelerations [rad/s^2].
        payload: a load at the tip frame, or None (the bare arm).
        threads: OpenMP threads for a batch (default 1).

    Returns:
        ``(N, 6)`` (or ``(6,)``) joint torques [N m].

    Raises:
        InputError: shapes differ or hold NaN/inf, or ``threads < 1``.
    """
    Q, V, A = (check_q(x, robot.dof, w) for x, w in ((q, "q"), (qd, "qd"), (qdd, "qdd")))
    if not (Q.shape == V.shape == A.shape):
        raise InputError(f"q, qd, qdd must have the same shape, got {Q.shape}, {V.shape}, {A.shape}")
    model = model_with_payload(robot, payload)
    if Q.ndim == 1:
        return pin.rnea(model, _data(model, robot), Q, V, A).copy()
    if not isinstance(threads, (int, np.integer)) or isinstance(threads, bool) or threads < 1:
        raise InputError(f"threads must be an integer >= 1, got {threads!r}")
    tau = np.empty((robot.dof, len(Q)), order="F")
    if len(Q):
        pin.rneaInParallel(int(threads), _pool(model, robot), Q.T, V.T, A.T, tau)
    return tau.T.copy()


@dataclass(frozen=True)
class TorqueStats:
    """Per joint: ``peak`` max |tau|, ``rms``, ``peak_ratio`` = peak / effort limit, ``exceeds`` (bool)."""

    peak: NDArray[np.float64]
    rms: NDArray[np.float64]
    peak_ratio: NDArray[np.float64]
    exceeds: NDArray[np.bool_]

    def to_dict(self) -> dict[str, Any]:
        return {"peak_Nm": self.peak.tolist(), "rms_Nm": self.rms.tolist(), "peak_ratio": self.peak_ratio.tolist(),
                "exceeds_limit": self.exceeds.tolist()}


def torque_stats(tau: ArrayLike, effort_limits: ArrayLike) -> TorqueStats:
    """Peak and RMS of ``tau`` ``(N, 6)`` per joint, against ``effort_limits`` ``(6,)`` [N m]."""
    T = np.atleast_2d(np.asarray(tau, dtype=float))
    lim = np.asarray(effort_limits, dtype=float)
    peak = np.abs(T).max(axis=0)
    rms = np.sqrt(np.mean(T**2, axis=0))
    ratio = np.divide(peak, lim, out=np.full_like(peak, np.inf), where=lim > 0)
    return TorqueStats(peak, rms, ratio, ratio > 1)


@dataclass(frozen=True)
class Simulation(SampledTrajectory):
    """Result of :func:`simulate`: the plant's motion (``t``, ``q``, ``qd``, ``qdd`` ``(M, 6)``, a
    :class:`kr16kin.joints.SampledTrajectory`), ``tau`` applied, ``tracking_error`` ``(M,)`` =
    |q - q_d| [rad], ``saturated`` (bool: a torque hit its limit)."""

    tau: NDArray[np.float64]
    tracking_error: NDArray[np.float64]
    saturated: bool


def simulate(robot: Arm, trajectory: JointTrajectory, *, payload: Payload | None = None,
             controller_payload: Any = "same", dt: float = 1e-3, kp: float = 400.0, kd: float = 40.0,
             q0: ArrayLike | None = None, saturate: bool = True) -> Simulation:
    """Forward-simulate the arm tracking ``trajectory`` under computed-torque control.

    Args:
        robot: the arm; ``payload`` is the load the plant carries.
        trajectory: a :class:`kr16kin.motion.interpolation.JointTrajectory` (``evaluate(t)``, ``duration``).
        controller_payload: the load the controller's model assumes (``"same"`` = ``payload``; None = none).
        dt: control period and integration step [s].
        kp, kd: PD gains [1/s^2], [1/s] on the joint errors (critically damped for kd = 2 sqrt(kp)).
        q0: initial configuration (default: the trajectory's start; the start velocity is the
            trajectory's).
        saturate: clip torques at the URDF effort limits.

    Raises:
        InputError: non-positive ``dt``/gains, or a bad ``q0``.
    """
    if not (dt > 0 and kp >= 0 and kd >= 0):
        raise InputError(f"dt must be > 0 and gains >= 0, got dt={dt!r}, kp={kp!r}, kd={kd!r}")
    plant = model_with_payload(robot, payload)
    ctrl = model_with_payload(robot, payload if controller_payload == "same" else controller_payload)
    dp, dc = plant.createData(), ctrl.createData()
    n = int(np.ceil(trajectory.duration / dt)) + 1
    t = np.minimum(np.arange(n) * dt, trajectory.duration)
    qd_des, vd_des, ad_des = trajectory.evaluate(t)
    lim = robot.effort_limits
    q = qd_des[0].copy() if q0 is None else check_q(q0, robot.dof, "q0").copy()
    v = vd_des[0].copy()
    Q, V, A, TAU = (np.empty((n, robot.dof)) for _ in range(4))
    saturated = False

    def control(tk: float, x: NDArray, w: NDArray) -> NDArray:
        qd_k, vd_k, ad_k = (a[0] for a in trajectory.evaluate([min(tk, trajectory.duration)]))
        tau = pin.rnea(ctrl, dc, x, w, ad_k + kd * (vd_k - w) + kp * (qd_k - x)).copy()
        return np.clip(tau, -lim, lim) if saturate else tau

    def f(tk: float, x: NDArray, w: NDArray) -> tuple[NDArray, NDArray]:
        tau = control(tk, x, w)
        return pin.aba(plant, dp, x, w, tau).copy(), tau

    for k in range(n):
        a1, tau = f(t[k], q, v)
        saturated |= bool(saturate and np.any(np.abs(tau) >= lim))
        Q[k], V[k], TAU[k], A[k] = q, v, tau, a1
        if k == n - 1:
            break
        h = t[k + 1] - t[k] if t[k + 1] > t[k] else dt
        v2 = v + 0.5 * h * a1
        a2, _ = f(t[k] + h / 2, q + 0.5 * h * v, v2)
        v3 = v + 0.5 * h * a2
        a3, _ = f(t[k] + h / 2, q + 0.5 * h * v2, v3)
        v4 = v + h * a3
        a4, _ = f(t[k] + h, q + h * v3, v4)
        q = q + h / 6 * (v + 2 * v2 + 2 * v3 + v4)
        v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    err = np.linalg.norm(Q - qd_des, axis=1)
    return Simulation(t, Q, V, A, TAU, err, saturated)
