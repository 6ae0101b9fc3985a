"""Compiled (numba) general 6R IK: the elimination's candidates and their Newton refinement, end to end.

:func:`candidates` is the compiled form of :func:`kr16kin.ik.general.elimination.candidates`
(:mod:`.elimination_kernel` says how); :func:`refine` polishes candidate joint vectors with the
one Newton refiner (:func:`kr16kin.ik.refine.newton`, guarded: step halving, spurious roots
given up early) on the robot's own chain (:mod:`kr16kin.chain.kernel`), and returns the
smallest singular value of ``J`` at the result (the singularity flag of the results);
:func:`solutions` does both and merges the duplicates; :func:`windings` makes the result arrays
(in-limit windings, flags, Turn bits) and :func:`pose` is the two in one call (the common single-pose
solve). The small dense linear algebra is :mod:`kr16kin.ik.general.linalg`, the eigenproblem :mod:`kr16kin.ik.general.eigen`.

Constants: the robot's chain and the tolerances in one float vector of layout :data:`GENERAL`
(:func:`general_constants`); a formulation's constant arrays as one tuple
(:meth:`kr16kin.ik.general.elimination.Formulation.compiled_args`).
Compiled on first use and cached on disk (``cache=True``, :mod:`kr16kin.jit`).
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from ..refine import newton
from .elimination_kernel import GENERAL, MAX_CANDIDATES, OK, candidates, general_constants
from .linalg import distinct, smallest_singular_value

__all__ = ["GENERAL", "general_constants", "distinct", "refine", "candidates", "solutions", "windings", "pose", "MAX_CANDIDATES"]

_G = GENERAL.at


@njit(cache=True, error_model="numpy")
def refine(c, target, Q, out, res, smin):
    """Newton-refine every row of ``Q`` (K, 6) towards the TCP ``target`` (4x4) into ``out`` (K, 6)
    (:func:`kr16kin.ik.refine.newton`, guarded, on the chain and tolerances of ``c``, :data:`GENERAL`);
    ``res`` (K, 2): position [m] and orientation [rad] residuals; ``smin`` (K,): smallest singular
    value of the Jacobian at the result (0 where the residuals exceed the solution tolerances)."""
    W = c[_G.W].reshape(6, 3, 10)
    axes = c[_G.axes].reshape(6, 3)
    Tb = c[_G.Tb].reshape(4, 4)
    F = c[_G.F].reshape(4, 4)
    tol, n_iter = c[_G.tol_refine], int(c[_G.tol_refine_iterations])
    pos_tol, ori_tol = c[_G.tol_position], c[_G.tol_orientation]
    T = np.empty((4, 4))
    J = np.empty((6, 6))
    r3 = np.empty(3)
    A = np.empty((6, 7))
    A2 = np.empty((6, 6))
    g = np.empty(6)
    dq = np.empty(6)
    for n in range(Q.shape[0]):
        q = out[n]
        for j in range(6):
            q[j] = Q[n, j]
        newton(W, axes, Tb, F, target, q, tol, n_iter, True, T, J, r3)
        res[n, 0] = r3[0]
        res[n, 1] = r3[1]
        smin[n] = smallest_singular_value(J, A, A2, g, dq) if r3[0] <= pos_tol and r3[1] <= ori_tol else 0.0


@njit(cache=True, error_model="numpy")
def solutions(c, args, T, Qd, Rd, Sd):
    """One formulation's solutions of the TCP target ``T``, compiled end to end: the candidates of
    :func:`candidates` (formulation ``args``), each refined by :func:`refine` on the chain of ``c``
    (:data:`GENERAL`), those within ``TOL.position``/``TOL.orientation`` kept and wrapped to
    (-pi, pi], duplicates merged as :func:`distinct` does (``TOL.duplicate``; most accurate first:
    by the sum of the residuals, stable) and the survivors sorted by their angles (lexicographic,
    as ``numpy.lexsort`` on the columns).

    The ``k`` distinct solutions go to ``Qd[:k]`` (MAX_CANDIDATES, 6), their residuals to ``Rd[:k]``
    (MAX_CANDIDATES, 2), the Jacobian's smallest singular value to ``Sd[:k]``. Returns
    ``(n_candidates, status, n_converged, k)``; with a status other than OK nothing else was done
    (the caller falls back to the eigenvector route).
    """
    cand = np.empty((MAX_CANDIDATES, 6))
    n_c, status = candidates(c, args, T, cand)
    if status != OK:
        return n_c, status, 0, 0
    out = np.empty((MAX_CANDIDATES, 6))
    res = np.empty((MAX_CANDIDATES, 2))
    smin = np.empty(MAX_CANDIDATES)
    refine(c, T, cand[:n_c], out, res, smin)
    pos_tol, ori_tol, dup_tol = c[_G.tol_position], c[_G.tol_orientation], c[_G.tol_duplicate]
    tol = c[_G.tol_refine]
    for i in range(n_c):  # within the solution tolerances, not polished (the step limit): once more from there
        if res[i, 0] <= pos_tol and res[i, 1] <= ori_tol and (res[i, 0] > tol or res[i, 1] > tol):
            refine(c, T, out[i:i + 1], out[i:i + 1], res[i:i + 1], smin[i:i + 1])
    two_pi = 2.0 * math.pi
    m = 0
    for i in range(n_c):
        if res[i, 0] <= pos_tol and res[i, 1] <= ori_tol:
            for j in range(6):
                out[m, j] = math.pi - ((math.pi - out[i, j]) % two_pi)
            res[m, 0], res[m, 1], smin[m] = res[i, 0], res[i, 1], smin[i]
            m += 1
    order = np.argsort(res[:m, 0] + res[:m, 1], kind="mergesort")
    keep = np.empty(m, np.int64)
    k = distinct(out[:m], order, dup_tol, keep)
    for a in range(1, k):  # insertion sort of the kept rows, lexicographic
        x = keep[a]
        b = a - 1
        while b >= 0:
            y = keep[b]
            j = 0
            while j < 5 and out[y, j] == out[x, j]:
                j += 1
            if out[y, j] <= out[x, j]:
                break
            keep[b + 1] = y
            b -= 1
        keep[b + 1] = x
    for a in range(k):
        i = keep[a]
        for j in range(6):
            Qd[a, j] = out[i, j]
        Rd[a, 0], Rd[a, 1], Sd[a] = res[i, 0], res[i, 1], smin[i]
    return n_c, OK, m, k


@njit(cache=True, error_model="numpy")
def windings(Q, res, smin, lo, hi, limits, tol, flag_lo, flag_hi, singular_tol, Qw, src, pos, ori, inside, singular,
             turn):
    """The result arrays of the distinct solutions ``Q`` (K, 6) in (-pi, pi] with their residuals
    ``res`` (K, 2) and smallest singular values ``smin`` (K,), as
    :meth:`kr16kin.ik.general.solver.GeneralSolver._windings` and ``solve`` make them, when each joint
    has at most one in-limit winding (the common case; the caller expands the others).

    With ``limits`` each row goes to its in-limit representative ``lo + ((q - lo + tol) mod 2 pi) - tol``,
    clipped onto ``[lo, hi]``; a row with a joint that has none is dropped. Into ``Qw[:k]``: the rows;
    ``src[:k]`` the row of ``Q`` each came from; ``pos``, ``ori``: its residuals; ``inside``: within
    ``[flag_lo, flag_hi]``; ``singular``: ``smin < singular_tol``; ``turn``: bit i set when joint i < 0.

    Returns ``(k, clipped)``: ``k = -1`` when some joint has two in-limit windings or more (nothing
    written), ``clipped`` when a value was moved onto a limit.
    """
    two_pi = 2.0 * math.pi
    n = Q.shape[0]
    if limits:
        for i in range(n):
            for j in range(6):
                first = lo[j] + ((Q[i, j] - lo[j] + tol) % two_pi) - tol
                if first <= hi[j] + tol and 1.0 + math.floor((hi[j] + tol - first) / two_pi) > 1.0:
                    return -1, False
    k = 0
    clipped = False
    for i in range(n):
        keep = True
        moved = False
        for j in range(6):
            x = Q[i, j]
            if limits:
                first = lo[j] + ((x - lo[j] + tol) % two_pi) - tol
                if first > hi[j] + tol:
                    keep = False
                    break
                x = min(max(first, lo[j]), hi[j])
                if x != first:
                    moved = True
            Qw[k, j] = x
        if not keep:
            continue
        clipped = clipped or moved
        src[k] = i
        pos[k], ori[k] = res[i, 0], res[i, 1]
        singular[k] = smin[i] < singular_tol
        t = 0
        ok = True
        for j in range(6):
            x = Qw[k, j]
            if x < 0.0:
                t += 1 << j
            if not (x >= flag_lo[j] and x <= flag_hi[j]):
                ok = False
        turn[k] = t
        inside[k] = ok
        k += 1
    return k, clipped


@njit(cache=True, error_model="numpy")
def pose(c, args, T, lo, hi, limits, tol, flag_lo, flag_hi, singular_tol, Qd, Rd, Sd, Qw, src, pos, ori, inside, singular,
         turn):
    """:func:`solutions` of formulation ``args``, then :func:`windings` of its ``k`` solutions, in one call
    (the single-pose solve of the common case). Returns ``(n_candidates, status, n_converged, k, kw,
    clipped)``: ``kw`` rows in ``Qw`` and the other result arrays (-1: not done, see :func:`windings`;
    also when ``status`` is not OK)."""
    n_c, status, m, k = solutions(c, args, T, Qd, Rd, Sd)
    if status != OK:
        return n_c, status, m, k, -1, False
    kw, clipped = windings(Qd[:k], Rd[:k], Sd[:k], lo, hi, limits, tol, flag_lo, flag_hi, singular_tol, Qw, src, pos,
                           ori, inside, singular, turn)
    return n_c, status, m, k, kw, clipped
