"""Compiled hot path of LWPR, RFWR and RLWPR: one update, one prediction.

Every function here is ``numba.njit(cache=True)`` and works on the flat state
arrays described in :mod:`rlwpr._layout` (``G``, ``F``, ``S``, ``prm``,
``lay``, ``ws``). No function allocates: scratch space is the preallocated
workspace ``ws``. Equation and section numbers refer to the project's
``lwpr.md`` (LWPR/RFWR) and ``rlwpr.md`` (recurrence) specifications.

Structure (one mechanism, several local-model types):

* receptive-field (RF) machinery shared by all: activation (§1), creation and
  pruning (§4, after the loop), forgetting bookkeeping (§4h), distance-metric
  gradient step and meta-learning (§6);
* local models: ``_pls_fit``/``_pls_dm_terms``/``_pls_traces`` (LWPR, §4a-4d)
  and ``_rls_fit``/``_rls_dm_terms``/``_rls_traces`` (RFWR, §8);
* the recurrent extension (RLWPR, ``rlwpr.md`` §1-3, ``docs/rlwpr-e1.md``)
  wraps whichever local model: the local model learns the target itself; the
  recurrent weights learn, by the paper's regularised RLS, the local model's
  residual from the part of the history the local input cannot explain, and a
  gate keeps the recurrent term only where it lowers the RF's error.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._layout import (
    F_BETA0,
    F_GATE,
    F_LAST,
    F_NREG,
    F_NSEEN,
    F_REGI,
    F_SSE_FF,
    F_SSE_REC,
    F_SSP,
    F_SUM_E2,
    F_SW,
    F_TR,
    F_TRUST,
    F_W,
    L_ALPHA,
    L_B,
    L_BETA,
    L_BF,
    L_BREC,
    L_DD,
    L_G_NNB,
    L_GRHO,
    L_GW,
    L_H,
    L_HF,
    L_HM,
    L_LAMBDA,
    L_LM,
    L_M,
    L_MEAN_X,
    L_MM,
    L_MRHO,
    L_N,
    L_N_DATA,
    L_NB,
    L_NB_MAX,
    L_NBW,
    L_NOUT,
    L_P,
    L_PF,
    L_PREC,
    L_R,
    L_RF,
    L_RHO,
    L_SRHO,
    L_SSS2,
    L_SSX,
    L_SSYRES,
    L_SUM_ECV2,
    L_SUM_W,
    L_SXY,
    L_U,
    L_VAR_X,
    L_WS,
    LM_PLS,
    N_PARAMS,
    P_ADD_PROJ,
    P_ADD_THRESHOLD,
    P_ALPHA_REG,
    P_DIAG,
    P_FINAL_LAMBDA,
    P_INIT_LAMBDA,
    P_INIT_S2,
    P_KERNEL,
    P_LAMBDA_REC,
    P_LOOKUP,
    P_MAX_RFS,
    P_META,
    P_META_RATE,
    P_NB_MARGIN,
    P_P0_REC,
    P_PENALTY,
    P_PREC_MAX,
    P_PRUNE_MODE,
    P_REC_GAIN_MAX,
    P_REC_GATE,
    P_REC_MODE,
    P_REC_NONNEG,
    P_REG_SCHEDULE,
    P_RLS_P0,
    P_TAU_LAMBDA,
    P_TEACHER,
    P_TMPL_NREG,
    P_UPDATE_D,
    P_W_CUTOFF,
    P_W_GEN,
    P_W_OWN,
    P_W_PRUNE,
    S_HIST,
    S_N_HIST,
    S_N_PRUNED,
    S_N_UPDATES,
    S_NUM_RFS,
    S_PREV_WIN,
    S_STEP,
    W_D2,
    W_DJ,
    W_DW,
    W_DX,
    W_EV,
    W_MDX,
    W_PX,
    W_RHO,
    W_SNEW,
    W_SOLD,
    W_TAU,
    W_V1,
    W_V2,
    W_V3,
    W_V4,
    W_V5,
    W_XN,
    W_XT,
    W_ZR,
)

_JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
# per-RF helpers are inlined into their callers: a call that passes arrays costs
# reference counting on each of them, which dominated the cost of an RF update
_HOT = {**_JIT, "inline": "always"}
# the activation scan may reassociate its sums (vectorised squared distances):
# no nnan/ninf, so comparisons with NaN/inf keep their meaning
_SCAN = {**_JIT, "fastmath": {"reassoc", "contract"}}

# status codes returned to Python
OK = 0
BAD_X = -1
BAD_Y = -2
BIG_X = -3
BIG_Y = -4

# Overflow guards (documented in docs/robustness.md). A sample whose normalised
# input or target exceeds VALUE_MAX in magnitude is refused (BIG_X / BIG_Y,
# nothing changed): the learning statistics hold products of up to about eight
# such values, which stay finite below 1e300 only for values below ~1e20.
VALUE_MAX = 1e20
# Every element of an RF's distance-metric factor M is kept within ±M_MAX
# (D = MᵀM ≤ M_MAX² on normalised inputs: an RF at least 1e-10 normalised units
# wide); the gradient step of §6 otherwise grows M without bound on data that
# an RF can fit ever more narrowly (many epochs on a small data set).
M_MAX = 1e10
# The inverse covariance P of an RFWR local model grows by 1/λ per update along
# directions the data do not excite; it is rescaled when its largest diagonal
# element exceeds RLS_P_MAX (far above any value learning produces; an overflow
# guard only, as p_max is for the recurrent weights).
RLS_P_MAX = 1e100


# ============================================================================ parameters
@njit(**_JIT)
def _prm_off_init_d(n):
    return N_PARAMS


@njit(**_JIT)
def _prm_off_norm_in(n):
    return N_PARAMS + 3 * n * n


@njit(**_JIT)
def _normalise_x(x, prm, n, out):
    """out = x / norm_in; returns False if x has a NaN or inf (out then undefined)."""
    o = _prm_off_norm_in(n)
    for i in range(n):
        v = x[i]
        if not math.isfinite(v):
            return False
        out[i] = v / prm[o + i]
    return True


# ============================================================================ workspace
# ============================================================================ activation
@njit(**_HOT)
def _kernel_w(q, kernel):
    """Kernel value for the squared distance q (Gaussian or bisquare, §1)."""
    if kernel == 0:
        # beyond q = 1400, exp(-q/2) is subnormal or 0: slow and irrelevant
        return math.exp(-0.5 * q) if q < 1400.0 else 0.0
    if q < 4.0:
        t = 1.0 - 0.25 * q
        return t * t
    return 0.0


@njit(**_JIT)
def _q_cut(cut, kernel):
    """The squared distance below which w > cut (w is decreasing in q)."""
    if kernel == 0:
        return -2.0 * math.log(cut) if cut > 0.0 else 1400.0
    return 4.0 * (1.0 - math.sqrt(cut))


@njit(**_SCAN)
def _active_set(F, G, S, prm, lay, ws, j, x, cut):
    """Activations of every RF of output j; the RFs with w > cut go to a list.

    Writes the indices (as floats) and activations of the active RFs to the
    workspace's active buffers (after its fixed part, capacity-sized) and
    returns (count, w_max, i_max, w_sec, i_sec) over all RFs. The scan works
    on the squared distance q (w is monotone in q), so the kernel is evaluated
    for the active RFs only, and it is a tight loop with no calls: per-RF
    work happens in a second pass over the short active list.
    """
    n = lay[L_N]
    kernel = int(prm[P_KERNEL])
    nrf = _n_rfs(F, G, S, j)
    ia = lay[L_WS]
    iw = ia + F.shape[1]
    qc = _q_cut(cut, kernel)
    qmin = math.inf
    imax = -1
    qsec = math.inf
    isec = -1
    na = 0
    diag = prm[P_DIAG] != 0.0
    om = lay[L_MM]
    for k in range(nrf):
        q = _rf_q(F, G, j, k, x, n, diag, om)
        if q < qsec:
            qmin, imax, qsec, isec = _track(q, k, qmin, imax, qsec, isec)
        if q < qc:
            ws[ia + na] = k
            ws[iw + na] = q
            na += 1
    for a in range(na):
        ws[iw + a] = _kernel_w(ws[iw + a], kernel)
    wmax = _kernel_w(qmin, kernel) if imax >= 0 else 0.0
    wsec = _kernel_w(qsec, kernel) if isec >= 0 else 0.0
    return na, wmax, imax, wsec, isec


@njit(**_HOT)
def _n_rfs(F, G, S, j):
    """The RF count of output j, bounded by the arrays' capacity: a reader that
    overlaps an update (other thread) may see a count of the grown arrays with
    the old ones; it then gets a wrong answer that it discards, never an
    out-of-bounds access."""
    nrf = int(S[j, S_NUM_RFS])
    cap = min(F.shape[1], G.shape[1])
    if nrf > cap:
        return cap
    return nrf if nrf > 0 else 0


@njit(**_HOT)
def _rf_q(F, G, j, k, x, n, diag, om):
    """Squared distance q = (x − c)ᵀD(x − c) of RF k of output j."""
    q = 0.0
    if diag:
        for i in range(n):
            d = x[i] - G[j, k, i]
            q += G[j, k, n + i] * d * d
    else:
        for i in range(n):
            acc = 0.0
            for b in range(i, n):
                acc += F[j, k, om + i * n + b] * (x[b] - G[j, k, b])
            q += acc * acc
    return q


@njit(**_HOT)
def _track(q, k, qmin, imax, qsec, isec):
    """Keep the two smallest squared distances (the two most active RFs)."""
    if q < qsec:
        if q < qmin:
            return q, k, qmin, imax
        return qmin, imax, q, k
    return qmin, imax, qsec, isec


@njit(**_JIT)
def _active_set_nv(F, G, S, prm, lay, ws, j, x, cut):
    """Neighbour search (rlwpr.md §4): the same result as _active_set, looking
    at the RFs near the previous step's winner only.

    Starts at the previous step's most active RF and widens along neighbour
    lists, breadth first, from the start and from every RF found active
    (``neighbour_margin`` > 0 also widens from RFs somewhat below the cut-off),
    until no new one appears. Falls back to the full scan when the start is
    not near (a jump in input space) or nothing active is found. w_max and
    w_sec are over the RFs evaluated, so a caller that needs the global
    maximum (RF creation) must confirm with a full scan.
    """
    nrf = _n_rfs(F, G, S, j)
    seed = int(S[j, S_PREV_WIN])
    if seed < 0 or seed >= nrf:
        return _active_set(F, G, S, prm, lay, ws, j, x, cut)
    n = lay[L_N]
    kernel = int(prm[P_KERNEL])
    diag = prm[P_DIAG] != 0.0
    om = lay[L_MM]
    onb = lay[L_NB]
    ia = lay[L_WS]
    iw = ia + F.shape[1]
    iq = iw + F.shape[1]
    iv = iq + F.shape[1]  # visit stamps: in the caller's scratch, so a search writes no state
    nbmax = lay[L_NB_MAX]
    qc = _q_cut(cut, kernel)
    qx = min(2.0 * qc, 1400.0) if kernel == 0 else 4.0
    qe = qc + prm[P_NB_MARGIN] * (qx - qc)  # widen from RFs with q < qe
    search = ws[ia - 1] + 1.0  # search counter: the last slot of the fixed scratch
    ws[ia - 1] = search
    ws[iv + seed] = search
    q = _rf_q(F, G, j, seed, x, n, diag, om)
    if not q < qx:
        return _active_set(F, G, S, prm, lay, ws, j, x, cut)
    qmin, imax, qsec, isec = q, seed, math.inf, -1
    na = 0
    if q < qc:
        ws[ia] = seed
        ws[iw] = q
        na = 1
    ws[iq] = seed
    nq = 1
    head = 0
    while head < nq:
        k = int(ws[iq + head])
        head += 1
        for t in range(min(int(G[j, k, lay[L_G_NNB]]), nbmax)):
            nb = int(G[j, k, onb + t])
            if nb < 0 or nb >= nrf or ws[iv + nb] == search:
                continue
            ws[iv + nb] = search
            q = _rf_q(F, G, j, nb, x, n, diag, om)
            qmin, imax, qsec, isec = _track(q, nb, qmin, imax, qsec, isec)
            if q < qc:
                ws[ia + na] = nb
                ws[iw + na] = q
                na += 1
            if q < qe:
                ws[iq + nq] = nb
                nq += 1
    if na == 0:  # nothing active near the start: look everywhere
        return _active_set(F, G, S, prm, lay, ws, j, x, cut)
    for a in range(na):
        ws[iw + a] = _kernel_w(ws[iw + a], kernel)
    wmax = _kernel_w(qmin, kernel)
    wsec = _kernel_w(qsec, kernel) if isec >= 0 else 0.0
    return na, wmax, imax, wsec, isec


@njit(**_JIT)
def _find_active(F, G, S, prm, lay, ws, j, x, cut, nv):
    """The active RFs of output j: neighbour search if enabled (and nv), else full scan.

    The search also needs G rows wide enough for the layout's neighbour fields: a
    reader overlapping ``set_lookup`` (another thread) may see the new lookup
    flag with the old arrays, and then scans."""
    if nv and prm[P_LOOKUP] != 0.0 and lay[L_NB_MAX] > 0 and G.shape[2] >= lay[L_GW]:
        return _active_set_nv(F, G, S, prm, lay, ws, j, x, cut)
    return _active_set(F, G, S, prm, lay, ws, j, x, cut)


@njit(**_HOT)
def _nb_add(G, lay, j, a, b, strength):
    """Put b in a's neighbour list (or raise its strength); a full list drops its
    weakest link for a stronger one."""
    onb, onw, nbmax = lay[L_NB], lay[L_NBW], lay[L_NB_MAX]
    nn = int(G[j, a, lay[L_G_NNB]])
    weakest = -1
    wv = math.inf
    for t in range(nn):
        if G[j, a, onb + t] == b:
            if strength > G[j, a, onw + t]:
                G[j, a, onw + t] = strength
            return
        if G[j, a, onw + t] < wv:
            wv = G[j, a, onw + t]
            weakest = t
    if nn < nbmax:
        G[j, a, onb + nn] = b
        G[j, a, onw + nn] = strength
        G[j, a, lay[L_G_NNB]] = nn + 1
    elif strength > wv:
        G[j, a, onb + weakest] = b
        G[j, a, onw + weakest] = strength


@njit(**_JIT)
def _link_active(G, lay, ws, j, hub, na):
    """Link the hub RF with every other RF of the active list (both directions),
    with strength min(w_hub, w_other): RFs active together are neighbours."""
    ia = lay[L_WS]
    iw = ia + G.shape[1]
    wh = 0.0
    for a in range(na):
        if int(ws[ia + a]) == hub:
            wh = ws[iw + a]
    for a in range(na):
        k = int(ws[ia + a])
        if k == hub:
            continue
        s = min(wh, ws[iw + a])
        _nb_add(G, lay, j, hub, k, s)
        _nb_add(G, lay, j, k, hub, s)


@njit(**_JIT)
def _link_new(F, G, S, prm, lay, j, k, x):
    """A new RF k (centred at x) neighbours every RF it may be active together
    with: a full pass, once per RF."""
    n = lay[L_N]
    kernel = int(prm[P_KERNEL])
    diag = prm[P_DIAG] != 0.0
    om = lay[L_MM]
    qc = _q_cut(prm[P_W_CUTOFF], kernel)
    # two RFs can be active at the same input when each reaches the other's
    # centre with q < 4 qc (equal spheres: centres closer than two cut-off radii)
    qx = min(4.0 * qc, 1400.0) if kernel == 0 else 16.0
    for a in range(int(S[j, S_NUM_RFS])):
        if a == k:
            continue
        q1 = _rf_q(F, G, j, a, x, n, diag, om)  # RF a at the new centre
        q2 = _rf_q(F, G, j, k, G[j, a], n, diag, om)  # the new RF at a's centre
        q = min(q1, q2)
        if q < qx:
            s = _kernel_w(q, kernel)
            _nb_add(G, lay, j, k, a, s)
            _nb_add(G, lay, j, a, k, s)


@njit(**_JIT)
def _nb_forget(G, S, lay, j, k, last):
    """Before RF k is deleted and RF `last` moves into its slot: drop k from
    every neighbour list and rename `last` to k. Lists need not be symmetric
    (a full list drops its weakest link), so every list is checked: O(K·lists),
    paid only when an RF is pruned."""
    onb, onw = lay[L_NB], lay[L_NBW]
    for a in range(int(S[j, S_NUM_RFS])):
        nn = int(G[j, a, lay[L_G_NNB]])
        u = 0
        while u < nn:
            if G[j, a, onb + u] == k:
                G[j, a, onb + u] = G[j, a, onb + nn - 1]
                G[j, a, onw + u] = G[j, a, onw + nn - 1]
                nn -= 1
                G[j, a, lay[L_G_NNB]] = nn
                continue
            u += 1
    if last != k:
        for a in range(int(S[j, S_NUM_RFS])):
            for u in range(int(G[j, a, lay[L_G_NNB]])):
                if G[j, a, onb + u] == last:
                    G[j, a, onb + u] = k


# ============================================================================ PLS local model
@njit(**_HOT)
def _pls_project(row, lay, z, n, R, zres, s, mask_last):
    """Projection recursion (§4b): s_i = u_iᵀ z_i, z_{i+1} = z_i - p_i s_i.

    Keeps every residual input z_i in zres (rows). If mask_last, s_R = 0 while
    the newest projection has too little data (n_data[R] <= 2n), as in §4d/§7.
    """
    ou, op = lay[L_U], lay[L_P]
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
    if mask_last and row[lay[L_N_DATA] + R - 1] <= 2.0 * n:
        s[R - 1] = 0.0


@njit(**_HOT)
def _pls_fit(row, lay, prm, x, y, w, n, ws):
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
        lay[W_ZR], lay[W_SOLD], lay[W_SNEW], lay[W_EV], lay[W_TAU], lay[W_V1])
    R = int(row[F_NREG])
    olam, osw, omx, ovx = lay[L_LAMBDA], lay[L_SUM_W], lay[L_MEAN_X], lay[L_VAR_X]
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
    _pls_project(row, lay, z, n, R, zres, s, False)
    obeta = lay[L_BETA]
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
    osxy, ossx, osss2, ossy = lay[L_SXY], lay[L_SSX], lay[L_SSS2], lay[L_SSYRES]
    ou, op = lay[L_U], lay[L_P]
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
    _pls_project(row, lay, z, n, R, zres, sn, False)
    ond, oe2 = lay[L_N_DATA], lay[L_SUM_ECV2]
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
def _enough_data(row, lay, i):
    """ok_i of §6: n_data[i]·(1 − lambda[0]) > 0.1 (lambda[0] for every i, as in C)."""
    return row[lay[L_N_DATA] + i] * (1.0 - row[lay[L_LAMBDA]]) > 0.1


@njit(**_HOT)
def _pls_dm_terms(row, lay, w, e_cv, e_fit, want_second, ws):
    """Quantities of §6 that depend on the local model (PLS form).

    Returns (ok, h, W, E, dJ1/dw, d²J1/dw²), computed in the C library's order
    of operations. Uses s_new of every projection (none masked).
    """
    s_new, v2 = lay[W_SNEW], lay[W_V2]
    n = lay[L_N]
    R = int(row[F_NREG])
    ond, osss2, oh, orr, oe2 = lay[L_N_DATA], lay[L_SSS2], lay[L_H], lay[L_R], lay[L_SUM_ECV2]
    if not _enough_data(row, lay, 0):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    s = ws[s_new:s_new + n]
    ps = ws[v2:v2 + n]
    h = 0.0
    for i in range(R):
        if _enough_data(row, lay, i):
            h += s[i] * s[i] / row[osss2 + i]
    h *= w
    W = row[lay[L_SUM_W]]  # already discounted in _pls_fit
    if R == 1 or row[ond + R - 1] > 2.0 * n:
        E = row[oe2 + R - 1]
    else:
        E = row[oe2 + R - 2]
    e_cv2 = e_cv * e_cv
    dj1 = -E / W + e_cv2
    spse = 0.0
    for i in range(R):
        if _enough_data(row, lay, i):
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


@njit(**_HOT)
def _pls_traces(row, lay, w, e_cv, h, T, ws):
    """Memory traces H, r of the leave-one-out gradient (§6, last bullet).

    No clamp on 1 − h: with forgetting, h can exceed 1, and the C library
    uses the (then negative) factor as it is.
    """
    s = ws[lay[W_SNEW]:]
    R = int(row[F_NREG])
    olam, oh, orr = lay[L_LAMBDA], lay[L_H], lay[L_R]
    c1 = w / (1.0 - h)
    c2 = w * w * (e_cv * e_cv) / (1.0 - h)
    for i in range(R):
        if _enough_data(row, lay, i):
            lam = row[olam + i]
            row[oh + i] = lam * row[oh + i] + c1 * s[i] * e_cv * T
            row[orr + i] = lam * row[orr + i] + c2 * s[i] * s[i] * T


@njit(**_HOT)
def _pls_add_projection(row, lay, prm, n):
    """§5: append projection R+1 when the last one paid off enough."""
    R = int(row[F_NREG])
    if R >= n or R < 2 or prm[P_ADD_PROJ] == 0.0:
        return
    oe2, osw, ond, olam = lay[L_SUM_ECV2], lay[L_SUM_W], lay[L_N_DATA], lay[L_LAMBDA]
    mse_r = row[oe2 + R - 1] / row[osw + R - 1] + 1e-10
    mse_p = row[oe2 + R - 2] / row[osw + R - 2] + 1e-10
    if (mse_r < prm[P_ADD_THRESHOLD] * mse_p and row[ond + R - 1] > 0.99 * row[ond]
            and row[ond + R - 1] * (1.0 - row[olam + R - 1]) > 0.5):
        i = R
        base = i * n
        for a in range(n):
            row[lay[L_U] + base + a] = 0.0
            row[lay[L_P] + base + a] = 0.0
            row[lay[L_SXY] + base + a] = 0.0
            row[lay[L_SSX] + base + a] = 0.0
        row[lay[L_U] + base + i] = 1.0
        row[lay[L_P] + base + i] = 1.0
        row[lay[L_BETA] + i] = 0.0
        row[lay[L_SSYRES] + i] = 0.0
        row[lay[L_H] + i] = 0.0
        row[lay[L_R] + i] = 0.0
        row[oe2 + i] = 0.0
        row[ond + i] = 0.0
        row[lay[L_SSS2] + i] = prm[P_INIT_S2]
        row[osw + i] = 1e-10
        row[olam + i] = prm[P_INIT_LAMBDA]
        row[F_SSP] = 0.0
        row[F_NREG] = R + 1


# ============================================================================ RLS local model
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
def _bound_diagonal(row, off, k, bound):
    """Scale the k×k matrix row[off:off + k²] so that its largest diagonal element
    is at most ``bound`` (a numerical guard on an RLS inverse covariance)."""
    big = 0.0
    for a in range(k):
        v = row[off + a * k + a]
        if v > big:
            big = v
    if big > bound:
        f = bound / big
        for a in range(k * k):
            row[off + a] *= f


@njit(**_HOT)
def _rls_bound(row, lay, n):
    """Overflow guard on P (see RLS_P_MAX)."""
    _bound_diagonal(row, lay[L_PF], n + 1, RLS_P_MAX)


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


# ============================================================================ distance metric
@njit(**_HOT)
def _dm_update(row, g, lay, prm, x, w, h, W, E, dj1, d2j1, ws):
    """Gradient step on M (§6) shared by every local-model type; returns T.

    dj1, d2j1: first and second derivative of the local model's leave-one-out
    cost J1 with respect to w. The penalty J2 = γ Σ D_ij², γ = penalty/n.
    """
    odx, omdx, odj, odw, od2 = lay[W_DX], lay[W_MDX], lay[W_DJ], lay[W_DW], lay[W_D2]
    n = lay[L_N]
    diag = prm[P_DIAG] != 0.0
    meta = prm[P_META] != 0.0
    om, od, oal, ob, ohm = lay[L_MM], lay[L_DD], lay[L_ALPHA], lay[L_B], lay[L_HM]
    gam = prm[P_PENALTY] / n
    kernel = int(prm[P_KERNEL])
    T = row[F_SUM_E2] / (E + 1e-10)
    T = T * T
    T = T * T
    if T > 1.0:
        T = 1.0
    if kernel == 0:
        dwdq = -0.5 * w
        d2wdq2 = 0.25 * w
    else:
        dwdq = -0.5 * math.sqrt(w)
        d2wdq2 = 0.125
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
    _metric_from_m(row, g, lay, n, diag)
    return T


@njit(**_HOT)
def _metric_from_m(row, g, lay, n, diag):
    """D = MᵀM, and the diagonal of D into the RF's hot row."""
    om, od = lay[L_MM], lay[L_DD]
    if diag:
        for a in range(n):
            v = row[om + a * n + a]
            row[od + a * n + a] = v * v
            g[n + a] = v * v
    else:
        for a in range(n):
            for b in range(a, n):
                acc = 0.0
                for c in range(0, min(a, b) + 1):
                    acc += row[om + c * n + a] * row[om + c * n + b]
                row[od + a * n + b] = acc
                row[od + b * n + a] = acc
            g[n + a] = row[od + a * n + a]


# ============================================================================ recurrence
# The recurrent term of RF k (rlwpr.md §1-3 as changed by docs/rlwpr-e1.md):
#
#     ŷ_k = f_k(x) + g_k·β_recᵀ ρ̃_k,   ρ̃_k = ρ_k − μ_ρ,k − Γ_k s_k(x),
#
# f_k the LWPR local model (learns the target y itself), ρ_k the raw previous
# outputs, μ_ρ their weighted mean and Γ_k s_k(x) their regression on the RF's
# own PLS projections s_k (the same projections f_k uses). ρ̃ is the part of the
# history that the local input cannot explain, so the joint least-squares fit of
# y on [s, ρ] splits (Frisch-Waugh-Lovell) into f_k (on y) and β_rec (RLS of the
# residual y − f_k on ρ̃): the recurrent term cannot cancel the local model. The
# gate g_k is 1 only while the recurrent term lowers the RF's (forgetting-
# discounted) error below that of f_k alone; otherwise the RF is plain LWPR.
@njit(**_HOT)
def _rec_state(row, S, lay, prm, j, m, step, teacher):
    """Resolve the recurrent input rho (raw outputs) of one RF for this step (rlwpr.md §1).

    local: the RF's own last m outputs; an RF not evaluated at the previous
    step takes the network's previous outputs instead. global: always the
    network's outputs. teacher forcing: the previous targets. Entries of the
    history not yet seen since reset are 0.
    """
    orho = lay[L_RHO]
    nh = int(S[j, S_N_HIST])
    if teacher or prm[P_REC_MODE] != 0.0 or row[F_LAST] != step - 1.0:
        off = S_HIST + (m if teacher else 0)
        for i in range(m):
            row[orho + i] = S[j, off + i] if i < nh else 0.0


@njit(**_HOT)
def _rec_resolve(row, S, lay, prm, j, m, step, buf, bo):
    """rho as _rec_state would resolve it (prediction without advancing), into buf[bo:]."""
    orho = lay[L_RHO]
    if prm[P_REC_MODE] != 0.0 or row[F_LAST] != step - 1.0:
        nh = int(S[j, S_N_HIST])
        for i in range(m):
            buf[bo + i] = S[j, S_HIST + i] if i < nh else 0.0
    else:
        for i in range(m):
            buf[bo + i] = row[orho + i]


@njit(**_HOT)
def _rec_resid(row, lay, m, R, s, rho, ro, out, oo):
    """ρ̃ = ρ − μ_ρ − Γ s (the history's part not explained by the local input), into out[oo:].

    R: number of projections in s (0 for the RLS local model: centring only).
    """
    omr, og = lay[L_MRHO], lay[L_GRHO]
    for i in range(m):
        v = rho[ro + i] - row[omr + i]
        for r in range(R):
            v -= row[og + r * m + i] * s[r]
        out[oo + i] = v


@njit(**_HOT)
def _rec_term(row, lay, m, R, s, rho, ro):
    """g·β_recᵀρ̃ of one RF (0 while the gate is closed)."""
    if row[F_GATE] == 0.0:
        return 0.0
    ob, omr, og = lay[L_BREC], lay[L_MRHO], lay[L_GRHO]
    acc = 0.0
    for i in range(m):
        v = rho[ro + i] - row[omr + i]
        for r in range(R):
            v -= row[og + r * m + i] * s[r]
        acc += row[ob + i] * v
    return acc


@njit(**_HOT)
def _rec_stats(row, lay, m, R, w, s):
    """Update μ_ρ and Γ (the regression of ρ on the projections s, PLS-style:
    one univariate regression per projection on the residual of the previous
    ones, with the local model's own forgetting, sums and SSs2). Call after
    _pls_fit (which updated SSs2 with these s) and before the §4h bookkeeping."""
    olam, osw, omr, og, osr, oss2 = (lay[L_LAMBDA], lay[L_SUM_W], lay[L_MRHO], lay[L_GRHO],
                                     lay[L_SRHO], lay[L_SSS2])
    lam0 = row[olam]
    wl = row[osw] * lam0
    inv = 1.0 / (wl + w)
    orho = lay[L_RHO]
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


@njit(**_HOT)
def _rec_stats_rls(row, lay, m, n, w, ws):
    """RLS local model: Γ_i, the regression of ρ_i on x̃ = [x − c; 1], takes the same
    RLS step as the local model's coefficients (the new P x̃ that _rls_fit left in
    the workspace), so that ρ̃ is orthogonal to x̃ in the RF's weighted statistics."""
    og, orho = lay[L_GRHO], lay[L_RHO]
    n1 = n + 1
    xt = ws[lay[W_XT]:lay[W_XT] + n1]
    px = ws[lay[W_PX]:lay[W_PX] + n1]
    for i in range(m):
        e = row[orho + i]
        for a in range(n1):
            e -= row[og + a * m + i] * xt[a]
        for a in range(n1):
            row[og + a * m + i] += w * px[a] * e


@njit(**_HOT)
def _rec_learn(row, lay, prm, w, e_ff, m, R, s, ws):
    """Recurrent part of one RF update (before the local model learns y).

    e_ff = y − f_old(x): the feed-forward part's error with its old parameters.
    Residualises ρ with the old μ_ρ, Γ (ρ̃ into the scratch), learns β_rec by
    the paper's RLS with forgetting and regularisation on (ρ̃, e_ff), and updates
    the gate's error sums.
    """
    ot = lay[W_RHO]
    _rec_resid(row, lay, m, R, s, row, lay[L_RHO], ws, ot + m)
    ob = lay[L_BREC]
    pred = 0.0
    for i in range(m):
        pred += row[ob + i] * ws[ot + m + i]
    e_rec = e_ff - pred
    lam = prm[P_LAMBDA_REC]
    row[F_SSE_FF] = lam * row[F_SSE_FF] + w * e_ff * e_ff
    row[F_SSE_REC] = lam * row[F_SSE_REC] + w * e_rec * e_rec
    _rec_rls(row, lay, prm, w, e_rec, m, ws, ws, ot + m)
    gm = prm[P_REC_GATE]
    row[F_GATE] = 1.0 if (gm < 0.0 or row[F_SSE_REC] < (1.0 - gm) * row[F_SSE_FF]) else 0.0


@njit(**_HOT)
def _rec_prefit(row, g, lay, prm, x, y, w, n, m, lm, ws):
    """Before the local model's update: its prediction f_old(x) with the old
    parameters, then the recurrent part's learning step (_rec_learn). Returns
    the number of regressors the residualisation uses (RLS: the n + 1 of x̃)."""
    if lm == LM_PLS:
        R = int(row[F_NREG])
        omx = lay[L_MEAN_X]
        z = ws[lay[W_V4]:lay[W_V4] + n]
        sp = ws[lay[W_V5]:lay[W_V5] + n]
        for a in range(n):
            z[a] = x[a] - row[omx + a]
        zres = ws[lay[W_ZR]:lay[W_ZR] + (n + 1) * n]
        _pls_project(row, lay, z, n, R, zres, sp, True)
        f = row[F_BETA0]
        ob = lay[L_BETA]
        for i in range(R):
            f += row[ob + i] * sp[i]
    else:  # RLS: the residualisation regresses rho on x̃ = [x − c; 1] with the same P
        R = n + 1
        sp = ws[lay[W_XT]:lay[W_XT] + n + 1]
        obf = lay[L_BF]
        f = row[obf + n]
        for a in range(n):
            sp[a] = x[a] - g[a]
            f += row[obf + a] * sp[a]
        sp[n] = 1.0
    _rec_learn(row, lay, prm, w, y - f, m, R, sp, ws)
    return R


@njit(**_HOT)
def _rec_rls(row, lay, prm, w, e_cv, m, ws, phi, po):
    """RLS with forgetting on the recurrent weights, regressor phi[po:po+m], then
    the regulariser (rlwpr.md §2-3)."""
    ot = lay[W_RHO]
    ob, op = lay[L_BREC], lay[L_PREC]
    lam = prm[P_LAMBDA_REC]
    pr = ws[ot:ot + m]
    rpr = 0.0
    rr = 0.0
    for a in range(m):
        acc = 0.0
        for b in range(m):
            acc += row[op + a * m + b] * phi[po + b]
        pr[a] = acc
        rpr += acc * phi[po + a]
        rr += phi[po + a] * phi[po + a]
    den = lam / w + rpr
    for a in range(m):
        k = pr[a] / den
        row[ob + a] += k * e_cv
    il = 1.0 / lam
    for a in range(m):
        ka = pr[a] / den
        for b in range(m):
            row[op + a * m + b] = (row[op + a * m + b] - ka * pr[b]) * il
    # regulariser: virtual data gamma_i = sqrt(alpha) * Delta * e_i (eqs. 13-16)
    alpha = prm[P_ALPHA_REG]
    row[F_TR] = lam * row[F_TR] + w * rr
    row[F_SW] = lam * row[F_SW] + w
    if alpha > 0.0 and row[F_SW] > 0.0:
        d2 = row[F_TR] / (m * row[F_SW])
        g2 = alpha * d2
        if prm[P_REG_SCHEDULE] == 0.0:
            for i in range(m):
                _rank_one_virtual(row, op, m, i, lam * w * g2, pr)
        else:
            i = int(row[F_REGI]) % m
            _rank_one_virtual(row, op, m, i, lam * w * g2 * m, pr)
            row[F_REGI] = (i + 1) % m
    _symmetrise(row, op, m)
    # numerical guard (not the regulariser): keep the largest diagonal element bounded
    _bound_diagonal(row, op, m, prm[P_PREC_MAX])
    if prm[P_REC_NONNEG] != 0.0:  # optional: no sign-alternating (oscillating) recurrence
        for a in range(m):
            if row[ob + a] < 0.0:
                row[ob + a] = 0.0
    # stability guard: sum |beta_rec| < gain_max keeps the local recurrence stable
    gmax = prm[P_REC_GAIN_MAX]
    if gmax > 0.0:
        sa = 0.0
        for a in range(m):
            sa += abs(row[ob + a])
        if sa > gmax:
            f = gmax / sa
            for a in range(m):
                row[ob + a] *= f


@njit(**_HOT)
def _symmetrise(row, op, m):
    """Average P with its transpose: RLS updates lose symmetry to rounding, and
    with forgetting (1/λ per step) the antisymmetric part grows without bound."""
    for a in range(m):
        for b in range(a + 1, m):
            v = 0.5 * (row[op + a * m + b] + row[op + b * m + a])
            row[op + a * m + b] = v
            row[op + b * m + a] = v


@njit(**_HOT)
def _rank_one_virtual(row, op, m, i, c, tmp):
    """P ← P − c·P e_i e_iᵀ P / (1 + c·P_ii): one virtual sample along e_i, O(m²)."""
    if c <= 0.0:
        return
    for a in range(m):
        tmp[a] = row[op + a * m + i]
    den = 1.0 + c * tmp[i]
    f = c / den
    for a in range(m):
        for b in range(m):
            row[op + a * m + b] -= f * tmp[a] * tmp[b]


@njit(**_HOT)
def _rec_advance(row, lay, prm, m, y_local, step, w):
    """Shift the RF's own (raw) output into its recurrent state.

    An RF whose activation w is below w_own_history keeps the output, but is
    marked as not evaluated, so that next step it takes the network's output
    as its history (its own output far from its centre is an extrapolation).
    """
    orho = lay[L_RHO]
    for i in range(m - 1, 0, -1):
        row[orho + i] = row[orho + i - 1]
    row[orho] = y_local
    row[F_LAST] = step if w >= prm[P_W_OWN] else -10.0


@njit(**_JIT)
def _hist_push(S, j, m, yhat, target):
    """Push the network output (and target) into the sub-model's history."""
    for i in range(m - 1, 0, -1):
        S[j, S_HIST + i] = S[j, S_HIST + i - 1]
        S[j, S_HIST + m + i] = S[j, S_HIST + m + i - 1]
    S[j, S_HIST] = yhat
    S[j, S_HIST + m] = target
    if S[j, S_N_HIST] < m:
        S[j, S_N_HIST] += 1.0


# ============================================================================ RF life cycle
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


# ============================================================================ update
@njit(**_JIT)
def _update_output(F, G, S, prm, lay, ws, j, x, y):
    """One update of sub-model j with normalised (x, y) (§4). Returns the
    prediction made while learning (normalised; 0 where no RF is trustworthy)."""
    n = lay[L_N]
    m = lay[L_M]
    lm = lay[L_LM]
    cut = prm[P_W_CUTOFF]
    upd_d = prm[P_UPDATE_D] != 0.0
    want2 = prm[P_META] != 0.0
    teacher = prm[P_TEACHER] != 0.0
    nrf = int(S[j, S_NUM_RFS])
    step = S[j, S_STEP]
    wmax = 0.0
    imax = -1
    wsec = 0.0
    isec = -1
    sw = 0.0
    swy = 0.0
    olam, ond = lay[L_LAMBDA], lay[L_N_DATA]
    tau = prm[P_TAU_LAMBDA]
    fin = prm[P_FINAL_LAMBDA] * (1.0 - tau)
    nv = prm[P_LOOKUP] != 0.0
    wgen = prm[P_W_GEN]
    na, wmax, imax, wsec, isec = _find_active(F, G, S, prm, lay, ws, j, x, cut, True)
    cap = prm[P_MAX_RFS]
    can_create = cap <= 0.0 or S[j, S_NUM_RFS] < cap
    if nv and wmax <= wgen and can_create:  # creating an RF needs the global w_max: confirm
        na, wmax, imax, wsec, isec = _active_set(F, G, S, prm, lay, ws, j, x, cut)
    if nv and imax >= 0 and wmax > cut:
        _link_active(G, lay, ws, j, imax, na)
    ia = lay[L_WS]
    iw = ia + F.shape[1]
    for q in range(na):
        k = int(ws[ia + q])
        w = ws[iw + q]
        row = F[j, k]
        g = G[j, k]
        row[F_W] = w
        Rr = 0
        if m > 0:
            _rec_state(row, S, lay, prm, j, m, step, teacher)
            Rr = _rec_prefit(row, g, lay, prm, x, y, w, n, m, lm, ws)
        if lm == LM_PLS:
            yfit, e_cv, e_fit = _pls_fit(row, lay, prm, x, y, w, n, ws)
        else:
            yfit, e_cv, e_fit = _rls_fit(row, g, lay, x, y, w, n, ws)
            _rls_bound(row, lay, n)
        if m > 0:
            if lm == LM_PLS:
                so = lay[W_SOLD]
                _rec_stats(row, lay, m, Rr, w, ws[so:so + n])
                sn = lay[W_SNEW]
                # s_new holds every projection (the metric update needs them all); as in
                # prediction, an immature newest projection takes no part (s_R = 0)
                Rm = Rr - 1 if row[lay[L_N_DATA] + Rr - 1] <= 2.0 * n else Rr
                yfit += _rec_term(row, lay, m, Rm, ws[sn:sn + n], row, lay[L_RHO])
            else:
                _rec_stats_rls(row, lay, m, n, w, ws)
                xo = lay[W_XT]
                yfit += _rec_term(row, lay, m, Rr, ws[xo:xo + n + 1], row, lay[L_RHO])
        if upd_d:
            if lm == LM_PLS:
                ok, h, W, E, dj1, d2j1 = _pls_dm_terms(row, lay, w, e_cv, e_fit, want2, ws)
            else:
                ok, h, W, E, dj1, d2j1 = _rls_dm_terms(row, lay, w, e_cv, e_fit, want2, ws)
            if ok:
                T = _dm_update(row, g, lay, prm, x, w, h, W, E, dj1, d2j1, ws)
                if lm == LM_PLS:
                    _pls_traces(row, lay, w, e_cv, h, T, ws)
                else:
                    _rls_traces(row, lay, w, e_cv, h, T, ws)
        if lm == LM_PLS:
            _pls_add_projection(row, lay, prm, n)
        # 4h. forgetting bookkeeping (sum_w was discounted in the fit already),
        # for every projection, including one just added
        R = int(row[F_NREG])
        for i in range(R):
            lam = row[olam + i]
            row[ond + i] = row[ond + i] * lam + 1.0
            row[olam + i] = tau * lam + fin
        row[F_NSEEN] += 1.0
        if m > 0:
            _rec_advance(row, lay, prm, m, yfit, step, w)
        if row[F_TRUST] != 0.0:
            sw += w
            swy += w * yfit
    # after the loop: create or prune
    S[j, S_PREV_WIN] = imax if wmax > cut else -1.0
    if wmax <= wgen:
        if can_create:
            tmpl = -1
            if imax >= 0 and wmax > 0.1 * wgen and F[j, imax, F_TRUST] != 0.0:
                tmpl = imax
            _init_rf(F, G, S, lay, prm, j, nrf, x, y, tmpl)
            if nv:
                _link_new(F, G, S, prm, lay, j, nrf, x)
            S[j, S_PREV_WIN] = nrf
    elif wsec > prm[P_W_PRUNE]:
        ta = _trace_d(F[j, imax], lay, n)
        tb = _trace_d(F[j, isec], lay, n)
        if prm[P_PRUNE_MODE] == 0.0:  # "narrower" (papers): the larger trace(D) goes
            victim = imax if ta > tb else isec
        else:  # "wider" (C library): the most active RF only if strictly wider
            victim = imax if ta < tb else isec
        _delete_rf(F, G, S, lay, prm, j, victim)
    yhat = swy / sw if sw > 0.0 else 0.0
    S[j, S_N_UPDATES] += 1.0
    if m > 0:
        _hist_push(S, j, m, yhat, y)
        S[j, S_STEP] = step + 1.0
    return yhat


@njit(**_JIT)
def update(F, G, S, prm, lay, ws, x, y, out):
    """One update of every output with one sample (x: n, y: n_out; user units).

    Validates first and changes nothing on bad input: returns BAD_X / BAD_Y.
    Otherwise writes the predictions made while learning (user units) to out
    and returns the largest RF count over outputs (the caller grows capacity).
    """
    n = lay[L_N]
    nout = lay[L_NOUT]
    xn = ws[lay[W_XN]:lay[W_XN] + n]
    if not _normalise_x(x, prm, n, xn):
        return BAD_X
    for i in range(n):
        if not abs(xn[i]) <= VALUE_MAX:
            return BIG_X
    ono = _prm_off_norm_in(n) + n
    for j in range(nout):
        if not math.isfinite(y[j]):
            return BAD_Y
        if not abs(y[j] / prm[ono + j]) <= VALUE_MAX:
            return BIG_Y
    biggest = 0
    for j in range(nout):
        no = prm[ono + j]
        out[j] = no * _update_output(F, G, S, prm, lay, ws, j, xn, y[j] / no)
        c = int(S[j, S_NUM_RFS])
        if c > biggest:
            biggest = c
    return biggest


@njit(**_JIT)
def update_batch(F, G, S, prm, lay, ws, X, Y, start, out, cap):
    """Update with rows start.. of (X, Y) in order, until done or a sub-model
    reaches the capacity cap (the caller then grows and calls again).

    Input must have been validated by the caller. Returns the next row index.
    """
    N = X.shape[0]
    i = start
    while i < N:
        r = update(F, G, S, prm, lay, ws, X[i], Y[i], out[i])
        i += 1
        if r >= cap:
            break
    return i


# ============================================================================ prediction
@njit(**_JIT)
def _predict_output(F, G, S, prm, lay, ws, j, x, cutoff, advance, want_conf, nv):
    """Prediction of sub-model j at normalised x (§7). Returns (yhat, conf, sum_w).

    advance (recurrent models): resolve and advance every evaluated RF's
    recurrent state and the network history, i.e. move time one step; without
    it, the recurrent inputs are resolved the same way but nothing is stored.
    nv: the neighbour search may be used (it records the winner for the next
    step); False for read-only callers (parallel batches).
    """
    n = lay[L_N]
    m = lay[L_M]
    lm = lay[L_LM]
    step = S[j, S_STEP]
    osss2 = lay[L_SSS2]
    zres = ws[lay[W_ZR]:lay[W_ZR] + (n + 1) * n]
    s = ws[lay[W_SNEW]:lay[W_SNEW] + n]
    z = ws[lay[W_V1]:lay[W_V1] + n]
    sw = 0.0
    swy = 0.0
    swy2 = 0.0
    sws2 = 0.0
    na, wmax, imax, _, _ = _find_active(F, G, S, prm, lay, ws, j, x, cutoff, nv)
    if advance and nv and prm[P_LOOKUP] != 0.0:  # a read-only prediction writes nothing
        S[j, S_PREV_WIN] = imax if wmax > cutoff else -1.0
    ia = lay[L_WS]
    iw = ia + F.shape[1]
    for q in range(na):
        k = int(ws[ia + q])
        w = ws[iw + q]
        row = F[j, k]
        g = G[j, k]
        trust = row[F_TRUST] != 0.0
        if not (trust or (advance and m > 0)):
            continue
        R = int(row[F_NREG])
        if R > n:  # bounded as _n_rfs (a reader overlapping an update)
            R = n
        elif R < 1:
            R = 1
        ssum = 0.0
        if lm == LM_PLS:
            omx = lay[L_MEAN_X]
            for a in range(n):
                z[a] = x[a] - row[omx + a]
            _pls_project(row, lay, z, n, R, zres, s, True)
            yk = row[F_BETA0]
            ob = lay[L_BETA]
            for i in range(R):
                yk += row[ob + i] * s[i]
                ssum += s[i] * s[i] / row[osss2 + i]
        else:
            n1 = n + 1
            obf, opf = lay[L_BF], lay[L_PF]
            yk = row[obf + n]
            xt = ws[lay[W_XT]:lay[W_XT] + n1]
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
        if m > 0:
            Rr = R
            sr = s
            if lm != LM_PLS:
                Rr = n + 1
                sr = ws[lay[W_XT]:lay[W_XT] + n + 1]
            if advance:
                _rec_state(row, S, lay, prm, j, m, step, False)
                yk += _rec_term(row, lay, m, Rr, sr, row, lay[L_RHO])
                _rec_advance(row, lay, prm, m, yk, step, w)
            else:
                ob = lay[W_RHO]
                _rec_resolve(row, S, lay, prm, j, m, step, ws, ob)
                yk += _rec_term(row, lay, m, Rr, sr, ws, ob)
        if not trust:
            continue
        sw += w
        swy += w * yk
        if want_conf:
            # the statistics of the last projection taking part (C library)
            R1 = R - 1
            if lm == LM_PLS and R1 > 0 and row[lay[L_N_DATA] + R1] <= 2.0 * n:
                R1 -= 1
            s2 = row[lay[L_SUM_ECV2] + R1] / (row[lay[L_SUM_W] + R1] - row[F_SSP]) * (
                1.0 + w * ssum)
            sws2 += w * s2
            swy2 += w * yk * yk
    yhat = swy / sw if sw > 0.0 else 0.0
    conf = math.inf
    if want_conf and sw > 0.0:
        conf = math.sqrt(abs(sws2 + swy2 - sw * yhat * yhat)) / sw
    if advance and m > 0:
        _hist_push(S, j, m, yhat, S[j, S_HIST + m])
        S[j, S_STEP] = step + 1.0
    return yhat, conf, sw


@njit(**_JIT)
def predict_one(F, G, S, prm, lay, ws, x, cutoff, advance, want_conf, out, conf):
    """Predict every output at one input (user units); BAD_X on NaN/inf."""
    return _predict_one(F, G, S, prm, lay, ws, x, cutoff, advance, want_conf, out, conf, True)


@njit(**_JIT)
def _predict_one(F, G, S, prm, lay, ws, x, cutoff, advance, want_conf, out, conf, nv):
    n = lay[L_N]
    nout = lay[L_NOUT]
    xn = ws[lay[W_XN]:lay[W_XN] + n]
    if not _normalise_x(x, prm, n, xn):
        return BAD_X
    ono = _prm_off_norm_in(n) + n
    for j in range(nout):
        no = prm[ono + j]
        yh, cf, _ = _predict_output(F, G, S, prm, lay, ws, j, xn, cutoff, advance, want_conf,
                                    nv)
        out[j] = no * yh
        conf[j] = no * cf
    return OK


@njit(**_JIT)
def predict_batch(F, G, S, prm, lay, ws, X, cutoff, advance, want_conf, out, conf):
    """Predict every row of X (validated by the caller), in order."""
    for i in range(X.shape[0]):
        predict_one(F, G, S, prm, lay, ws, X[i], cutoff, advance, want_conf, out[i], conf[i])
    return OK


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def predict_batch_parallel(F, G, S, prm, lay, ws, X, cutoff, want_conf, out, conf, n_chunks):
    """predict_batch for feed-forward models, rows split over threads (each with
    its own copy of the workspace); the state is only read."""
    N = X.shape[0]
    for c in prange(n_chunks):
        wsc = ws.copy()
        for i in range(c * N // n_chunks, (c + 1) * N // n_chunks):
            _predict_one(F, G, S, prm, lay, wsc, X[i], cutoff, False, want_conf, out[i], conf[i],
                         False)
    return OK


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
def _pls_collapse(row, lay, n, oc, cs, slope):
    """Slope in (centred) input space of Σ_i c_i s_i(z), c_i = row[oc + i·cs]:
    reverse accumulation through the projection recursion s = T z, so the
    slope is Tᵀc (the newest projection counts once it has enough data, as in
    prediction)."""
    R = min(max(int(row[F_NREG]), 1), n)  # bounded: a state is never trusted blindly
    ou, op = lay[L_U], lay[L_P]
    masked = row[lay[L_N_DATA] + R - 1] <= 2.0 * n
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


@njit(**_JIT)
def rebuild_neighbours(F, G, S, prm, lay):
    """Neighbour lists from scratch for every RF (O(K²·n) per output): used when
    a model trained with the full scan switches to neighbour search."""
    for j in range(S.shape[0]):
        for k in range(int(S[j, S_NUM_RFS])):
            G[j, k, lay[L_G_NNB]] = 0.0
        for k in range(int(S[j, S_NUM_RFS])):
            _link_new(F, G, S, prm, lay, j, k, G[j, k])
        S[j, S_PREV_WIN] = -1.0
    return OK


@njit(**_JIT)
def reset_recurrence(S, lay, y0):
    """Start of a new trajectory: the network's previous m outputs (and
    targets) are y0 (n_out, m; normalised, most recent first), and no RF was
    evaluated at 'the previous step', so every RF takes this history."""
    m = lay[L_M]
    for j in range(S.shape[0]):
        S[j, S_STEP] += 2.0
        S[j, S_N_HIST] = m
        for i in range(m):
            S[j, S_HIST + i] = y0[j, i]
            S[j, S_HIST + m + i] = y0[j, i]
    return OK

