"""The full recursive-least-squares local model of RFWR (lwpr.md §8)."""

from __future__ import annotations

from .._layout import (
    F_BETA0,
    F_NREG,
    F_SSP,
    F_SUM_E2,
    F_TRUST,
    P_RLS_P0,
)
from ._config import _HOT, RLS_P_MAX, jit
from .linalg import _bound_diagonal, _symmetrise
from .pls import _enough_data


@jit(**_HOT)
def _p_times(row, opf, n1, xt, px):
    """px = P x̃ (P: the RF's n1 × n1 inverse covariance at row[opf:]); returns x̃ᵀP x̃."""
    xpx = 0.0
    for a in range(n1):
        acc = 0.0
        for b in range(n1):
            acc += row[opf + a * n1 + b] * xt[b]
        px[a] = acc
        xpx += acc * xt[a]
    return xpx


@jit(**_HOT)
def _rls_fit(row, g, L, x, y, w, n, ws):
    """RFWR local model (§8): weighted RLS on x̃ = [x - c; 1]. Returns (yfit, e_cv, e_fit).

    Leaves x̃ in ws[xt] and P x̃ (new P) in ws[px]. Discounts sum_w first
    (§4h, as the PLS model does, so that §6 sees the updated value).
    """
    oxt, opx = L.w_xt, L.w_px
    n1 = n + 1
    opf, obf = L.P_rls, L.b_rls
    lam = row[L.lam]
    row[L.sum_w] = row[L.sum_w] * lam + w
    xt = ws[oxt:oxt + n1]
    px = ws[opx:opx + n1]
    for a in range(n):
        xt[a] = x[a] - g[a]
    xt[n] = 1.0
    yold = 0.0
    for a in range(n1):
        yold += row[obf + a] * xt[a]
    e_cv = y - yold
    xpx = _p_times(row, opf, n1, xt, px)
    den = lam / w + xpx
    il = 1.0 / lam
    for a in range(n1):
        pa = px[a] / den
        for b in range(n1):
            row[opf + a * n1 + b] = (row[opf + a * n1 + b] - pa * px[b]) * il
    _symmetrise(row, opf, n1)
    # new P x̃
    xpx = _p_times(row, opf, n1, xt, px)
    for a in range(n1):
        row[obf + a] += w * px[a] * e_cv
    fit = 0.0
    for a in range(n1):
        fit += row[obf + a] * xt[a]
    e_fit = y - fit
    row[F_BETA0] = row[obf + n]
    row[F_SSP] = lam * row[F_SSP] + w * w * xpx
    ond, oe2 = L.n_data, L.sum_ecv2
    if row[ond] * (1.0 - lam) > 0.1:
        row[oe2] = lam * row[oe2] + w * e_cv * e_cv
        row[F_SUM_E2] = lam * row[F_SUM_E2] + w * e_fit * e_fit
    if row[ond] > 2.0 * n:
        row[F_TRUST] = 1.0
    return fit, e_cv, e_fit


@jit(**_HOT)
def _rls_bound(row, L, n):
    """Overflow guard on P (see RLS_P_MAX)."""
    _bound_diagonal(row, L.P_rls, n + 1, RLS_P_MAX)


@jit(**_HOT)
def _dj1_dw(E, W, e_cv, e_fit, h, w, sh, sr, acc, want_second):
    """dJ1/dw and d²J1/dw² of §6 from the local model's sums: sh = ΣPse⊙H,
    sr = ΣPs²⊙r, acc = Σ(−Pse/W − 2Ps(sᵀPse))⊙H (RLS: Ps = P x̃)."""
    dj1 = -E / (W * W) + (e_cv * e_cv - 2.0 * sh - 2.0 * sr) / W
    d2j1 = 0.0
    if want_second:
        d2j1 = (-e_cv * e_cv / (W * W) - (2.0 / W) * acc + (2.0 / W) * e_fit * e_fit * h / w
                - (e_cv * e_cv - 2.0 * sh) / (W * W) + E / (W * W * W))
    return dj1, d2j1


@jit(**_HOT)
def _rls_dm_terms(row, L, w, e_cv, e_fit, want_second, ws):
    """§6 quantities for the RLS local model: P x̃ plays the part of Ps."""
    oxt, opx = L.w_xt, L.w_px
    n = L.n
    n1 = n + 1
    if not _enough_data(row, L, 0):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    xt = ws[oxt:oxt + n1]
    px = ws[opx:opx + n1]
    ohf, orf = L.h_rls, L.r_rls
    xpx = 0.0
    sh = 0.0
    sr = 0.0
    for a in range(n1):
        xpx += xt[a] * px[a]
        sh += px[a] * e_fit * row[ohf + a]
        for b in range(n1):
            sr += px[a] * px[b] * row[orf + a * n1 + b]
    h = w * xpx
    W = row[L.sum_w]  # already discounted in _rls_fit
    E = row[L.sum_ecv2]
    acc = 0.0
    if want_second:
        spse = xpx * e_fit
        for a in range(n1):
            acc += (-px[a] * e_fit / W - 2.0 * px[a] * spse) * row[ohf + a]
    dj1, d2j1 = _dj1_dw(E, W, e_cv, e_fit, h, w, sh, sr, acc, want_second)
    return True, h, W, E, dj1, d2j1


@jit(**_HOT)
def _rls_traces(row, L, w, e_cv, h, T, ws):
    """Memory traces H, r of the RLS local model (§6, §8); no clamp on 1 − h (as PLS)."""
    oxt = L.w_xt
    n1 = L.n + 1
    lam = row[L.lam]
    ohf, orf = L.h_rls, L.r_rls
    c1 = w / (1.0 - h) * e_cv * T
    c2 = w * w * (e_cv * e_cv) / (1.0 - h) * T
    for a in range(n1):
        xa = ws[oxt + a]
        row[ohf + a] = lam * row[ohf + a] + c1 * xa
        for b in range(n1):
            row[orf + a * n1 + b] = lam * row[orf + a * n1 + b] + c2 * xa * ws[oxt + b]


@jit(**_HOT)
def _rec_stats_rls(row, L, m, n, w, ws):
    """RLS local model: Γ_i, the regression of ρ_i on x̃ = [x − c; 1], takes the same
    RLS step as the local model's coefficients (the new P x̃ that _rls_fit left in
    the workspace), so that ρ̃ is orthogonal to x̃ in the RF's weighted statistics."""
    og, orho = L.gamma_rho, L.rho
    n1 = n + 1
    xt = ws[L.w_xt:L.w_xt + n1]
    px = ws[L.w_px:L.w_px + n1]
    for i in range(m):
        e = row[orho + i]
        for a in range(n1):
            e -= row[og + a * m + i] * xt[a]
        for a in range(n1):
            row[og + a * m + i] += w * px[a] * e


@jit(**_HOT)
def _rls_predict(row, g, L, x, n, want_conf, ws):
    """Prediction at x (§8): (ŷ_k, x̃ᵀP x̃ for the confidence). Leaves x̃ in ws (xt)."""
    n1 = n + 1
    obf, opf = L.b_rls, L.P_rls
    yk = row[obf + n]
    xt = ws[L.w_xt:L.w_xt + n1]
    ssum = 0.0
    for a in range(n):
        xt[a] = x[a] - g[a]
        yk += row[obf + a] * xt[a]
    xt[n] = 1.0
    if want_conf:
        for a in range(n1):
            acc = 0.0
            for b in range(n1):
                acc += row[opf + a * n1 + b] * xt[b]
            ssum += acc * xt[a]
    return yk, ssum


@jit(**_HOT)
def _rls_rec_regressors(row, g, L, x, n, ws):
    """For the recurrence, before the fit: (f_old(x), n + 1, offset in ws of x̃): the
    residualisation regresses rho on x̃ = [x − c; 1] with the same P."""
    sp = ws[L.w_xt:L.w_xt + n + 1]
    obf = L.b_rls
    f = row[obf + n]
    for a in range(n):
        sp[a] = x[a] - g[a]
        f += row[obf + a] * sp[a]
    sp[n] = 1.0
    return f, n + 1, L.w_xt


@jit(**_HOT)
def _rls_slope_intercept(row, g, L, n, slope):
    """ŷ_k(x) = a0 + aᵀx: the coefficients on [x − c; 1]. Writes a, returns a0."""
    obf = L.b_rls
    icpt = row[obf + n]
    for a in range(n):
        slope[a] = row[obf + a]
        icpt -= row[obf + a] * g[a]
    return icpt


@jit(**_HOT)
def _rls_rec_gamma(row, g, L, n, m, i, tmp, gi):
    """Γ_i on [x − c; 1] in input space: its slope into tmp; returns gi plus its
    value at x = 0."""
    og = L.gamma_rho
    gi += row[og + n * m + i]
    for a in range(n):
        ga = row[og + a * m + i]
        tmp[a] = ga
        gi -= ga * g[a]
    return gi


@jit(**_HOT)
def _rls_init(row, L, prm, n, beta0):
    """A new RF's RLS model: P = p0·I, intercept beta0; one statistics slot."""
    row[F_NREG] = 1.0
    n1 = n + 1
    p0 = prm[P_RLS_P0]
    for a in range(n1):
        row[L.P_rls + a * n1 + a] = p0
    row[L.b_rls + n] = beta0
    return 1
