"""Local slopes and the network's Jacobian (lwpr.md §7, tsk.md)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._layout import (
    F_BETA0,
    F_GATE,
    F_TRUST,
    L_BETA,
    L_BF,
    L_BREC,
    L_DD,
    L_GRHO,
    L_LM,
    L_M,
    L_MEAN_X,
    L_MRHO,
    L_N,
    L_NOUT,
    L_WS,
    LM_PLS,
    P_KERNEL,
    S_STEP,
    W_RHO,
    W_SOLD,
    W_V2,
    W_V3,
    W_V4,
    W_V5,
    W_XN,
)
from ._config import _JIT, BAD_X, OK
from .activation import _active_set
from .params import _normalise_x, _prm_off_norm_in
from .pls import _pls_collapse
from .predict import _predict_output
from .recurrence import _rec_resolve


@njit(**_JIT)
def jacobian(F, G, S, prm, lay, ws, x, cutoff, out):
    """∂ŷ/∂x (n_out × n, user units) of the static part of the network at x.

    ŷ = Σ w_k ŷ_k / Σ w_k, so ∂ŷ/∂x = Σ (w_k b_k + (ŷ_k − ŷ) ∂w_k/∂x) / Σ w_k,
    with b_k the slope of local model k (PLS: collapsed to input space by
    reverse accumulation through the projections, lwpr.md §7).
    """
    n = lay[L_N]
    nout = lay[L_NOUT]
    lm = lay[L_LM]
    xn = ws[lay[W_XN]:lay[W_XN] + n]
    if not _normalise_x(x, prm, n, xn):
        return BAD_X
    kernel = int(prm[P_KERNEL])
    od = lay[L_DD]
    oni = _prm_off_norm_in(n)
    slope = ws[lay[W_V2]:lay[W_V2] + n]
    dwx = ws[lay[W_V3]:lay[W_V3] + n]
    acc_b = ws[lay[W_V4]:lay[W_V4] + n]
    acc_d = ws[lay[W_V5]:lay[W_V5] + n]
    acc_r = ws[lay[W_SOLD]:lay[W_SOLD] + n]
    for j in range(nout):
        no = prm[oni + n + j]
        yh, _, _ = _predict_output(F, G, S, prm, lay, ws, j, xn, cutoff, False, False, False)
        sw = 0.0
        for a in range(n):
            acc_b[a] = 0.0
            acc_d[a] = 0.0
        na = _active_set(F, G, S, prm, lay, ws, j, xn, cutoff)[0]
        ia = lay[L_WS]
        iw = ia + F.shape[1]
        for q in range(na):
            k = int(ws[ia + q])
            w = ws[iw + q]
            if F[j, k, F_TRUST] == 0.0:
                continue
            row = F[j, k]
            g = G[j, k]
            yk = _slope_intercept(row, g, lay, n, lm, slope)
            m = lay[L_M]
            if m > 0:
                yk += _rec_collapse(row, g, lay, n, m, lm, slope, acc_r)
                if row[F_GATE] != 0.0:
                    orb = lay[W_RHO]
                    _rec_resolve(row, S, lay, prm, j, m, S[j, S_STEP], ws, orb)
                    for i in range(m):
                        yk += row[lay[L_BREC] + i] * ws[orb + i]
            for a in range(n):
                yk += slope[a] * xn[a]
            # ∂w/∂x = dw/dq · 2 D (x − c)
            dwdq = -0.5 * w if kernel == 0 else -0.5 * math.sqrt(w)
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


@njit(**_JIT)
def _slope_intercept(row, g, lay, n, lm, slope):
    """The local model as ŷ_k(x) = a0 + aᵀx in normalised input space (lwpr.md §7).

    Writes the slope a to ``slope`` and returns the intercept a0. PLS: the
    projection recursion is linear, s = T z, so a = Tᵀβ, collapsed by reverse
    accumulation through the projections (the newest projection counts only
    once it has enough data, as in prediction); RFWR: the coefficients on [x − c; 1].
    """
    if lm != LM_PLS:
        obf = lay[L_BF]
        icpt = row[obf + n]
        for a in range(n):
            slope[a] = row[obf + a]
            icpt -= row[obf + a] * g[a]
        return icpt
    _pls_collapse(row, lay, n, lay[L_BETA], 1, slope)
    icpt = row[F_BETA0]
    omx = lay[L_MEAN_X]
    for a in range(n):
        icpt -= slope[a] * row[omx + a]
    return icpt


@njit(**_JIT)
def _rec_collapse(row, g, lay, n, m, lm, slope, tmp):
    """Fold the recurrent term's input dependence into the local model's
    collapsed form: with the gate open, ŷ_k = a0 + aᵀx + β_recᵀρ_raw where
    a −= Σ_i β_i Γ_i-slope and a0 −= Σ_i β_i (μ_ρ,i − Γ_i-slope·mean_x).
    Subtracts from ``slope`` and returns the change of the intercept."""
    if row[F_GATE] == 0.0:
        return 0.0
    ob, omr, og, omx = lay[L_BREC], lay[L_MRHO], lay[L_GRHO], lay[L_MEAN_X]
    d0 = 0.0
    for i in range(m):
        b = row[ob + i]
        gi = row[omr + i]
        if lm == LM_PLS:
            _pls_collapse(row, lay, n, og + i, m, tmp)
            for a in range(n):
                slope[a] -= b * tmp[a]
                gi -= tmp[a] * row[omx + a]
        else:  # Γ_i on [x − c; 1]
            gi += row[og + n * m + i]
            for a in range(n):
                ga = row[og + a * m + i]
                slope[a] -= b * ga
                gi -= ga * g[a]
        d0 -= b * gi
    return d0


@njit(**_JIT)
def local_slopes(F, G, lay, j, out_slope, out_icpt):
    """Input-space slope a_k and intercept a_k0 of every local model of output j
    (normalised units): ŷ_k(x) = a_k0 + a_kᵀ x (tsk.md, lwpr.md §7); for RLWPR
    the consequent without its recurrent input, ŷ_k = a_k0 + a_kᵀx + β_recᵀρ
    (raw ρ; β_rec counted only while the RF's recurrence gate is open)."""
    n = lay[L_N]
    lm = lay[L_LM]
    m = lay[L_M]
    tmp = np.empty(n)
    for k in range(out_slope.shape[0]):
        out_icpt[k] = _slope_intercept(F[j, k], G[j, k], lay, n, lm, out_slope[k])
        if m > 0:
            out_icpt[k] += _rec_collapse(F[j, k], G[j, k], lay, n, m, lm, out_slope[k], tmp)
    return OK
