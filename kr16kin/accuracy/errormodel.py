"""The paper's position-error models (Section 5, Eqs. 24-27), fitted to measured campaigns.

The positioning error of the real arm at joint readings ``theta`` is ``e = p_measured -
p_robot(theta)``, ``p_robot`` being the FK of a reference :class:`Robot` (the nominal arm,
or a calibrated one from :mod:`kr16kin.accuracy.calibration` when modelling what calibration left).
Each Cartesian direction ``d in (x, y, z)`` is modelled separately, additively per joint:

* Fourier (Eq. 25), ``r`` harmonics, ``1 + 12 r`` coefficients per direction::

      e_d = K + sum_{q=1..r} sum_{i=1..6} A_qi cos(q theta_i) + B_qi sin(q theta_i)

* ordinary polynomial (Eq. 27), degree ``k``, ``1 + 6 k`` coefficients per direction::

      e_d = Q + sum_{j=1..k} sum_{i=1..6} A_ji theta_i^j

The per-joint constants ``K_i`` (``Q_i``) of Eqs. 24-27 only ever appear summed, so they are
one constant per direction (``K = sum_i K_i``): the individual ``K_i`` are not identifiable
and are not modelled. There are no products of joints, so these models cannot represent the
coupled effect of a link-length or joint-zero error (it scales with the arm's posture); use
:func:`kr16kin.accuracy.calibration.calibrate` for those and fit these models on what is left.

Fitting is linear least squares on the three directions at once, with columns scaled to unit
RMS for conditioning (the coefficients reported are in the paper's form: m, m/rad^j), and an
optional ridge penalty ``ridge * |scaled coefficients|^2`` (the constant is not penalised).
Without ridge, a campaign with fewer measurements than coefficients, or whose design matrix is
rank deficient (a joint never moved), is refused with :class:`~kr16kin.errors.InputError`.
With ridge such a fit is allowed but says so: it emits an :class:`UnderdeterminedFitWarning`
and sets ``model.underdetermined`` (also saved in the JSON file): the coefficients are then
the penalty's choice among many that fit equally well, and only the predictions mean anything.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Sequence, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..joints import check_q
from ..chain.model import Arm, user_class

__all__ = ["ErrorModel", "FourierErrorModel", "PolynomialErrorModel", "NullErrorModel", "Score",
           "UnderdeterminedFitWarning", "error_stats", "cross_validate", "load_model", "check_campaign",
           "fit_least_squares", "register", "REQUIRED"]


class UnderdeterminedFitWarning(UserWarning):
    """A ridge-regularised fit had fewer measurements than coefficients, or a rank-deficient design."""


@dataclass(frozen=True)
class Score:
    """Position errors before and after a model, over one campaign [m]."""

    n: int
    rms_before: float
    max_before: float
    rms_after: float
    max_after: float

    @property
    def ratio(self) -> float:
        """RMS after / RMS before."""
        return self.rms_after / self.rms_before if self.rms_before > 0 else float("nan")

    def to_dict(self) -> dict[str, float]:
        return {"n": self.n, "rms_before_mm": self.rms_before * 1e3, "max_before_mm": self.max_before * 1e3,
                "rms_after_mm": self.rms_after * 1e3, "max_after_mm": self.max_after * 1e3, "ratio": self.ratio}


def error_stats(err: ArrayLike) -> tuple[float, float]:
    """RMS and max of the Euclidean norms of ``(N, 3)`` errors."""
    n = np.linalg.norm(np.atleast_2d(err), axis=1)
    return float(np.sqrt(np.mean(n ** 2))), float(n.max())


def check_campaign(q: ArrayLike, measured: ArrayLike) -> tuple[NDArray, NDArray]:
    """A campaign's readings ``(N, 6)`` [rad] and measured positions ``(N, 3)`` [m], validated.

    Raises:
        InputError: bad shapes, or NaN/inf (the message names the rows).
    """
    Q = np.atleast_2d(check_q(q, 6))
    P = np.atleast_2d(np.asarray(measured, dtype=float))
    if P.shape != (len(Q), 3):
        raise InputError(f"measured positions must have shape ({len(Q)}, 3) to match q, got {P.shape}")
    if not np.all(np.isfinite(P)):
        raise InputError(f"measured positions hold NaN/inf at rows {np.where(~np.isfinite(P).all(1))[0].tolist()}")
    return Q, P


def fit_least_squares(A: NDArray, E: NDArray, ridge: float, n_measurements: int, names: list[str], who: str,
           what: str, *, constant_first: bool = True) -> tuple[NDArray, bool]:
    """Least squares ``A c ~ E`` on unit-RMS columns, with ``ridge``; returns ``(c, underdetermined)``.

    ``A (M, m)``, ``E (M,)`` or ``(M, 3)``; with ``constant_first`` the first column is the
    constant, which is not penalised. ``what`` names the rows in messages ("measurements",
    "scalar measurements").

    Raises:
        InputError: without ridge, fewer rows than coefficients or a rank-deficient design.
    """
    M, m = A.shape
    scale = np.sqrt(np.mean(A ** 2, axis=0))
    scale[scale == 0] = 1.0
    As = A / scale
    sv = np.linalg.svd(As, compute_uv=False)
    rank = int(np.sum(sv > sv[0] * 1e-10)) if len(sv) else 0
    problem = ""
    if M < m:
        problem = f"{M} {what} for {m} coefficients per direction" if what == "measurements" else \
            f"{M} {what} for {m} coefficients"
    elif rank < m:
        weak = [names[k] for k in np.where(np.ptp(A, axis=0) < 1e-12)[0] if k > 0 or not constant_first]
        problem = (f"the design matrix has rank {rank} < {m} coefficients"
                   + (f" (constant over the campaign: {', '.join(weak)})" if weak else ""))
    if ridge == 0:
        if M < m:
            raise InputError(f"{who}: {problem}; give at least {m} {what}, fewer terms, or ridge > 0")
        if problem:
            raise InputError(f"{who}: {problem}; vary every joint, use fewer terms, or ridge > 0")
        c, *_ = np.linalg.lstsq(As, E, rcond=None)
    else:
        if problem:
            warnings.warn(f"{who}: {problem}: the fit is underdetermined and only the ridge penalty ({ridge:g}) "
                          "picks the coefficients; predictions away from the campaign are not supported by data",
                          UnderdeterminedFitWarning, stacklevel=3)
        D = np.full(m, ridge * n_measurements)
        if constant_first:
            D[0] = 0.0
        c = np.linalg.solve(As.T @ As + np.diag(D), As.T @ E)
    return (c.T / scale).T, bool(problem)


M = TypeVar("M", bound="ErrorModel")

#: Marks a parameter of :attr:`ErrorModel.saved` that a saved file must have.
REQUIRED: Any = object()

#: Every model kind by its ``kind`` name (filled by :func:`register`; :mod:`.jointerrors` adds its own).
_KINDS: dict[str, type[ErrorModel]] = {}


def register(cls: type[M]) -> type[M]:
    """Class decorator: make a model kind known to :func:`load_model` and :func:`cross_validate`."""
    _KINDS[cls.kind] = cls
    return cls


class ErrorModel:
    """Base class: ``p_real(q) ~ robot.fk(q) + predict(q)``.

    Attributes:
        robot: the reference robot whose FK the error is measured against.
        coefficients: ``(n_terms, 3)`` in the paper's form (columns x, y, z), None until fitted.
    """

    kind: ClassVar[str] = "base"
    #: Constructor parameters written by :meth:`save` besides ``ridge``: name -> default for
    #: files that lack it (:data:`REQUIRED`: the file must have it).
    saved: ClassVar[dict[str, Any]] = {}

    def __init__(self, robot: Arm, *, ridge: float = 0.0) -> None:
        if not ridge >= 0:
            raise InputError(f"ridge must be >= 0, got {ridge}")
        self.robot = robot
        self.ridge = float(ridge)
        self.coefficients: NDArray[np.float64] | None = None
        self.train_score: Score | None = None
        self.underdetermined = False

    # -- the form of the model
    def design(self, q: ArrayLike) -> NDArray[np.float64]:
        """The design matrix ``(N, n_terms)`` (first column the constant)."""
        raise NotImplementedError

    def term_names(self) -> list[str]:
        raise NotImplementedError

    def _params(self) -> dict[str, Any]:
        return {}

    @property
    def n_terms(self) -> int:
        return len(self.term_names())

    # -- fitting and use
    def fit(self, q: ArrayLike, measured: ArrayLike) -> ErrorModel:
        """Fit to a campaign: ``q (N, 6)`` [rad], ``measured (N, 3)`` [m]. Returns ``self``.

        Raises:
            InputError: bad shapes / NaN; fewer measurements than coefficients or a rank-deficient
                design without ``ridge`` (the message says how many are needed, or which terms).
        """
        Q, P = check_campaign(q, measured)
        E = P - self.robot.fk_position_batch(Q)
        A = self.design(Q)
        c, self.underdetermined = fit_least_squares(A, E, self.ridge, len(Q), self.term_names(),
                                                     type(self).__name__, "measurements")
        self.coefficients = c
        self.train_score = self.score(Q, P)
        return self

    def predict(self, q: ArrayLike) -> NDArray[np.float64]:
        """Predicted error ``(N, 3)`` [m] at readings ``q``.

        Raises:
            InputError: bad ``q``, or the model is not fitted.
        """
        if self.coefficients is None:
            raise InputError(f"{type(self).__name__} is not fitted: call fit(q, measured) first")
        return self.design(np.atleast_2d(check_q(q, 6))) @ self.coefficients

    def predict_positions(self, q: ArrayLike) -> NDArray[np.float64]:
        """Predicted real TCP positions ``robot FK + predict``, ``(N, 3)`` [m]."""
        Q = np.atleast_2d(check_q(q, 6))
        return self.robot.fk_position_batch(Q) + self.predict(Q)

    def score(self, q: ArrayLike, measured: ArrayLike, before: Arm | None = None) -> Score:
        """RMS and max position error [m] before (``before`` FK, default this model's robot) and after."""
        Q, P = check_campaign(q, measured)
        rb, mb = error_stats(P - (before or self.robot).fk_position_batch(Q))
        ra, ma = error_stats(P - self.predict_positions(Q))
        return Score(len(Q), rb, mb, ra, ma)

    # -- persistence
    def _coefficients_json(self) -> dict[str, list[float]]:
        return {d: self.coefficients[:, k].tolist() for k, d in enumerate("xyz")}

    def _load_coefficients(self, d: dict[str, Any]) -> NDArray[np.float64]:
        return np.array([d[a] for a in "xyz"], dtype=float).T.reshape(-1, 3)

    def to_dict(self) -> dict[str, Any]:
        if self.coefficients is None:
            raise InputError(f"{type(self).__name__} is not fitted: nothing to save")
        r = self.robot
        return {"format": "kr16kin.accuracy.errormodel/1", "kind": self.kind, **self._params(), "ridge": self.ridge,
                "units": {"q": "rad", "error": "m"}, "terms": self.term_names(),
                "underdetermined": self.underdetermined,
                "coefficients": self._coefficients_json(),
                "train_score": self.train_score.to_dict() if self.train_score else None,
                "robot": {"name": r.name, "base": r.base_link, "tip": r.tip_link, "tool": r.tool.tolist(),
                          "urdf": r.urdf_text}}

    def save(self, path: str | Path) -> Path:
        """Write the fitted model, with its reference robot's URDF, as JSON."""
        p = Path(path)
        p.write_text(json.dumps(self.to_dict(), indent=1))
        return p

    @classmethod
    def from_saved(cls, robot: Arm, d: dict[str, Any]) -> ErrorModel:
        """An unfitted model of this kind with the parameters of a saved dict (:meth:`to_dict`).

        Raises:
            KeyError: a required parameter is missing.
        """
        params = {k: (d[k] if v is REQUIRED else d.get(k, v)) for k, v in cls.saved.items()}
        return cls(robot, **params, ridge=d["ridge"])


@register
class NullErrorModel(ErrorModel):
    """Predicts no error: a calibrated robot alone, in the same file format as the others."""

    kind = "none"

    @classmethod
    def from_saved(cls, robot: Arm, d: dict[str, Any]) -> NullErrorModel:
        return cls(robot)

    def __init__(self, robot: Arm) -> None:
        super().__init__(robot)
        self.coefficients = np.zeros((0, 3))

    def design(self, q: ArrayLike) -> NDArray[np.float64]:
        return np.zeros((len(np.atleast_2d(q)), 0))

    def term_names(self) -> list[str]:
        return []

    def fit(self, q: ArrayLike, measured: ArrayLike) -> NullErrorModel:
        self.train_score = self.score(q, measured)
        return self


@register
class FourierErrorModel(ErrorModel):
    """The paper's Fourier model (Eq. 25) with ``harmonics`` = r (see the module docstring)."""

    kind = "fourier"
    saved = {"harmonics": REQUIRED}

    def __init__(self, robot: Arm, harmonics: int = 3, *, ridge: float = 0.0) -> None:
        if not (isinstance(harmonics, (int, np.integer)) and harmonics >= 0):
            raise InputError(f"harmonics must be an integer >= 0, got {harmonics!r}")
        super().__init__(robot, ridge=ridge)
        self.harmonics = int(harmonics)

    def design(self, q: ArrayLike) -> NDArray[np.float64]:
        Q = np.atleast_2d(q)
        h = np.arange(1, self.harmonics + 1)
        hq = (Q[:, None, :] * h[None, :, None]).reshape(len(Q), -1)  # (N, r*6), harmonic-major
        return np.hstack([np.ones((len(Q), 1)), np.cos(hq), np.sin(hq)])

    def term_names(self) -> list[str]:
        idx = [(h, i) for h in range(1, self.harmonics + 1) for i in range(1, 7)]
        return ["K"] + [f"A_{h},{i} cos({h} th{i})" for h, i in idx] + [f"B_{h},{i} sin({h} th{i})" for h, i in idx]

    def _params(self) -> dict[str, Any]:
        return {"harmonics": self.harmonics}


@register
class PolynomialErrorModel(ErrorModel):
    """The paper's ordinary polynomial model (Eq. 27) of ``degree`` = k (angles in rad)."""

    kind = "polynomial"
    saved = {"degree": REQUIRED}

    def __init__(self, robot: Arm, degree: int = 3, *, ridge: float = 0.0) -> None:
        if not (isinstance(degree, (int, np.integer)) and degree >= 0):
            raise InputError(f"degree must be an integer >= 0, got {degree!r}")
        super().__init__(robot, ridge=ridge)
        self.degree = int(degree)

    def design(self, q: ArrayLike) -> NDArray[np.float64]:
        Q = np.atleast_2d(q)
        j = np.arange(1, self.degree + 1)
        return np.hstack([np.ones((len(Q), 1)), (Q[:, None, :] ** j[None, :, None]).reshape(len(Q), -1)])

    def term_names(self) -> list[str]:
        return ["Q"] + [f"A_{j},{i} th{i}^{j}" for j in range(1, self.degree + 1) for i in range(1, 7)]

    def _params(self) -> dict[str, Any]:
        return {"degree": self.degree}


def load_model(path: str | Path) -> ErrorModel:
    """Load a model written by :meth:`ErrorModel.save` (with its reference robot).

    Raises:
        InputError: unreadable file, not a kr16kin error model, or inconsistent coefficients.
    """
    p = Path(path)
    try:
        d = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"{p}: cannot read an error model ({exc})") from None
    if not isinstance(d, dict) or d.get("format") != "kr16kin.accuracy.errormodel/1" or d.get("kind") not in _KINDS:
        raise InputError(f"{p}: not a kr16kin error model (format kr16kin.accuracy.errormodel/1, kind in {sorted(_KINDS)})")
    rd = d["robot"]
    robot = user_class()(rd["urdf"], base=rd["base"], tip=rd["tip"], tool=np.array(rd["tool"]))
    kind = d["kind"]
    try:
        m = _KINDS[kind].from_saved(robot, d)
    except KeyError as exc:
        raise InputError(f"{p}: {kind} model lacks its parameter {exc}") from None
    if kind == "none":
        return m
    try:
        c = m._load_coefficients(d["coefficients"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{p}: malformed coefficients ({exc})") from None
    if len(c) != m.n_terms:
        raise InputError(f"{p}: {kind} model has {len(c)} coefficients, expected {m.n_terms}")
    m.coefficients = c
    m.underdetermined = bool(d.get("underdetermined", False))
    return m


@dataclass(frozen=True)
class CVResult:
    """Cross-validation of a model order: ``scores[order]`` = held-out RMS [m] over the folds."""

    best: int
    scores: dict[int, float]
    model: ErrorModel


def cross_validate(robot: Arm, q: ArrayLike, measured: ArrayLike, *, kind: str = "fourier",
                   orders: Sequence[int] = (1, 2, 3, 4, 5), folds: int = 5, ridge: float = 0.0,
                   seed: int = 0) -> CVResult:
    """Choose r (Fourier, joint Fourier) or k (polynomial) by ``folds``-fold cross-validation, then refit on all data.

    Orders whose model has more coefficients than a training fold has measurements are skipped.

    Raises:
        InputError: unknown ``kind``, ``folds < 2``, or no order that can be fitted.
    """
    if kind not in ("fourier", "polynomial", "joint_fourier"):
        raise InputError(f"kind must be 'fourier', 'polynomial' or 'joint_fourier', got {kind!r}")
    if folds < 2:
        raise InputError(f"folds must be >= 2, got {folds}")
    Q, P = check_campaign(q, measured)
    cls = _KINDS[kind]
    fold = np.random.default_rng(seed).permutation(len(Q)) % folds
    scores: dict[int, float] = {}
    for r in orders:
        sq, ok = 0.0, True
        for f in range(folds):
            tr, te = fold != f, fold == f
            try:
                m = cls(robot, r, ridge=ridge).fit(Q[tr], P[tr])
            except InputError:
                ok = False
                break
            sq += float(np.sum((P[te] - m.predict_positions(Q[te])) ** 2))
        if ok:
            scores[int(r)] = float(np.sqrt(sq / len(Q)))
    if not scores:
        raise InputError(f"no {kind} order in {list(orders)} can be fitted on {len(Q)} measurements")
    best = min(scores, key=scores.get)
    return CVResult(best, scores, cls(robot, best, ridge=ridge).fit(Q, P))
