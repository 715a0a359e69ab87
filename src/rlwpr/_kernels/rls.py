"""The full recursive-least-squares local model of RFWR (lwpr.md §8)."""

from __future__ import annotations

from numba import njit

from .._layout import (
    F_BETA0,
    F_SSP,
    F_SUM_E2,
    F_TRUST,
    L_BF,
    L_HF,
    L_LAMBDA,
    L_N,
    L_N_DATA,
    L_PF,
    L_RF,
    L_SUM_ECV2,
    L_SUM_W,
    W_PX,
    W_XT,
)
from ._config import _HOT, RLS_P_MAX
from .linalg import _bound_diagonal, _symmetrise
from .pls import _enough_data


@njit(**_HOT)
def _rls_fit(row, g, lay, x, y, w, n, ws):
    """RFWR local model (§8): weighted RLS on x̃ = [x - c; 1]. Returns (yfit, e_cv, e_fit).

    Leaves x̃ in ws[xt] and P x̃ (new P) in ws[px]. Discounts sum_w first
    (§4h, as the PLS model does, so that §6 sees the updated value).
    """
    oxt, opx = lay[W_XT], lay[W_PX]
    n1 = n + 1
    opf, obf = lay[L_PF], lay[L_BF]
    lam = row[lay[L_LAMBDA]]
    row[lay[L_SUM_W]] = row[lay[L_SUM_W]] * lam + w
    xt = ws[oxt:oxt + n1]
    px = ws[opx:opx + n1]
    for a in range(n):
        xt[a] = x[a] - g[a]
    xt[n] = 1.0
    yold = 0.0
    for a in range(n1):
        yold += row[obf + a] * xt[a]
    e_cv = y - yold
    xpx = 0.0
    for a in range(n1):
        acc = 0.0
        for b in range(n1):
            acc += row[opf + a * n1 + b] * xt[b]
        px[a] = acc
        xpx += acc * xt[a]
    den = lam / w + xpx
    il = 1.0 / lam
    for a in range(n1):
        pa = px[a] / den
        for b in range(n1):
            row[opf + a * n1 + b] = (row[opf + a * n1 + b] - pa * px[b]) * il
    _symmetrise(row, opf, n1)
    # new P x̃
    xpx = 0.0
    for a in range(n1):
        acc = 0.0
        for b in range(n1):
            acc += row[opf + a * n1 + b] * xt[b]
        px[a] = acc
        xpx += acc * xt[a]
    for a in range(n1):
        row[obf + a] += w * px[a] * e_cv
    fit = 0.0
    for a in range(n1):
        fit += row[obf + a] * xt[a]
    e_fit = y - fit
    row[F_BETA0] = row[obf + n]
    row[F_SSP] = lam * row[F_SSP] + w * w * xpx
    ond, oe2 = lay[L_N_DATA], lay[L_SUM_ECV2]
    if row[ond] * (1.0 - lam) > 0.1:
        row[oe2] = lam * row[oe2] + w * e_cv * e_cv
        row[F_SUM_E2] = lam * row[F_SUM_E2] + w * e_fit * e_fit
    if row[ond] > 2.0 * n:
        row[F_TRUST] = 1.0
    return fit, e_cv, e_fit


@njit(**_HOT)
def _rls_bound(row, lay, n):
    """Overflow guard on P (see RLS_P_MAX)."""
    _bound_diagonal(row, lay[L_PF], n + 1, RLS_P_MAX)


@njit(**_HOT)
def _dj1_dw(E, W, e_cv, e_fit, h, w, sh, sr, acc, want_second):
    """dJ1/dw and d²J1/dw² of §6 from the local model's sums: sh = ΣPse⊙H,
    sr = ΣPs²⊙r, acc = Σ(−Pse/W − 2Ps(sᵀPse))⊙H (RLS: Ps = P x̃)."""
    dj1 = -E / (W * W) + (e_cv * e_cv - 2.0 * sh - 2.0 * sr) / W
    d2j1 = 0.0
    if want_second:
        d2j1 = (-e_cv * e_cv / (W * W) - (2.0 / W) * acc + (2.0 / W) * e_fit * e_fit * h / w
                - (e_cv * e_cv - 2.0 * sh) / (W * W) + E / (W * W * W))
    return dj1, d2j1


@njit(**_HOT)
def _rls_dm_terms(row, lay, w, e_cv, e_fit, want_second, ws):
    """§6 quantities for the RLS local model: P x̃ plays the part of Ps."""
    oxt, opx = lay[W_XT], lay[W_PX]
    n = lay[L_N]
    n1 = n + 1
    if not _enough_data(row, lay, 0):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    xt = ws[oxt:oxt + n1]
    px = ws[opx:opx + n1]
    ohf, orf = lay[L_HF], lay[L_RF]
    xpx = 0.0
    sh = 0.0
    sr = 0.0
    for a in range(n1):
        xpx += xt[a] * px[a]
        sh += px[a] * e_fit * row[ohf + a]
        for b in range(n1):
            sr += px[a] * px[b] * row[orf + a * n1 + b]
    h = w * xpx
    W = row[lay[L_SUM_W]]  # already discounted in _rls_fit
    E = row[lay[L_SUM_ECV2]]
    acc = 0.0
    if want_second:
        spse = xpx * e_fit
        for a in range(n1):
            acc += (-px[a] * e_fit / W - 2.0 * px[a] * spse) * row[ohf + a]
    dj1, d2j1 = _dj1_dw(E, W, e_cv, e_fit, h, w, sh, sr, acc, want_second)
    return True, h, W, E, dj1, d2j1


@njit(**_HOT)
def _rls_traces(row, lay, w, e_cv, h, T, ws):
    """Memory traces H, r of the RLS local model (§6, §8); no clamp on 1 − h (as PLS)."""
    oxt = lay[W_XT]
    n1 = lay[L_N] + 1
    lam = row[lay[L_LAMBDA]]
    ohf, orf = lay[L_HF], lay[L_RF]
    c1 = w / (1.0 - h) * e_cv * T
    c2 = w * w * (e_cv * e_cv) / (1.0 - h) * T
    for a in range(n1):
        xa = ws[oxt + a]
        row[ohf + a] = lam * row[ohf + a] + c1 * xa
        for b in range(n1):
            row[orf + a * n1 + b] = lam * row[orf + a * n1 + b] + c2 * xa * ws[oxt + b]
