"""Local slopes and the network's Jacobian (lwpr.md §7, tsk.md)."""

from __future__ import annotations

import numpy as np

from .._layout import (
    F_GATE,
    F_TRUST,
    P_KERNEL,
    S_STEP,
)
from ._config import _JIT, _JIT_ALLOC, BAD_X, OK, as_layout, jit
from .activation import _active_set
from .local_models import lm_rec_gamma, lm_slope_intercept
from .params import _normalise_x
from .predict import _predict_output
from .recurrence import _rec_input
from .weights import kernel_dw_dq


@jit(**_JIT)
def jacobian(F, G, S, prm, lay, ws, x, cutoff, out):
    """∂ŷ/∂x (n_out × n, user units) of the static part of the network at x.

    ŷ = Σ w_k ŷ_k / Σ w_k, so ∂ŷ/∂x = Σ (w_k b_k + (ŷ_k − ŷ) ∂w_k/∂x) / Σ w_k,
    with b_k the slope of local model k (PLS: collapsed to input space by
    reverse accumulation through the projections, lwpr.md §7).
    """
    L = as_layout(lay)
    n = L.n
    nout = L.n_out
    xn = ws[L.w_xn:L.w_xn + n]
    if not _normalise_x(x, prm, L, xn):
        return BAD_X
    kernel = int(prm[P_KERNEL])
    od = L.D
    oni = L.norm_in
    slope = ws[L.w_v2:L.w_v2 + n]
    dwx = ws[L.w_v3:L.w_v3 + n]
    acc_b = ws[L.w_v4:L.w_v4 + n]
    acc_d = ws[L.w_v5:L.w_v5 + n]
    acc_r = ws[L.w_s_old:L.w_s_old + n]
    for j in range(nout):
        no = prm[oni + n + j]
        yh, _, _ = _predict_output(F, G, S, prm, lay, ws, j, xn, cutoff, False, 0, False)
        sw = 0.0
        for a in range(n):
            acc_b[a] = 0.0
            acc_d[a] = 0.0
        na = _active_set(F, G, S, prm, lay, ws, j, xn, cutoff)[0]
        ia = L.ws_size
        iw = ia + F.shape[1]
        for q in range(na):
            k = int(ws[ia + q])
            w = ws[iw + q]
            if F[j, k, F_TRUST] == 0.0:
                continue
            row = F[j, k]
            g = G[j, k]
            yk = lm_slope_intercept(row, g, L, n, slope)
            m = L.m
            if m > 0:
                yk += _rec_collapse(row, g, lay, n, m, slope, acc_r)
                if row[F_GATE] != 0.0:
                    orb = L.w_rho
                    _rec_input(row, S, L, prm, j, S[j, S_STEP], False, ws, orb)
                    for i in range(m):
                        yk += row[L.b_rec + i] * ws[orb + i]
            for a in range(n):
                yk += slope[a] * xn[a]
            # ∂w/∂x = dw/dq · 2 D (x − c)
            dwdq = kernel_dw_dq(w, kernel)
            for a in range(n):
                acc = 0.0
                for b in range(n):
                    acc += row[od + a * n + b] * (xn[b] - g[b])
                dwx[a] = 2.0 * dwdq * acc
            sw += w
            for a in range(n):
                acc_b[a] += w * slope[a]
                acc_d[a] += (yk - yh) * dwx[a]
        for a in range(n):
            out[j, a] = no * (acc_b[a] + acc_d[a]) / sw / prm[oni + a] if sw > 0.0 else 0.0
    return OK


@jit(**_JIT)
def _rec_collapse(row, g, lay, n, m, slope, tmp):
    """Fold the recurrent term's input dependence into the local model's
    collapsed form: with the gate open, ŷ_k = a0 + aᵀx + β_recᵀρ_raw where
    a −= Σ_i β_i Γ_i-slope and a0 −= Σ_i β_i (μ_ρ,i − Γ_i-slope·mean_x).
    Subtracts from ``slope`` and returns the change of the intercept."""
    L = as_layout(lay)
    if row[F_GATE] == 0.0:
        return 0.0
    ob, omr = L.b_rec, L.mu_rho
    d0 = 0.0
    for i in range(m):
        b = row[ob + i]
        gi = lm_rec_gamma(row, g, L, n, m, i, tmp, row[omr + i])
        for a in range(n):
            slope[a] -= b * tmp[a]
        d0 -= b * gi
    return d0


@jit(**_JIT_ALLOC)  # its scratch vector is allocated (once per call, not per sample)
def local_slopes(F, G, lay, j, out_slope, out_icpt):
    """Input-space slope a_k and intercept a_k0 of every local model of output j
    (normalised units): ŷ_k(x) = a_k0 + a_kᵀ x (tsk.md, lwpr.md §7); for RLWPR
    the consequent without its recurrent input, ŷ_k = a_k0 + a_kᵀx + β_recᵀρ
    (raw ρ; β_rec counted only while the RF's recurrence gate is open)."""
    L = as_layout(lay)
    n = L.n
    m = L.m
    tmp = np.empty(n)
    for k in range(out_slope.shape[0]):
        out_icpt[k] = lm_slope_intercept(F[j, k], G[j, k], L, n, out_slope[k])
        if m > 0:
            out_icpt[k] += _rec_collapse(F[j, k], G[j, k], lay, n, m, out_slope[k], tmp)
    return OK
