"""The update step (lwpr.md §4): one sample through every output; batches."""

from __future__ import annotations

import math

from .._layout import (
    F_NREG,
    F_NSEEN,
    F_TRUST,
    F_W,
    P_FINAL_LAMBDA,
    P_LOOKUP,
    P_MAX_RFS,
    P_META,
    P_PRUNE_MODE,
    P_TAU_LAMBDA,
    P_TEACHER,
    P_UPDATE_D,
    P_W_CUTOFF,
    P_W_GEN,
    P_W_PRUNE,
    S_N_UPDATES,
    S_NUM_RFS,
    S_PREV_WIN,
    S_STEP,
)
from ._config import (
    _JIT,
    BAD_X,
    BAD_Y,
    BIG_X,
    BIG_Y,
    NOT_FAST,
    OK,
    VALUE_MAX,
    as_contiguous,
    as_layout,
    contiguous_of,
    jit,
)
from .activation import _active_set, _find_active
from .lifecycle import _delete_rf, _init_rf, _trace_d
from .local_models import lm_dm_terms, lm_fit, lm_grow, lm_rec_after_fit, lm_traces
from .metric import _dm_update
from .neighbours import _link_active, _link_new
from .params import _normalise_x
from .recurrence import (
    _hist_push,
    _rec_advance,
    _rec_input,
    _rec_prefit,
    _rec_term,
)


@jit(**_JIT)
def _rf_learn(row, g, S, lay, prm, ws, j, x, y, w, step, teacher, upd_d, want2):
    """One active RF's update (lwpr.md §4a-4h, §6): returns its fitted value."""
    L = as_layout(lay)
    n = L.n
    m = L.m
    olam, ond = L.lam, L.n_data
    tau = prm[P_TAU_LAMBDA]
    fin = prm[P_FINAL_LAMBDA] * (1.0 - tau)
    row[F_W] = w
    Rr = 0
    if m > 0:
        _rec_input(row, S, L, prm, j, step, teacher, row, L.rho)
        Rr = _rec_prefit(row, g, lay, prm, x, y, w, n, m, ws)
    yfit, e_cv, e_fit = lm_fit(row, g, lay, prm, x, y, w, n, ws)
    if m > 0:
        Rm, so = lm_rec_after_fit(row, lay, m, Rr, w, n, ws)
        yfit += _rec_term(row, L, m, Rm, ws, so, row, L.rho)
    if upd_d:
        ok, h, W, E, dj1, d2j1 = lm_dm_terms(row, lay, w, e_cv, e_fit, want2, ws)
        if ok:
            T = _dm_update(row, g, lay, prm, x, w, h, W, E, dj1, d2j1, ws)
            lm_traces(row, L, w, e_cv, h, T, ws)
    lm_grow(row, L, prm, n)
    # 4h. forgetting bookkeeping (sum_w was discounted in the fit already),
    # for every projection, including one just added
    R = int(row[F_NREG])
    for i in range(R):
        lam = row[olam + i]
        row[ond + i] = row[ond + i] * lam + 1.0
        row[olam + i] = tau * lam + fin
    row[F_NSEEN] += 1.0
    if m > 0:
        _rec_advance(row, L, prm, m, yfit, step, w)
    return yfit


@jit(**_JIT)
def _can_create(S, prm, j):
    """True if output j may get another RF (``max_rfs`` not reached; 0: no limit)."""
    cap = prm[P_MAX_RFS]
    return cap <= 0.0 or S[j, S_NUM_RFS] < cap


@jit(**_JIT)
def _update_active(F, G, S, prm, lay, ws, j, x, cut):
    """The active RFs of an update (activation._find_active) and what learning adds with
    neighbour search: a full scan to confirm w_max when an RF may be created (creation
    needs the global w_max), then links between the most active RF and the others.
    Returns (count, w_max, i_max, w_sec, i_sec) as _active_set."""
    na, wmax, imax, wsec, isec = _find_active(F, G, S, prm, lay, ws, j, x, cut, True)
    if prm[P_LOOKUP] != 0.0:
        if wmax <= prm[P_W_GEN] and _can_create(S, prm, j):
            na, wmax, imax, wsec, isec = _active_set(F, G, S, prm, lay, ws, j, x, cut)
        if imax >= 0 and wmax > cut:
            _link_active(G, lay, ws, j, imax, na)
    return na, wmax, imax, wsec, isec


@jit(**_JIT)
def _create_or_prune(F, G, S, prm, lay, j, x, y, cut, wmax, imax, wsec, isec):
    """After the loop over the active RFs (§4): a new RF at x if no RF was activated
    more than w_gen, else prune one of the two most active if they overlap more than
    w_prune; records the step's winner for the next neighbour search."""
    L = as_layout(lay)
    n = L.n
    wgen = prm[P_W_GEN]
    S[j, S_PREV_WIN] = imax if wmax > cut else -1.0
    if wmax <= wgen:
        if _can_create(S, prm, j):
            nrf = int(S[j, S_NUM_RFS])
            tmpl = -1
            if imax >= 0 and wmax > 0.1 * wgen and F[j, imax, F_TRUST] != 0.0:
                tmpl = imax
            _init_rf(F, G, S, lay, prm, j, nrf, x, y, tmpl)
            if prm[P_LOOKUP] != 0.0:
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


@jit(**_JIT)
def _update_output(F, G, S, prm, lay, ws, j, x, y):
    """One update of sub-model j with normalised (x, y) (§4). Returns the
    prediction made while learning (normalised; 0 where no RF is trustworthy).

    The active set before the loop over active RFs and the creation or pruning after it
    are out-of-line calls: written out here, the neighbour search's branches (not taken
    without it) made the whole update ~8 % slower on a 2-D model, the loop around the
    per-RF calls then keeping more state alive (docs/architecture.md, "Where the
    microseconds go")."""
    L = as_layout(lay)
    m = L.m
    cut = prm[P_W_CUTOFF]
    upd_d = prm[P_UPDATE_D] != 0.0
    want2 = prm[P_META] != 0.0
    teacher = prm[P_TEACHER] != 0.0
    step = S[j, S_STEP]
    sw = 0.0
    swy = 0.0
    na, wmax, imax, wsec, isec = _update_active(F, G, S, prm, lay, ws, j, x, cut)
    ia = L.ws_size
    iw = ia + F.shape[1]
    for q in range(na):
        k = int(ws[ia + q])
        w = ws[iw + q]
        row = F[j, k]
        yfit = _rf_learn(row, G[j, k], S, lay, prm, ws, j, x, y, w, step, teacher, upd_d, want2)
        if row[F_TRUST] != 0.0:
            sw += w
            swy += w * yfit
    _create_or_prune(F, G, S, prm, lay, j, x, y, cut, wmax, imax, wsec, isec)
    yhat = swy / sw if sw > 0.0 else 0.0
    S[j, S_N_UPDATES] += 1.0
    if m > 0:
        _hist_push(S, lay, j, yhat, y)
        S[j, S_STEP] = step + 1.0
    return yhat


@jit(**_JIT)
def update(F, G, S, prm, lay, ws, x, y, out):
    """One update of every output with one sample (x: n, y: n_out; user units).

    Validates first and changes nothing on bad input: returns BAD_X / BAD_Y.
    Otherwise writes the predictions made while learning (user units) to out
    and returns the largest RF count over outputs (the caller grows capacity).
    """
    L = as_layout(lay)
    n = L.n
    nout = L.n_out
    xn = ws[L.w_xn:L.w_xn + n]
    if not _normalise_x(x, prm, L, xn):
        return BAD_X
    for i in range(n):
        if not abs(xn[i]) <= VALUE_MAX:
            return BIG_X
    ono = L.norm_out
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


@jit(**_JIT)
def update_fast(F, G, S, prm, lay, ws, x, y, out):
    """:func:`update` for the Python fast path (rlwpr.network): x, y and out of any stride.

    Returns NOT_FAST, having read and changed nothing, unless all three are contiguous
    vectors of the model's lengths (the caller then validates as for any input);
    otherwise update's status, with OK for a learned sample that left every output
    below the capacity (else the largest RF count: the caller grows the arrays).
    """
    L = as_layout(lay)
    if not (contiguous_of(x, L.n) and contiguous_of(y, L.n_out)
            and contiguous_of(out, L.n_out)):
        return NOT_FAST
    r = update(F, G, S, prm, lay, ws, as_contiguous(x), as_contiguous(y), as_contiguous(out))
    return r if r < 0 or r >= F.shape[1] else OK


@jit(**_JIT)
def update_batch(F, G, S, prm, lay, ws, X, Y, start, out, cap, j):
    """Update with rows start.. of (X, Y) in order, until done or a sub-model
    reaches the capacity cap (the caller then grows and calls again).

    Input must have been validated by the caller. Returns the next row index.
    ``j`` < 0: every output, each row as :func:`update`. ``j`` >= 0: output j alone,
    stopping when its RF count reaches cap. update is a loop over the outputs of
    ``_update_output``, which reads no other output's state, so output j goes through
    the same arithmetic either way, and threads may run different outputs at once
    (``Network._learn_outputs``), each with a workspace ``ws`` of its own.
    """
    N = X.shape[0]
    i = start
    if j < 0:
        while i < N:
            r = update(F, G, S, prm, lay, ws, X[i], Y[i], out[i])
            i += 1
            if r >= cap:
                break
        return i
    L = as_layout(lay)
    xn = ws[L.w_xn:L.w_xn + L.n]
    no = prm[L.norm_out + j]
    while i < N:
        _normalise_x(X[i], prm, L, xn)
        out[i, j] = no * _update_output(F, G, S, prm, lay, ws, j, xn, Y[i, j] / no)
        i += 1
        if int(S[j, S_NUM_RFS]) >= cap:
            break
    return i
