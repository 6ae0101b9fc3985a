"""Compiled (numba) kernel of :class:`kr16kin.broadphase.SpherePrefilter`.

One configuration at a time in scalar code: the joint frames from the Rodrigues tables
``W`` (as :mod:`kr16kin.fk_kernel`, in Pinocchio's world frame), the world centres of every
outer and inner sphere, then the checked pairs in order, leaving at the first certain
contact. Compiled on first use and cached on disk; imported lazily.
"""

from __future__ import annotations

import math

import numpy as np
from .jit import njit

__all__ = ["classify"]

HIT, FREE, UNSURE = 1, 0, 2


@njit(cache=True, error_model="numpy", inline="always")
def _sdf(kind, D, T, m, x, y, z):  # pragma: no cover - compiled
    """Signed distance of world point (x, y, z) to obstacle ``m`` of ``kind`` (0 box, 1 cylinder, 2 sphere)."""
    lx = T[m, 0, 0] * x + T[m, 0, 1] * y + T[m, 0, 2] * z + T[m, 0, 3]
    ly = T[m, 1, 0] * x + T[m, 1, 1] * y + T[m, 1, 2] * z + T[m, 1, 3]
    lz = T[m, 2, 0] * x + T[m, 2, 1] * y + T[m, 2, 2] * z + T[m, 2, 3]
    if kind == 0:
        dx, dy, dz = abs(lx) - D[m, 0], abs(ly) - D[m, 1], abs(lz) - D[m, 2]
        ox, oy, oz = max(dx, 0.0), max(dy, 0.0), max(dz, 0.0)
        return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(dx, max(dy, dz)), 0.0)
    if kind == 1:
        dr, dz = math.sqrt(lx * lx + ly * ly) - D[m, 0], abs(lz) - D[m, 1]
        orr, oz = max(dr, 0.0), max(dz, 0.0)
        return math.sqrt(orr * orr + oz * oz) + min(max(dr, dz), 0.0)
    return math.sqrt(lx * lx + ly * ly + lz * lz) - D[m, 0]


@njit(cache=True, error_model="numpy")
def _frames(W, q, R, p, Ri):  # pragma: no cover - compiled
    """World rotation ``R[j]`` and origin ``p[j]`` of the universe (j = 0) and every joint."""
    dof = q.shape[0]
    for r in range(3):
        for j in range(3):
            R[0, r, j] = 1.0 if r == j else 0.0
        p[0, r] = 0.0
    for i in range(dof):
        s, co = math.sin(q[i]), math.cos(q[i])
        for r in range(3):
            for j in range(3):
                Ri[r, j] = W[i, r, j] + s * W[i, r, 3 + j] + co * W[i, r, 6 + j]
        for r in range(3):
            r0, r1, r2 = R[i, r, 0], R[i, r, 1], R[i, r, 2]
            p[i + 1, r] = p[i, r] + r0 * W[i, 0, 9] + r1 * W[i, 1, 9] + r2 * W[i, 2, 9]
            for j in range(3):
                R[i + 1, r, j] = r0 * Ri[0, j] + r1 * Ri[1, j] + r2 * Ri[2, j]


@njit(cache=True, error_model="numpy")
def _place(joint, off, c, out, R, p, g):  # pragma: no cover - compiled
    """World centres ``out[off[g]:off[g + 1]]`` of object ``g``'s spheres ``c`` (joint frame)."""
    jj = joint[g]
    for k in range(off[g], off[g + 1]):
        for r in range(3):
            out[k, r] = p[jj, r] + R[jj, r, 0] * c[k, 0] + R[jj, r, 1] * c[k, 1] + R[jj, r, 2] * c[k, 2]


@njit(cache=True, error_model="numpy")
def classify(Q, W, joint, ok, out_off, out_c, out_r, in_off, in_c, in_r, obs_kind, obs_dims, obs_T, pairs,
             lo, hi, codes):  # pragma: no cover - compiled
    """``codes[n]``: 1 certainly colliding, 0 certainly free, 2 undecided (see kr16kin.broadphase)."""
    n_geo = joint.shape[0]
    dof = Q.shape[1]
    R = np.empty((dof + 1, 3, 3))
    p = np.empty((dof + 1, 3))
    Ri = np.empty((3, 3))
    wo = np.empty((out_c.shape[0], 3))
    wi = np.empty((in_c.shape[0], 3))
    placed = np.zeros(n_geo, dtype=np.bool_)  # inner centres of object g computed for this configuration
    for n in range(Q.shape[0]):
        _frames(W, Q[n], R, p, Ri)
        for g in range(n_geo):
            _place(joint, out_off, out_c, wo, R, p, g)
            placed[g] = False
        code = FREE
        for k in range(pairs.shape[0]):
            a, b = pairs[k, 0], pairs[k, 1]
            if not ok[a]:
                code = UNSURE
                continue
            d_out, d_in = 1e300, 1e300
            if b >= n_geo:
                m = b - n_geo
                kind = obs_kind[m]
                if kind < 0:
                    code = UNSURE
                    continue
                for i in range(out_off[a], out_off[a + 1]):
                    d_out = min(d_out, _sdf(kind, obs_dims, obs_T, m, wo[i, 0], wo[i, 1], wo[i, 2]) - out_r[i])
                if d_out > hi:
                    continue  # separated: the inner spheres, inside the outer ones, cannot reach
                if not placed[a]:
                    _place(joint, in_off, in_c, wi, R, p, a)
                    placed[a] = True
                for i in range(in_off[a], in_off[a + 1]):
                    d_in = min(d_in, _sdf(kind, obs_dims, obs_T, m, wi[i, 0], wi[i, 1], wi[i, 2]) - in_r[i])
            else:
                if not ok[b]:
                    code = UNSURE
                    continue
                for i in range(out_off[a], out_off[a + 1]):
                    for j in range(out_off[b], out_off[b + 1]):
                        dx, dy, dz = wo[i, 0] - wo[j, 0], wo[i, 1] - wo[j, 1], wo[i, 2] - wo[j, 2]
                        d_out = min(d_out, math.sqrt(dx * dx + dy * dy + dz * dz) - out_r[i] - out_r[j])
                if d_out > hi:
                    continue
                for g in (a, b):
                    if not placed[g]:
                        _place(joint, in_off, in_c, wi, R, p, g)
                        placed[g] = True
                for i in range(in_off[a], in_off[a + 1]):
                    for j in range(in_off[b], in_off[b + 1]):
                        dx, dy, dz = wi[i, 0] - wi[j, 0], wi[i, 1] - wi[j, 1], wi[i, 2] - wi[j, 2]
                        d_in = min(d_in, math.sqrt(dx * dx + dy * dy + dz * dz) - in_r[i] - in_r[j])
            if d_in < lo:
                code = HIT
                break
            code = UNSURE
        codes[n] = code
    return codes
