"""The PLS local model of LWPR (lwpr.md §4a-4d, §5, §6 terms, §7 collapse)."""

from __future__ import annotations

import math

from .._layout import (
    F_BETA0,
    F_NREG,
    F_SSP,
    F_SUM_E2,
    F_TRUST,
    P_ADD_PROJ,
    P_ADD_THRESHOLD,
    P_INIT_LAMBDA,
    P_INIT_S2,
)
from ._config import _HOT, _JIT, as_layout, jit


@jit(**_HOT)
def _pls_project(row, L, z, n, R, zres, s, mask_last):
    """Projection recursion (§4b): s_i = u_iᵀ z_i, z_{i+1} = z_i - p_i s_i.

    Keeps every residual input z_i in zres (rows). If mask_last, s_R = 0 while
    the newest projection has too little data (n_data[R] <= 2n), as in §4d/§7.
    """
    ou, op = L.u, L.p
    for a in range(n):
        zres[a] = z[a]
    for i in range(R):
        acc = 0.0
        base = i * n
        for a in range(n):
            acc += row[ou + base + a] * zres[base + a]
        s[i] = acc
        for a in range(n):
            zres[base + n + a] = zres[base + a] - row[op + base + a] * acc
    if mask_last and row[L.n_data + R - 1] <= 2.0 * n:
        s[R - 1] = 0.0


@jit(**_HOT)
def _pls_fit(row, L, prm, x, y, w, n, ws):
    """Steps 4a-4d of §4 for one PLS local model. Returns (yfit, e_cv, e_fit).

    e_cv is the leave-one-out error of the projections that predict (§4d, the
    metric update's).

    x, y normalised; y is the target this local model learns (for RLWPR too: its
    recurrent part learns separately, on the residualised history). Also discounts sum_w of the R
    existing projections (§4h: before §5 and §6 see it). Leaves in the
    workspace: s_new (projections with the new parameters, all R of them:
    only the prediction leaves out an immature newest one) and the vector of
    cumulative leave-one-out errors. The arithmetic follows the reference C
    library operation by operation, so that both round alike.
    """
    zr, s_old, s_new, ev, tau, v1 = (
        L.w_zr, L.w_s_old, L.w_s_new, L.w_ev, L.w_tau, L.w_v1)
    R = int(row[F_NREG])
    olam, osw, omx, ovx = L.lam, L.sum_w, L.mean_x, L.var_x
    lam0 = row[olam]
    wl = row[osw] * lam0
    inv = 1.0 / (wl + w)
    # 4a. means
    for a in range(n):
        mx = (wl * row[omx + a] + w * x[a]) * inv
        row[omx + a] = mx
        d = x[a] - mx
        row[ovx + a] = (wl * row[ovx + a] + w * d * d) * inv
    beta0 = (wl * row[F_BETA0] + w * y) * inv
    row[F_BETA0] = beta0
    t = y - beta0
    z = ws[v1:v1 + n]
    for a in range(n):
        z[a] = x[a] - row[omx + a]
    # 4b. projections with the old parameters, leave-one-out errors
    zres = ws[zr:zr + (n + 1) * n]
    s = ws[s_old:s_old + n]
    _pls_project(row, L, z, n, R, zres, s, False)
    obeta = L.beta
    e = ws[ev:ev + n]
    tv = ws[tau:tau + n]
    yres = 0.0
    for i in range(R):
        tv[i] = t if i == 0 else e[i - 1]
        yres = row[obeta + i] * s[i] + yres
        e[i] = t - yres
    # 4h, first part: sum_w of the projections that existed
    for i in range(R):
        row[osw + i] = row[osw + i] * row[olam + i] + w
    # 4c. PLS statistics
    osxy, ossx, osss2, ossy = L.sxy, L.ssx, L.ss_s2, L.ss_yres
    ou, op = L.u, L.p
    ws2_sss2 = 0.0
    for i in range(R):
        lam = row[olam + i]
        lam_slow = 0.9 + 0.1 * lam
        wyt = w * tv[i]
        nrm = 0.0
        base = i * n
        for a in range(n):
            v = row[osxy + base + a] * lam_slow + wyt * zres[base + a]
            row[osxy + base + a] = v
            nrm += v * v
        if nrm > 1e-24:  # each direction is renormalised on its own (C library)
            nrm = 1.0 / math.sqrt(nrm)
            for a in range(n):
                row[ou + base + a] = nrm * row[osxy + base + a]
        wsi = w * s[i]
        ss2 = lam * row[osss2 + i] + s[i] * wsi
        row[osss2 + i] = ss2
        ssy = lam * row[ossy + i] + tv[i] * wsi
        row[ossy + i] = ssy
        inv2 = 1.0 / ss2
        row[obeta + i] = ssy * inv2
        for a in range(n):
            v = lam * row[ossx + base + a] + wsi * zres[base + a]
            row[ossx + base + a] = v
            row[op + base + a] = inv2 * v
        ws2_sss2 += wsi * wsi * inv2
    row[F_SSP] = row[olam + R - 1] * row[F_SSP] + ws2_sss2
    # 4d. fitted prediction with the new parameters; an immature newest
    # projection (n_data[R] <= 2n) takes no part, and e_cv is the error of the
    # projections that do
    sn = ws[s_new:s_new + n]
    _pls_project(row, L, z, n, R, zres, sn, False)
    ond, oe2 = L.n_data, L.sum_ecv2
    ru = R if row[ond + R - 1] > 2.0 * n else R - 1
    fit = 0.0
    for i in range(ru):
        fit += row[obeta + i] * sn[i]
    e_fit = t - fit
    if row[ond] * (1.0 - lam0) > 0.1:
        row[F_SUM_E2] = row[F_SUM_E2] * row[olam + R - 1] + w * e_fit * e_fit
        for i in range(R):
            row[oe2 + i] = row[oe2 + i] * row[olam + i] + w * e[i] * e[i]
    if row[ond] > 2.0 * n:
        row[F_TRUST] = 1.0
    return fit + beta0, e[max(ru, 1) - 1], e_fit


@jit(**_HOT)
def _enough_data(row, L, i):
    """ok_i of §6: n_data[i]·(1 − lambda[0]) > 0.1 (lambda[0] for every i, as in C)."""
    return row[L.n_data + i] * (1.0 - row[L.lam]) > 0.1


@jit(**_HOT)
def _pls_dm_terms(row, L, w, e_cv, e_fit, want_second, ws):
    """Quantities of §6 that depend on the local model (PLS form).

    Returns (ok, h, W, E, dJ1/dw, d²J1/dw²), computed in the C library's order
    of operations. Uses s_new of every projection (none masked).
    """
    s_new, v2 = L.w_s_new, L.w_v2
    n = L.n
    R = int(row[F_NREG])
    ond, osss2, oh, orr, oe2 = L.n_data, L.ss_s2, L.h, L.r, L.sum_ecv2
    if not _enough_data(row, L, 0):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    s = ws[s_new:s_new + n]
    ps = ws[v2:v2 + n]
    h = 0.0
    for i in range(R):
        if _enough_data(row, L, i):
            h += s[i] * s[i] / row[osss2 + i]
    h *= w
    W = row[L.sum_w]  # already discounted in _pls_fit
    if R == 1 or row[ond + R - 1] > 2.0 * n:
        E = row[oe2 + R - 1]
    else:
        E = row[oe2 + R - 2]
    e_cv2 = e_cv * e_cv
    dj1 = -E / W + e_cv2
    spse = 0.0
    for i in range(R):
        if _enough_data(row, L, i):
            p = s[i] / row[osss2 + i]
            pse = e_fit * p
            dj1 -= 2.0 * pse * row[oh + i] + 2.0 * p * p * row[orr + i]
        else:
            p = 0.0
            pse = 0.0
        ps[i] = p
        spse += s[i] * pse
    dj1 /= W
    d2j1 = 0.0
    if want_second:
        d2j1 = 2.0 * (e_fit * e_fit * h / w - e_cv2 / W) + E / (W * W)
        for i in range(R):
            d2j1 += 4.0 * (e_fit * ps[i] / W + ps[i] * spse) * row[oh + i]
        d2j1 /= W
    return True, h, W, E, dj1, d2j1


@jit(**_HOT)
def _pls_traces(row, L, w, e_cv, h, T, ws):
    """Memory traces H, r of the leave-one-out gradient (§6, last bullet).

    No clamp on 1 − h: with forgetting, h can exceed 1, and the C library
    uses the (then negative) factor as it is.
    """
    s = ws[L.w_s_new:]
    R = int(row[F_NREG])
    olam, oh, orr = L.lam, L.h, L.r
    c1 = w / (1.0 - h)
    c2 = w * w * (e_cv * e_cv) / (1.0 - h)
    for i in range(R):
        if _enough_data(row, L, i):
            lam = row[olam + i]
            row[oh + i] = lam * row[oh + i] + c1 * s[i] * e_cv * T
            row[orr + i] = lam * row[orr + i] + c2 * s[i] * s[i] * T


@jit(**_HOT)
def _pls_add_projection(row, L, prm, n):
    """§5: append projection R+1 when the last one paid off enough."""
    R = int(row[F_NREG])
    if R >= n or R < 2 or prm[P_ADD_PROJ] == 0.0:
        return
    oe2, osw, ond, olam = L.sum_ecv2, L.sum_w, L.n_data, L.lam
    mse_r = row[oe2 + R - 1] / row[osw + R - 1] + 1e-10
    mse_p = row[oe2 + R - 2] / row[osw + R - 2] + 1e-10
    if (mse_r < prm[P_ADD_THRESHOLD] * mse_p and row[ond + R - 1] > 0.99 * row[ond]
            and row[ond + R - 1] * (1.0 - row[olam + R - 1]) > 0.5):
        i = R
        base = i * n
        for a in range(n):
            row[L.u + base + a] = 0.0
            row[L.p + base + a] = 0.0
            row[L.sxy + base + a] = 0.0
            row[L.ssx + base + a] = 0.0
        row[L.u + base + i] = 1.0
        row[L.p + base + i] = 1.0
        row[L.beta + i] = 0.0
        row[L.ss_yres + i] = 0.0
        row[L.h + i] = 0.0
        row[L.r + i] = 0.0
        row[oe2 + i] = 0.0
        row[ond + i] = 0.0
        row[L.ss_s2 + i] = prm[P_INIT_S2]
        row[osw + i] = 1e-10
        row[olam + i] = prm[P_INIT_LAMBDA]
        row[F_SSP] = 0.0
        row[F_NREG] = R + 1


@jit(**_JIT)
def _pls_collapse(row, lay, n, oc, cs, slope):
    """Slope in (centred) input space of Σ_i c_i s_i(z), c_i = row[oc + i·cs]:
    reverse accumulation through the projection recursion s = T z, so the
    slope is Tᵀc (the newest projection counts once it has enough data, as in
    prediction)."""
    L = as_layout(lay)
    R = min(max(int(row[F_NREG]), 1), n)  # bounded: a state is never trusted blindly
    ou, op = L.u, L.p
    masked = row[L.n_data + R - 1] <= 2.0 * n
    for a in range(n):
        slope[a] = 0.0
    for i in range(R - 1, -1, -1):  # the adjoint of z_{R+1} is 0
        bi = 0.0 if (masked and i == R - 1) else row[oc + i * cs]
        pa = 0.0
        for a in range(n):
            pa += row[op + i * n + a] * slope[a]
        adj_s = bi - pa
        for a in range(n):
            slope[a] += row[ou + i * n + a] * adj_s


@jit(**_HOT)
def _rec_stats(row, L, m, R, w, s):
    """Update μ_ρ and Γ (the regression of ρ on the projections s, PLS-style:
    one univariate regression per projection on the residual of the previous
    ones, with the local model's own forgetting, sums and SSs2). Call after
    _pls_fit (which updated SSs2 with these s) and before the §4h bookkeeping."""
    olam, osw, omr, og, osr, oss2 = (L.lam, L.sum_w, L.mu_rho, L.gamma_rho,
                                     L.s_rho, L.ss_s2)
    lam0 = row[olam]
    wl = row[osw] * lam0
    inv = 1.0 / (wl + w)
    orho = L.rho
    for i in range(m):
        mu = (wl * row[omr + i] + w * row[orho + i]) * inv
        row[omr + i] = mu
        res = row[orho + i] - mu
        for r in range(R):
            v = row[olam + r] * row[osr + r * m + i] + w * s[r] * res
            row[osr + r * m + i] = v
            gam = v / row[oss2 + r]
            row[og + r * m + i] = gam
            res -= gam * s[r]


@jit(**_HOT)
def _pls_predict(row, L, x, n, R, z, zres, s):
    """Prediction of the local model at x (§7): (ŷ_k, Σ s_i²/SSs2_i for the confidence).
    Leaves the projections s (immature newest one masked) in s. z, zres, s: the
    workspace's views v1, zr, s_new, made once per call by the caller (a view made per
    RF costs reference counting)."""
    ssum = 0.0
    omx = L.mean_x
    for a in range(n):
        z[a] = x[a] - row[omx + a]
    _pls_project(row, L, z, n, R, zres, s, True)
    yk = row[F_BETA0]
    ob = L.beta
    for i in range(R):
        yk += row[ob + i] * s[i]
        ssum += s[i] * s[i] / row[L.ss_s2 + i]
    return yk, ssum


@jit(**_HOT)
def _pls_conf_index(row, L, R, n):
    """The projection whose statistics the confidence bound uses: the last one taking
    part in the prediction (C library)."""
    R1 = R - 1
    if R1 > 0 and row[L.n_data + R1] <= 2.0 * n:
        R1 -= 1
    return R1


@jit(**_HOT)
def _pls_rec_regressors(row, L, x, n, ws):
    """For the recurrence, before the fit: (f_old(x), R, offset in ws of the R
    projections s(x) with the old parameters, immature newest one masked; R = 0 while
    the RF itself is immature, :func:`_rec_mature`)."""
    R = int(row[F_NREG])
    omx = L.mean_x
    z = ws[L.w_v4:L.w_v4 + n]
    sp = ws[L.w_v5:L.w_v5 + n]
    for a in range(n):
        z[a] = x[a] - row[omx + a]
    zres = ws[L.w_zr:L.w_zr + (n + 1) * n]
    _pls_project(row, L, z, n, R, zres, sp, True)
    f = row[F_BETA0]
    ob = L.beta
    for i in range(R):
        f += row[ob + i] * sp[i]
    return f, _rec_mature(row, R), L.w_v5


@jit(**_HOT)
def _rec_mature(row, R):
    """How many projections the recurrence's residualisation ρ̃ = ρ − μ_ρ − Γ s uses: R
    once the RF is trustworthy (its first projection has seen more than 2n samples, the
    maturity rule LWPR applies to trusting an RF and to a new projection; the flag, not
    the count, so that it never reverts and the rules, which hold the trustworthy RFs
    with their Γ, stay the network), else 0.

    Why (rlwpr.md §2): Γ is the least-squares regression of ρ on s, divided by the PLS
    statistic SSs2 = init_S2 + Σλw s². A new RF is centred on its first input, so its
    first projections are tiny and a Γ fitted to them is huge; init_S2 (1e-10 in
    normalised units) was its only bound, so how well β_rec learned depended on the
    input normalisation (with norm_in 0.1× the std, or init_S2 = 1e-30, the recurrence
    learned almost nothing). Counting samples instead is scale-free."""
    return R if row[F_TRUST] != 0.0 else 0


@jit(**_HOT)
def _pls_rec_after_fit(row, L, m, Rr, w, n, ws):
    """After the fit: μ_ρ, Γ from the old projections (s_old); returns the number of
    projections and their offset (s_new) for the recurrent term. s_new holds every
    projection (the metric update needs them all); as in prediction, an immature
    newest projection takes no part (s_R = 0)."""
    so = L.w_s_old
    _rec_stats(row, L, m, Rr, w, ws[so:so + n])
    Rm = Rr - 1 if row[L.n_data + Rr - 1] <= 2.0 * n else Rr
    return _rec_mature(row, Rm), L.w_s_new


@jit(**_HOT)
def _pls_slope_intercept(row, L, n, slope):
    """ŷ_k(x) = a0 + aᵀx (lwpr.md §7): the projection recursion is linear, s = T z, so
    a = Tᵀβ, collapsed by reverse accumulation (the newest projection counts only once
    it has enough data, as in prediction). Writes a to ``slope``, returns a0."""
    _pls_collapse(row, L, n, L.beta, 1, slope)
    icpt = row[F_BETA0]
    omx = L.mean_x
    for a in range(n):
        icpt -= slope[a] * row[omx + a]
    return icpt


@jit(**_HOT)
def _pls_rec_gamma(row, L, n, m, i, tmp, gi):
    """Γ_i (regression of ρ_i on the projections) in input space: its slope into tmp;
    returns gi minus its value at x = 0's centring (Γ_i-slope·mean_x)."""
    _pls_collapse(row, L, n, L.gamma_rho + i, m, tmp)
    for a in range(n):
        gi -= tmp[a] * row[L.mean_x + a]
    return gi


@jit(**_HOT)
def _pls_init(row, L, prm, n, R):
    """A new RF's PLS model: R unit projections; returns how many projection slots
    take the initial statistics (all n)."""
    row[F_NREG] = R
    for i in range(R):
        row[L.u + i * n + i] = 1.0
        row[L.p + i * n + i] = 1.0
    return n
