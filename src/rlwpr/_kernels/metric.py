"""Distance-metric gradient step and meta-learning (lwpr.md §6), shared by every local model."""

from __future__ import annotations

import math

from .._layout import (
    F_SUM_E2,
    P_DIAG,
    P_KERNEL,
    P_META,
    P_META_RATE,
    P_PENALTY,
)
from ._config import _HOT, _STEP, M_MAX, as_layout, jit
from .weights import kernel_d2w_dq2, kernel_dw_dq


@jit(**_STEP)
def _dm_update(row, g, lay, prm, x, w, h, W, E, dj1, d2j1, ws):
    """Gradient step on M (§6) shared by every local-model type; returns T.

    dj1, d2j1: first and second derivative of the local model's leave-one-out
    cost J1 with respect to w. The penalty J2 = γ Σ D_ij², γ = penalty/n.
    """
    L = as_layout(lay)
    odx, omdx, odj, odw, od2 = L.w_dx, L.w_mdx, L.w_dj, L.w_dw, L.w_d2
    n = L.n
    diag = prm[P_DIAG] != 0.0
    meta = prm[P_META] != 0.0
    om, od, oal, ob, ohm = L.M, L.D, L.alpha, L.b, L.h_meta
    gam = prm[P_PENALTY] / n
    kernel = int(prm[P_KERNEL])
    T = row[F_SUM_E2] / (E + 1e-10)
    T = T * T
    T = T * T
    if T > 1.0:
        T = 1.0
    dwdq = kernel_dw_dq(w, kernel)
    d2wdq2 = kernel_d2w_dq2(w, kernel)
    dx = ws[odx:odx + n]
    mdx = ws[omdx:omdx + n]
    for a in range(n):
        dx[a] = x[a] - g[a]
    for a in range(n):
        if diag:
            mdx[a] = row[om + a * n + a] * dx[a]
        else:
            acc = 0.0
            for b in range(a, n):
                acc += row[om + a * n + b] * dx[b]
            mdx[a] = acc
    dj = ws[odj:odj + n * n]
    dwm = ws[odw:odw + n * n]
    d2 = ws[od2:od2 + n * n]
    wW = w / W
    pen2 = gam + gam  # 2γ; products below are formed in the C library's order
    maxm = 0.0
    for a in range(n):
        b1 = a + 1 if diag else n
        for b in range(a, b1):
            idx = a * n + b
            if diag:
                aux = 2.0 * row[om + idx]
                dq = dx[a] * dx[a] * aux
                j2 = pen2 * row[od + idx] * aux  # dJ2/dM = 4γ (M D)_aa
            else:
                md = 0.0  # (M D)_ab, the sum over c >= a of M_ac D_cb
                for c in range(a, n):
                    md += row[od + c * n + b] * row[om + a * n + c]
                dq = mdx[a] * (2.0 * dx[b])
                j2 = 2.0 * pen2 * md
            dw = dq * dwdq
            dj[idx] = wW * j2 + dw * dj1
            dwm[idx] = dw
            am = abs(row[om + idx])
            if am > maxm:
                maxm = am
            if meta:
                d2w = d2wdq2 * dq * dq + 2.0 * dwdq * dx[b] * dx[b]
                if diag:
                    d2j2 = pen2 * (2.0 * row[od + idx] + aux * aux)
                else:
                    acc = 0.0
                    for c in range(a, n):
                        mac = row[om + a * n + c]
                        acc += 2.0 * mac * mac if c == b else mac * mac
                    d2j2 = 2.0 * pen2 * (row[od + b * n + b] + acc)
                d2[idx] = wW * d2j2 + d2w * dj1 + dw * dw * d2j1
    if meta:
        rate = prm[P_META_RATE]
        for a in range(n):
            b1 = a + 1 if diag else n
            for b in range(a, b1):
                idx = a * n + b
                step = rate * T * dj[idx] * row[ohm + idx]
                if step > 0.1:
                    step = 0.1
                elif step < -0.1:
                    step = -0.1
                bb = row[ob + idx] - step
                if bb > 10.0:
                    bb = 10.0
                elif bb < -10.0:
                    bb = -10.0
                row[ob + idx] = bb
                al = math.exp(bb)
                row[oal + idx] = al
                f = 1.0 - al * d2[idx] * T
                if f < 0.0:
                    f = 0.0
                row[ohm + idx] = row[ohm + idx] * f - al * T * dj[idx]
    lim = 0.1 * maxm
    for a in range(n):
        b1 = a + 1 if diag else n
        for b in range(a, b1):
            idx = a * n + b
            dm = row[oal + idx] * T * dj[idx]
            if dm > lim:
                row[oal + idx] *= 0.5
                dm = 0.0
            elif not dm == dm:  # NaN step (degenerate statistics): no step
                dm = 0.0
            v = row[om + idx] - dm
            if v > M_MAX:  # overflow guard, see M_MAX
                v = M_MAX
            elif v < -M_MAX:
                v = -M_MAX
            row[om + idx] = v
    _metric_from_m(row, g, L, n, diag)
    return T


@jit(**_HOT)
def _metric_from_m(row, g, L, n, diag):
    """D = MᵀM, and the diagonal of D into the RF's hot row."""
    om, od = L.M, L.D
    if diag:
        for a in range(n):
            v = row[om + a * n + a]
            row[od + a * n + a] = v * v
            g[L.g_diag + a] = v * v
    else:
        for a in range(n):
            for b in range(a, n):
                acc = 0.0
                for c in range(0, min(a, b) + 1):
                    acc += row[om + c * n + a] * row[om + c * n + b]
                row[od + a * n + b] = acc
                row[od + b * n + a] = acc
            g[L.g_diag + a] = row[od + a * n + a]
