"""Compiled (numba) general 6R IK: the elimination's candidates and their Newton refinement, end to end.

:func:`candidates` is the compiled form of :func:`kr16kin.ik.general.elimination.candidates`
(:mod:`.elimination_kernel` says how); :func:`refine` polishes candidate joint vectors with the
one Newton refiner (:func:`kr16kin.ik.refine.newton`, guarded: step halving, spurious roots
given up early) on the robot's own chain (:mod:`kr16kin.chain.kernel`), and returns the
smallest singular value of ``J`` at the result (the singularity flag of the results);
:func:`solutions` does both and merges the duplicates; :func:`windings` makes the result arrays
(in-limit windings, flags, Turn bits) and :func:`pose` is the two in one call (the common single-pose
solve); :func:`single` is the whole single-pose solve of the common case in one compiled call (the reach
bound first, one packed output array). The small dense linear algebra is :mod:`kr16kin.ik.general.linalg`, the eigenproblem :mod:`kr16kin.ik.general.eigen`.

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

__all__ = ["GENERAL", "general_constants", "distinct", "refine", "candidates", "solutions", "windings", "pose", "single",
           "single_bounds", "MAX_CANDIDATES", "SINGLE_HEAD", "DONE", "BEYOND", "IN_PYTHON"]

_G = GENERAL.at
#: Header length of :func:`single`'s output and its codes: solved, beyond the reach bound, the rest in Python.
SINGLE_HEAD = 8
DONE, BEYOND, IN_PYTHON = 0, 1, 2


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
    ``(n_candidates, status, n_converged, k, explained)``. The first candidate of every root is refined
    first; when then every root group has as many distinct solutions as roots (:func:`_group_counts`),
    every solution is found and the second candidates of roots that take two are not refined (nor
    counted in ``n_converged``). ``explained``: every group complete, or no two candidates converged to
    one solution, or every root group such candidates came from complete (:func:`_duplicates_complete`).
    With a status other than OK nothing else was done (the caller falls back to the eigenvector route).
    """
    cand = np.empty((MAX_CANDIDATES, 6))
    cgroup = np.empty((MAX_CANDIDATES, 2), np.int64)
    groups = np.empty((16, 3))
    n_c, status, n_groups = candidates(c, args, T, cand, cgroup, groups)
    if status != OK:
        return n_c, status, 0, 0, False
    # the first candidate of every root first, then the second ones of roots that take two
    cp = np.empty((n_c, 6))
    cg = np.empty(n_c, np.int64)
    n1 = n_first = 0
    for second in range(2):
        for i in range(n_c):
            if cgroup[i, 1] == second:
                for j in range(6):
                    cp[n1, j] = cand[i, j]
                cg[n1] = cgroup[i, 0]
                n1 += 1
        if second == 0:
            n_first = n1
    out = np.empty((n_c, 6))
    res = np.empty((n_c, 2))
    smin = np.empty(n_c)
    out_c = np.empty((n_c, 6))
    res_c = np.empty((n_c, 2))
    smin_c = np.empty(n_c)
    g_c = np.empty(n_c, np.int64)
    keep = np.empty(n_c, np.int64)
    count = np.empty(n_groups, np.int64)
    form = args[3]
    joint_e, phi_e = int(form[5 + int(form[1])]), form[4]
    _refine_polished(c, T, cp, 0, n_first, out, res, smin)
    m, k = _distinct_converged(c, out, res, smin, cg, n_first, out_c, res_c, smin_c, g_c, keep)
    # every group with as many solutions as roots: every solution is found (each one's eigen-joint
    # angle is a root), the second candidates are not refined
    complete = _group_counts(c, out_c, keep, k, groups, n_groups, joint_e, phi_e, count)
    if not complete and n_first < n_c:
        _refine_polished(c, T, cp, n_first, n_c, out, res, smin)
        m, k = _distinct_converged(c, out, res, smin, cg, n_c, out_c, res_c, smin_c, g_c, keep)
        complete = _group_counts(c, out_c, keep, k, groups, n_groups, joint_e, phi_e, count)
    explained = m == k or complete or _duplicates_complete(c, out_c, m, keep, k, g_c, groups, count)
    out, res, smin = out_c, res_c, smin_c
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
    return n_c, OK, m, k, explained


@njit(cache=True, error_model="numpy")
def _refine_polished(c, T, Q, a, b, out, res, smin):
    """:func:`refine` of the rows ``a:b`` of ``Q`` into the same rows of ``out``, ``res``, ``smin``; a row within
    the solution tolerances but not polished to ``TOL.refine`` (the step limit) once more from there."""
    refine(c, T, Q[a:b], out[a:b], res[a:b], smin[a:b])
    pos_tol, ori_tol, tol = c[_G.tol_position], c[_G.tol_orientation], c[_G.tol_refine]
    for i in range(a, b):
        if res[i, 0] <= pos_tol and res[i, 1] <= ori_tol and (res[i, 0] > tol or res[i, 1] > tol):
            refine(c, T, out[i:i + 1], out[i:i + 1], res[i:i + 1], smin[i:i + 1])


@njit(cache=True, error_model="numpy")
def _distinct_converged(c, out, res, smin, cg, n, out_c, res_c, smin_c, g_c, keep):
    """The rows of ``out[:n]`` within ``TOL.position``/``TOL.orientation``, wrapped to (-pi, pi], into
    ``out_c[:m]`` (with ``res_c``, ``smin_c`` and their root groups ``g_c``), and their distinct ones
    (:func:`distinct`, most accurate first) into ``keep[:k]``; returns ``(m, k)``."""
    two_pi = 2.0 * math.pi
    pos_tol, ori_tol = c[_G.tol_position], c[_G.tol_orientation]
    m = 0
    for i in range(n):
        if res[i, 0] <= pos_tol and res[i, 1] <= ori_tol:
            for j in range(6):
                out_c[m, j] = math.pi - ((math.pi - out[i, j]) % two_pi)
            res_c[m, 0], res_c[m, 1], smin_c[m], g_c[m] = res[i, 0], res[i, 1], smin[i], cg[i]
            m += 1
    order = np.argsort(res_c[:m, 0] + res_c[:m, 1], kind="mergesort")
    return m, distinct(out_c[:m], order, c[_G.tol_duplicate], keep)


@njit(cache=True, error_model="numpy")
def _group_counts(c, Q, keep, k, groups, n_groups, joint_e, phi_e, count):
    """``count[g]``: the distinct solutions ``Q[keep[:k]]`` whose eigen-joint angle less ``phi_e`` lies
    within half ``TOL.general_cluster`` of root group ``g``'s span (:func:`.elimination_kernel.candidates`);
    returns whether every group has as many as it has roots. Each solution's angle is a root of the
    elimination's polynomial, so such a group holds no solution that was not found."""
    two_pi = 2.0 * math.pi
    margin = 0.5 * c[_G.tol_general_cluster]
    for g in range(n_groups):
        count[g] = 0
    for b in range(k):
        t = Q[keep[b], joint_e] - phi_e
        for g in range(n_groups):
            lo, span = groups[g, 0], groups[g, 1] - groups[g, 0]
            x = (t - lo) % two_pi
            d = 0.0 if x <= span else min(x - span, two_pi - x)
            if d <= margin:
                count[g] += 1
                break
    for g in range(n_groups):
        if count[g] < groups[g, 2]:
            return False
    return True


@njit(cache=True, error_model="numpy")
def _duplicates_complete(c, Q, m, keep, k, g_c, groups, count):
    """Whether the duplicates among the ``m`` converged candidates ``Q[:m]`` (``k`` distinct: the rows
    ``keep[:k]``; ``g_c``: their root groups) are explained: every root group with a candidate that
    converged to a solution another candidate reached has as many distinct solutions as roots
    (``count``, :func:`_group_counts`). A group with fewer (a complex pair near the real axis, a
    formulation degenerating at this pose) is not explained, and the caller runs the next formulation."""
    two_pi = 2.0 * math.pi
    dup_tol = c[_G.tol_duplicate]
    rep = np.empty(m, np.int64)
    hits = np.zeros(k, np.int64)
    for r in range(m):  # the kept solution each converged candidate reached (distinct's test)
        rep[r] = -1
        for b in range(k):
            j = keep[b]
            near = True
            for jj in range(6):
                d = abs(Q[r, jj] - Q[j, jj]) % two_pi
                if min(d, two_pi - d) >= dup_tol:
                    near = False
                    break
            if near:
                rep[r] = b
                hits[b] += 1
                break
        if rep[r] < 0:
            return False
    for r in range(m):
        if hits[rep[r]] > 1 and count[g_c[r]] < groups[g_c[r], 2]:
            return False
    return True


@njit(cache=True, error_model="numpy")
def windings(Q, res, smin, lo, hi, limits, tol, flag_lo, flag_hi, singular_tol, Qw, src, pos, ori, inside, singular,
             turn):
    """The result arrays of the distinct solutions ``Q`` (K, 6) in (-pi, pi] with their residuals
    ``res`` (K, 2) and smallest singular values ``smin`` (K,), as
    :func:`kr16kin.ik.general.branches.windings` and ``solve`` make them, when each joint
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
    (the single-pose solve of the common case). Returns ``(n_candidates, status, n_converged, k, explained,
    kw, clipped)``: ``kw`` rows in ``Qw`` and the other result arrays (-1: not done, see :func:`windings`;
    also when ``status`` is not OK)."""
    n_c, status, m, k, explained = solutions(c, args, T, Qd, Rd, Sd)
    if status != OK:
        return n_c, status, m, k, False, -1, False
    kw, clipped = windings(Qd[:k], Rd[:k], Sd[:k], lo, hi, limits, tol, flag_lo, flag_hi, singular_tol, Qw, src, pos,
                           ori, inside, singular, turn)
    return n_c, status, m, k, explained, kw, clipped


def single_bounds(shell, lo, hi, lo_flag, hi_flag):
    """The ``bounds`` vector of :func:`single` (32,): the reach bound of ``shell`` (:class:`kr16kin.ik.shell.Shell`:
    origin, TCP reach, wrist offset, wrist reach) and the limits ``lo``, ``hi`` with their flag bounds."""
    return np.concatenate([shell.origin, [shell.tcp_reach], shell.wrist_tcp, [shell.wrist_reach], lo, hi, lo_flag,
                           hi_flag]).astype(np.float64)


@njit(cache=True, error_model="numpy")
def single(c, args, bounds, T, limits):
    """The single-pose solve of the common case in one call: the reach bound
    (:meth:`kr16kin.ik.shell.Shell.beyond`, from ``bounds`` of :func:`single_bounds`), then :func:`pose`.

    Returns one array ``f`` (each returned array costs a call about half a microsecond)::

        f = [code, n_candidates, status, n_converged, k, kw, clipped, explained, Q (k*6), res (k*2), smin (k),
             Qw (kw*6), pos (kw), ori (kw), src (kw), turn (kw), flags (ceil(kw / 4))]

    ``code``: DONE (the result arrays are final), BEYOND (the target is beyond the reach bound; nothing
    else written), IN_PYTHON (a status other than OK, two candidates converged to one solution and not
    ``explained`` (:func:`solutions`), or a joint with several windings: ``Q``, ``res``, ``smin`` of the formulation's ``k`` solutions only, the
    caller goes on). ``src`` and ``turn`` are int64 (``f.view(np.int64)``), ``flags`` ``2 kw`` bools from
    byte ``8 (SINGLE_HEAD + 9 k + 10 kw)`` (``f.view(np.bool_)``): within_limits (kw), singular (kw).
    """
    x, y, z = T[0, 3] - bounds[0], T[1, 3] - bounds[1], T[2, 3] - bounds[2]
    beyond = math.sqrt(x * x + y * y + z * z) - bounds[3] > 0.0
    if not beyond:
        x += T[0, 0] * bounds[4] + T[0, 1] * bounds[5] + T[0, 2] * bounds[6]
        y += T[1, 0] * bounds[4] + T[1, 1] * bounds[5] + T[1, 2] * bounds[6]
        z += T[2, 0] * bounds[4] + T[2, 1] * bounds[5] + T[2, 2] * bounds[6]
        beyond = math.sqrt(x * x + y * y + z * z) - bounds[7] > 0.0
    h = SINGLE_HEAD
    if beyond:
        f = np.zeros(h)
        f[0] = BEYOND
        return f
    n = MAX_CANDIDATES
    w = np.empty(n * 23)
    wi = np.empty(2 * n, np.int64)
    wb = np.empty(2 * n, np.bool_)
    Q, R, S = w[0:6 * n].reshape(n, 6), w[6 * n:8 * n].reshape(n, 2), w[8 * n:9 * n]
    Qw, pos, ori = w[9 * n:15 * n].reshape(n, 6), w[15 * n:16 * n], w[16 * n:17 * n]
    src, turn, inside, sing = wi[0:n], wi[n:2 * n], wb[0:n], wb[n:2 * n]
    lo, hi, lo_flag, hi_flag = bounds[8:14], bounds[14:20], bounds[20:26], bounds[26:32]
    n_c, status, m, k, explained, kw, clipped = pose(c, args, T, lo, hi, limits, c[_G.tol_limit], lo_flag, hi_flag,
                                                     c[_G.tol_singular], Q, R, S, Qw, src, pos, ori, inside, sing, turn)
    code = DONE
    if status != OK or kw < 0 or not (m < 2 or explained):
        code, kw = IN_PYTHON, 0
    f = np.empty(h + 9 * k + 10 * kw + (kw + 3) // 4)
    f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7] = code, n_c, status, m, k, kw, clipped, explained
    o = h
    for i in range(k):
        for j in range(6):
            f[o + 6 * i + j] = Q[i, j]
        f[o + 6 * k + 2 * i], f[o + 6 * k + 2 * i + 1] = R[i, 0], R[i, 1]
        f[o + 8 * k + i] = S[i]
    o += 9 * k
    fi = f.view(np.int64)
    for i in range(kw):
        for j in range(6):
            f[o + 6 * i + j] = Qw[i, j]
        f[o + 6 * kw + i], f[o + 7 * kw + i] = pos[i], ori[i]
        fi[o + 8 * kw + i], fi[o + 9 * kw + i] = src[i], turn[i]
    b = f.view(np.bool_)
    ob = 8 * (o + 10 * kw)
    for i in range((kw + 3) // 4):
        f[o + 10 * kw + i] = 0.0
    for i in range(kw):
        b[ob + i], b[ob + kw + i] = inside[i], sing[i]
    return f
