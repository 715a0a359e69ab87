"""Neighbour lists of the RFs for the neighbour search (rlwpr.md §4): linking, forgetting,
rebuilding.
"""

from __future__ import annotations

import math

from .._layout import (
    P_DIAG,
    P_KERNEL,
    P_W_CUTOFF,
    S_NUM_RFS,
    S_PREV_WIN,
)
from ._config import _HOT, _JIT, OK, as_layout, jit
from .activation import _rf_q
from .weights import _kernel_w, _q_cut, kernel_reach_pair


@jit(**_HOT)
def _nb_add(G, L, j, a, b, strength):
    """Put b in a's neighbour list (or raise its strength); a full list drops its
    weakest link for a stronger one."""
    onb, onw, nbmax = L.g_nb, L.g_nbw, L.nb_max
    nn = int(G[j, a, L.g_nnb])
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
        G[j, a, L.g_nnb] = nn + 1
    elif strength > wv:
        G[j, a, onb + weakest] = b
        G[j, a, onw + weakest] = strength


@jit(**_JIT)
def _link_active(G, lay, ws, j, hub, na):
    """Link the hub RF with every other RF of the active list (both directions),
    with strength min(w_hub, w_other): RFs active together are neighbours."""
    L = as_layout(lay)
    ia = L.ws_size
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
        _nb_add(G, L, j, hub, k, s)
        _nb_add(G, L, j, k, hub, s)


@jit(**_JIT)
def _link_new(F, G, S, prm, lay, j, k, x):
    """A new RF k (centred at x) neighbours every RF it may be active together
    with: a full pass, once per RF."""
    L = as_layout(lay)
    kernel = int(prm[P_KERNEL])
    diag = prm[P_DIAG] != 0.0
    qc = _q_cut(prm[P_W_CUTOFF], kernel)
    # two RFs can be active at the same input when each reaches the other's
    # centre with q < 4 qc (equal spheres: centres closer than two cut-off radii)
    qx = kernel_reach_pair(qc, kernel)
    for a in range(int(S[j, S_NUM_RFS])):
        if a == k:
            continue
        q1 = _rf_q(F, G, L, j, a, x, diag)  # RF a at the new centre
        q2 = _rf_q(F, G, L, j, k, G[j, a], diag)  # the new RF at a's centre
        q = min(q1, q2)
        if q < qx:
            s = _kernel_w(q, kernel)
            _nb_add(G, L, j, k, a, s)
            _nb_add(G, L, j, a, k, s)


@jit(**_JIT)
def _nb_forget(G, S, lay, j, k, last):
    """Before RF k is deleted and RF `last` moves into its slot: drop k from
    every neighbour list and rename `last` to k. Lists need not be symmetric
    (a full list drops its weakest link), so every list is checked: O(K·lists),
    paid only when an RF is pruned."""
    L = as_layout(lay)
    onb, onw = L.g_nb, L.g_nbw
    for a in range(int(S[j, S_NUM_RFS])):
        nn = int(G[j, a, L.g_nnb])
        u = 0
        while u < nn:
            if G[j, a, onb + u] == k:
                G[j, a, onb + u] = G[j, a, onb + nn - 1]
                G[j, a, onw + u] = G[j, a, onw + nn - 1]
                nn -= 1
                G[j, a, L.g_nnb] = nn
                continue
            u += 1
    if last != k:
        for a in range(int(S[j, S_NUM_RFS])):
            for u in range(int(G[j, a, L.g_nnb])):
                if G[j, a, onb + u] == last:
                    G[j, a, onb + u] = k


@jit(**_JIT)
def rebuild_neighbours(F, G, S, prm, lay):
    """Neighbour lists from scratch for every RF (O(K²·n) per output): used when
    a model trained with the full scan switches to neighbour search."""
    L = as_layout(lay)
    for j in range(S.shape[0]):
        for k in range(int(S[j, S_NUM_RFS])):
            G[j, k, L.g_nnb] = 0.0
        for k in range(int(S[j, S_NUM_RFS])):
            _link_new(F, G, S, prm, lay, j, k, G[j, k])
        S[j, S_PREV_WIN] = -1.0
    return OK
