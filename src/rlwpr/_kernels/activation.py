"""Activation pass: squared distances of every RF and the active set (scan or neighbour search)."""

from __future__ import annotations

import math

from .._layout import (
    P_DIAG,
    P_KERNEL,
    P_LOOKUP,
    P_NB_MARGIN,
    S_NUM_RFS,
    S_PREV_WIN,
)
from ._config import _HOT, _JIT, _SCAN, as_layout, jit
from .weights import _kernel_w, _q_cut, kernel_reach_start


@jit(**_HOT)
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


@jit(**_HOT)
def _rf_q(F, G, L, j, k, x, diag):
    """Squared distance q = (x − c)ᵀD(x − c) of RF k of output j."""
    n, om, od = L.n, L.M, L.g_diag
    q = 0.0
    if diag:
        for i in range(n):
            d = x[i] - G[j, k, i]
            q += G[j, k, od + i] * d * d
    else:
        for i in range(n):
            acc = 0.0
            for b in range(i, n):
                acc += F[j, k, om + i * n + b] * (x[b] - G[j, k, b])
            q += acc * acc
    return q


@jit(**_HOT)
def _track(q, k, qmin, imax, qsec, isec):
    """Keep the two smallest squared distances (the two most active RFs)."""
    if q < qsec:
        if q < qmin:
            return q, k, qmin, imax
        return qmin, imax, q, k
    return qmin, imax, qsec, isec


@jit(**_SCAN)
def _active_set(F, G, S, prm, lay, ws, j, x, cut):
    """Activations of every RF of output j; the RFs with w > cut go to a list.

    Writes the indices (as floats) and activations of the active RFs to the
    workspace's active buffers (after its fixed part, capacity-sized) and
    returns (count, w_max, i_max, w_sec, i_sec) over all RFs. The scan works
    on the squared distance q (w is monotone in q), so the kernel is evaluated
    for the active RFs only, and it is a tight loop with no calls: per-RF
    work happens in a second pass over the short active list.
    """
    L = as_layout(lay)
    kernel = int(prm[P_KERNEL])
    nrf = _n_rfs(F, G, S, j)
    ia = L.ws_size
    iw = ia + F.shape[1]
    qc = _q_cut(cut, kernel)
    qmin = math.inf
    imax = -1
    qsec = math.inf
    isec = -1
    na = 0
    diag = prm[P_DIAG] != 0.0
    for k in range(nrf):
        q = _rf_q(F, G, L, j, k, x, diag)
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


@jit(**_JIT)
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
    L = as_layout(lay)
    nrf = _n_rfs(F, G, S, j)
    seed = int(S[j, S_PREV_WIN])
    if seed < 0 or seed >= nrf:
        return _active_set(F, G, S, prm, lay, ws, j, x, cut)
    kernel = int(prm[P_KERNEL])
    diag = prm[P_DIAG] != 0.0
    onb = L.g_nb
    ia = L.ws_size
    iw = ia + F.shape[1]
    iq = iw + F.shape[1]
    iv = iq + F.shape[1]  # visit stamps: in the caller's scratch, so a search writes no state
    nbmax = L.nb_max
    qc = _q_cut(cut, kernel)
    qx = kernel_reach_start(qc, kernel)
    qe = qc + prm[P_NB_MARGIN] * (qx - qc)  # widen from RFs with q < qe
    search = ws[ia - 1] + 1.0  # search counter: the last slot of the fixed scratch
    ws[ia - 1] = search
    ws[iv + seed] = search
    q = _rf_q(F, G, L, j, seed, x, diag)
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
        for t in range(min(int(G[j, k, L.g_nnb]), nbmax)):
            nb = int(G[j, k, onb + t])
            if nb < 0 or nb >= nrf or ws[iv + nb] == search:
                continue
            ws[iv + nb] = search
            q = _rf_q(F, G, L, j, nb, x, diag)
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


@jit(**_JIT)
def _find_active(F, G, S, prm, lay, ws, j, x, cut, nv):
    """The active RFs of output j: neighbour search if enabled (and nv), else full scan.

    The search also needs G rows wide enough for the layout's neighbour fields: a
    reader overlapping ``set_lookup`` (another thread) may see the new lookup
    flag with the old arrays, and then scans."""
    L = as_layout(lay)
    if nv and prm[P_LOOKUP] != 0.0 and L.nb_max > 0 and G.shape[2] >= L.g_width:
        return _active_set_nv(F, G, S, prm, lay, ws, j, x, cut)
    return _active_set(F, G, S, prm, lay, ws, j, x, cut)
