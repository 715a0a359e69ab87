"""Receptive-field life cycle: creation (from a template or the initial metric), deletion."""

from __future__ import annotations

import math

from .._layout import (
    F_BETA0,
    F_LAST,
    F_NREG,
    P_INIT_LAMBDA,
    P_INIT_S2,
    P_LOOKUP,
    P_P0_REC,
    P_TMPL_NREG,
    S_N_PRUNED,
    S_NUM_RFS,
    S_PREV_WIN,
)
from ._config import _JIT, OK, as_layout, jit
from .local_models import lm_init
from .neighbours import _nb_forget


@jit(**_JIT)
def new_rf(F, G, S, lay, prm, j, k, centre, beta0, M, D, alpha, R):
    """The one receptive-field constructor: RF k of output j, a fresh row.

    centre (n), the value beta0 of the local model at it, the distance metric M, D = MᵀM
    and its learning rates alpha (n·n each, row-major), R PLS projections (ignored by the
    RLS local model). Everything else starts as for a new RF of the update rule (§4
    after the loop): b = log(alpha + 1e-10) on the upper triangle (C library), unit
    projections, SSs2 = init_S2, sum_w = n_data = 1e-10, lambda = init_lambda, the RLS
    matrices p0·I, the recurrent P_rec = p0_rec·I, not evaluated at the previous step.
    Used by the update (_init_rf) and by seeding from rules (rlwpr.fuzzy.from_rules),
    which then writes the rules' statistics over the learned fields.
    """
    L = as_layout(lay)
    n = L.n
    m = L.m
    row = F[j, k]
    g = G[j, k]
    for a in range(row.shape[0]):
        row[a] = 0.0
    for a in range(g.shape[0]):
        g[a] = 0.0
    for a in range(n):
        g[a] = centre[a]
    for a in range(n * n):
        row[L.M + a] = M[a]
        row[L.D + a] = D[a]
        row[L.alpha + a] = alpha[a]
    row[F_BETA0] = beta0
    for a in range(n):  # b = log(alpha + 1e-10) on the upper triangle (C library)
        for b in range(a, n):
            row[L.b + a * n + b] = math.log(row[L.alpha + a * n + b] + 1e-10)
    for a in range(n):
        g[L.g_diag + a] = row[L.D + a * n + a]
    nproj = lm_init(row, L, prm, n, R, beta0)
    for i in range(nproj):
        row[L.ss_s2 + i] = prm[P_INIT_S2]
        row[L.sum_w + i] = 1e-10
        row[L.n_data + i] = 1e-10
        row[L.lam + i] = prm[P_INIT_LAMBDA]
    if m > 0:
        p0r = prm[P_P0_REC]
        for a in range(m):
            row[L.P_rec + a * m + a] = p0r
    row[F_LAST] = -10.0
    S[j, S_NUM_RFS] += 1.0
    return OK


@jit(**_JIT)
def _init_rf(F, G, S, lay, prm, j, k, x, y, tmpl):
    """Create RF k of output j at x (§4 after the loop): with the metric of the template
    RF tmpl >= 0 (and its beta0; its number of projections with template_projections),
    else (tmpl = -1) with the initial metric of the parameters and beta0 = y."""
    L = as_layout(lay)
    nn = L.n * L.n
    if tmpl >= 0:
        src = F[j, tmpl]
        # the template's number of projections (C library; template_projections)
        R = int(src[F_NREG]) if prm[P_TMPL_NREG] != 0.0 else (2 if L.n > 1 else 1)
        new_rf(F, G, S, lay, prm, j, k, x, src[F_BETA0], src[L.M:L.M + nn], src[L.D:L.D + nn],
               src[L.alpha:L.alpha + nn], R)
    else:
        new_rf(F, G, S, lay, prm, j, k, x, y, prm[L.init_m:L.init_m + nn],
               prm[L.init_d:L.init_d + nn], prm[L.init_alpha:L.init_alpha + nn],
               2 if L.n > 1 else 1)


@jit(**_JIT)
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
    if k != last:  # element loops: a slice copy would need a temporary (NRT)
        for i in range(F.shape[2]):
            F[j, k, i] = F[j, last, i]
        for i in range(G.shape[2]):
            G[j, k, i] = G[j, last, i]
    S[j, S_NUM_RFS] -= 1.0
    S[j, S_N_PRUNED] += 1.0


@jit(**_JIT)
def _trace_d(row, lay, n):
    L = as_layout(lay)
    od = L.D
    acc = 0.0
    for a in range(n):
        acc += row[od + a * n + a]
    return acc
