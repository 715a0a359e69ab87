"""Receptive-field life cycle: creation (from a template or the initial metric), deletion."""

from __future__ import annotations

import math

from numba import njit

from .._layout import (
    F_BETA0,
    F_LAST,
    F_NREG,
    L_ALPHA,
    L_B,
    L_BF,
    L_DD,
    L_LAMBDA,
    L_LM,
    L_M,
    L_MM,
    L_N,
    L_N_DATA,
    L_P,
    L_PF,
    L_PREC,
    L_SSS2,
    L_SUM_W,
    L_U,
    LM_PLS,
    P_INIT_LAMBDA,
    P_INIT_S2,
    P_LOOKUP,
    P_P0_REC,
    P_RLS_P0,
    P_TMPL_NREG,
    S_N_PRUNED,
    S_NUM_RFS,
    S_PREV_WIN,
)
from ._config import _JIT
from .neighbours import _nb_forget
from .params import _prm_off_init_d


@njit(**_JIT)
def _init_rf(F, G, S, lay, prm, j, k, x, y, tmpl):
    """Create RF k of output j at x (§4 after the loop; template tmpl >= 0 or -1)."""
    n = lay[L_N]
    m = lay[L_M]
    row = F[j, k]
    g = G[j, k]
    for a in range(row.shape[0]):
        row[a] = 0.0
    for a in range(g.shape[0]):
        g[a] = 0.0
    for a in range(n):
        g[a] = x[a]
    om, od, oal, ob = lay[L_MM], lay[L_DD], lay[L_ALPHA], lay[L_B]
    if tmpl >= 0:
        src = F[j, tmpl]
        for a in range(n * n):
            row[om + a] = src[om + a]
            row[od + a] = src[od + a]
            row[oal + a] = src[oal + a]
        row[F_BETA0] = src[F_BETA0]
    else:
        o = _prm_off_init_d(n)
        for a in range(n * n):
            row[od + a] = prm[o + a]
            row[om + a] = prm[o + n * n + a]
            row[oal + a] = prm[o + 2 * n * n + a]
        row[F_BETA0] = y
    for a in range(n):  # b = log(alpha + 1e-10) on the upper triangle (C library)
        for b in range(a, n):
            row[ob + a * n + b] = math.log(row[oal + a * n + b] + 1e-10)
    for a in range(n):
        g[n + a] = row[od + a * n + a]
    if lay[L_LM] == LM_PLS:
        # the template's number of projections (C library; template_projections),
        # else 2 (1 if n = 1)
        if tmpl >= 0 and prm[P_TMPL_NREG] != 0.0:
            R = int(F[j, tmpl, F_NREG])
        else:
            R = 2 if n > 1 else 1
        row[F_NREG] = R
        ou, op = lay[L_U], lay[L_P]
        for i in range(R):
            row[ou + i * n + i] = 1.0
            row[op + i * n + i] = 1.0
        nproj = n
    else:
        row[F_NREG] = 1.0
        n1 = n + 1
        p0 = prm[P_RLS_P0]
        for a in range(n1):
            row[lay[L_PF] + a * n1 + a] = p0
        row[lay[L_BF] + n] = row[F_BETA0]
        nproj = 1
    for i in range(nproj):
        row[lay[L_SSS2] + i] = prm[P_INIT_S2]
        row[lay[L_SUM_W] + i] = 1e-10
        row[lay[L_N_DATA] + i] = 1e-10
        row[lay[L_LAMBDA] + i] = prm[P_INIT_LAMBDA]
    if m > 0:
        p0r = prm[P_P0_REC]
        for a in range(m):
            row[lay[L_PREC] + a * m + a] = p0r
    row[F_LAST] = -10.0
    S[j, S_NUM_RFS] += 1.0


@njit(**_JIT)
def _delete_rf(F, G, S, lay, prm, j, k):
    """Remove RF k of output j (the last RF takes its slot)."""
    last = int(S[j, S_NUM_RFS]) - 1
    if prm[P_LOOKUP] != 0.0:
        _nb_forget(G, S, lay, j, k, last)
    pw = int(S[j, S_PREV_WIN])
    if pw == k:
        S[j, S_PREV_WIN] = -1.0
    elif pw == last:
        S[j, S_PREV_WIN] = k
    if k != last:
        F[j, k, :] = F[j, last, :]
        G[j, k, :] = G[j, last, :]
    S[j, S_NUM_RFS] -= 1.0
    S[j, S_N_PRUNED] += 1.0


@njit(**_JIT)
def _trace_d(row, lay, n):
    od = lay[L_DD]
    acc = 0.0
    for a in range(n):
        acc += row[od + a * n + a]
    return acc
