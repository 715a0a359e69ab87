"""The prediction step (lwpr.md §7) with the confidence bound; batches, parallel batches."""

from __future__ import annotations

import math

from .._layout import (
    F_NREG,
    F_SSP,
    F_TRUST,
    P_LOOKUP,
    S_PREV_WIN,
    S_STEP,
)
from ._config import _JIT, BAD_X, NOT_FAST, OK, as_contiguous, as_layout, contiguous_of, jit
from .activation import _find_active
from .local_models import lm_conf_index, lm_predict
from .params import _normalise_x
from .recurrence import (
    _hist_push,
    _rec_advance,
    _rec_input,
    _rec_term,
)


@jit(**_JIT)
def _spread(ws, iw, iy, na, yhat):
    """Σ w_k (y_k − ȳ)² over the RFs taking part (the second pass of §7's two-pass
    form): ws[iw + q] the activations, ws[iy + q] the predictions (NaN: left out).
    ȳ is the weighted mean taken relative to the first y_k (y_1 + Σw(y_k − y_1)/Σw),
    so that it is not off by the rounding of Σw y_k/Σw (one ulp of ŷ would count
    Σw·ulp² in the sum: with one RF the spread is exactly 0). NaN when ŷ is."""
    if math.isnan(yhat):
        return math.nan
    y1 = math.nan
    sw = 0.0
    swd = 0.0
    for q in range(na):
        yq = ws[iy + q]
        if not math.isnan(yq):
            if math.isnan(y1):
                y1 = yq
            sw += ws[iw + q]
            swd += ws[iw + q] * (yq - y1)
    if not sw > 0.0:
        return 0.0
    ybar = swd / sw
    acc = 0.0
    for q in range(na):
        yq = ws[iy + q]
        if not math.isnan(yq):
            d = (yq - y1) - ybar
            acc += ws[iw + q] * d * d
    return acc


@jit(**_JIT)
def _predict_output(F, G, S, prm, lay, ws, j, x, cutoff, advance, want_conf, nv):
    """Prediction of sub-model j at normalised x (§7). Returns (yhat, conf, sum_w).

    advance (recurrent models): resolve and advance every evaluated RF's
    recurrent state and the network history, i.e. move time one step; without
    it, the recurrent inputs are resolved the same way but nothing is stored.
    nv: the neighbour search may be used (it records the winner for the next
    step); False for read-only callers (parallel batches).
    want_conf: 0 no confidence (inf), 1 the C library's one-pass formula, 2 the
    two-pass form (§7): the RF predictions y_k are kept in the workspace's
    queue buffer (free once the active set is found) and Σw(y_k − ŷ)² is summed
    after ŷ is known, so that agreeing RFs give no cancellation.
    """
    L = as_layout(lay)
    n = L.n
    m = L.m
    step = S[j, S_STEP]
    zres = ws[L.w_zr:L.w_zr + (n + 1) * n]
    s = ws[L.w_s_new:L.w_s_new + n]
    z = ws[L.w_v1:L.w_v1 + n]
    sw = 0.0
    swy = 0.0
    swy2 = 0.0
    sws2 = 0.0
    na, wmax, imax, _, _ = _find_active(F, G, S, prm, lay, ws, j, x, cutoff, nv)
    if advance and nv and prm[P_LOOKUP] != 0.0:  # a read-only prediction writes nothing
        S[j, S_PREV_WIN] = imax if wmax > cutoff else -1.0
    ia = L.ws_size
    iw = ia + F.shape[1]
    iy = iw + F.shape[1]  # two-pass: y_k of the RFs taking part, NaN for the others
    two = want_conf == 2
    for q in range(na):
        k = int(ws[ia + q])
        w = ws[iw + q]
        if two:
            ws[iy + q] = math.nan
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
        yk, ssum, Rr, so = lm_predict(row, g, L, x, n, R, want_conf, ws, z, zres, s)
        if m > 0:
            if advance:
                _rec_input(row, S, L, prm, j, step, False, row, L.rho)
                yk += _rec_term(row, L, m, Rr, ws, so, row, L.rho)
                _rec_advance(row, L, prm, m, yk, step, w)
            else:
                ob = L.w_rho
                _rec_input(row, S, L, prm, j, step, False, ws, ob)
                yk += _rec_term(row, L, m, Rr, ws, so, ws, ob)
        if not trust:
            continue
        sw += w
        swy += w * yk
        if two:
            ws[iy + q] = yk
        if want_conf:
            # the statistics of the last projection taking part (C library)
            R1 = lm_conf_index(row, L, R, n)
            s2 = row[L.sum_ecv2 + R1] / (row[L.sum_w + R1] - row[F_SSP]) * (
                1.0 + w * ssum)
            sws2 += w * s2
            swy2 += w * yk * yk
    yhat = swy / sw if sw > 0.0 else 0.0
    conf = math.inf
    if two and sw > 0.0:
        conf = math.sqrt(abs(sws2 + _spread(ws, iw, iy, na, yhat))) / sw
    elif want_conf and sw > 0.0:
        conf = math.sqrt(abs(sws2 + swy2 - sw * yhat * yhat)) / sw
    if advance and m > 0:
        _hist_push(S, lay, j, yhat, S[j, L.s_targets])
        S[j, S_STEP] = step + 1.0
    return yhat, conf, sw


@jit(**_JIT)
def predict_one(F, G, S, prm, lay, ws, x, cutoff, advance, want_conf, out, conf):
    """Predict every output at one input (user units); BAD_X on NaN/inf.

    want_conf: 0 none, 1 the C library's formula, 2 the two-pass form (§7)."""
    return _predict_one(F, G, S, prm, lay, ws, x, cutoff, advance, want_conf, out, conf, True)


@jit(**_JIT)
def predict_fast(F, G, S, prm, lay, ws, x, cutoff, want_conf, out, conf):
    """A read-only :func:`predict_one` for the Python fast path (rlwpr.network): x and
    out of any stride. NOT_FAST, having read nothing, unless both are contiguous vectors
    of the model's lengths and 0 <= cutoff < 1 (the caller then validates as for any
    input); otherwise predict_one's status."""
    L = as_layout(lay)
    if not (contiguous_of(x, L.n) and contiguous_of(out, L.n_out) and 0.0 <= cutoff < 1.0):
        return NOT_FAST
    return _predict_one(F, G, S, prm, lay, ws, as_contiguous(x), cutoff, False, want_conf,
                        as_contiguous(out), conf, True)


@jit(**_JIT)
def predict_plain(F, G, S, prm, lay, ws, x, cutoff, out):
    """:func:`predict_fast` without a confidence: the control loop's ``predict(x, out=)``.

    Two arguments fewer to hand over from Python (the confidence code and buffer), and
    the confidence's branches compiled out (``want_conf`` 0 at the call): the call
    costs ~0.08 µs less on a 2-input model (docs/architecture.md, "Where the
    microseconds go"). The same predictions as predict_fast with ``want_conf`` 0, bit
    for bit; NOT_FAST as predict_fast."""
    L = as_layout(lay)
    if not (contiguous_of(x, L.n) and contiguous_of(out, L.n_out) and 0.0 <= cutoff < 1.0):
        return NOT_FAST
    return _predict_one(F, G, S, prm, lay, ws, as_contiguous(x), cutoff, False, 0,
                        as_contiguous(out), None, True)


@jit(**_JIT)
def _predict_one(F, G, S, prm, lay, ws, x, cutoff, advance, want_conf, out, conf, nv):
    """predict_one's work; ``conf`` None: no confidence written (predict_plain: the
    branch is compiled out, the call has no buffer to hand over)."""
    L = as_layout(lay)
    n = L.n
    nout = L.n_out
    xn = ws[L.w_xn:L.w_xn + n]
    if not _normalise_x(x, prm, L, xn):
        return BAD_X
    ono = L.norm_out
    for j in range(nout):
        no = prm[ono + j]
        yh, cf, _ = _predict_output(F, G, S, prm, lay, ws, j, xn, cutoff, advance, want_conf,
                                    nv)
        out[j] = no * yh
        if conf is not None:
            conf[j] = no * cf
    return OK


@jit(**_JIT)
def predict_rows_output(F, G, S, prm, lay, ws, X, cutoff, out, j):
    """:func:`predict_batch` with ``advance`` and no confidence, for output j alone: each
    row's normalisation and ``_predict_output`` for j, exactly the steps predict_one takes
    for that output (it reads no other output's state), so threads may run different
    outputs of one trajectory at once (``Network._predict_batch``). X validated by the
    caller; ws: a workspace of this output's own; writes out[:, j]."""
    L = as_layout(lay)
    n = L.n
    xn = ws[L.w_xn:L.w_xn + n]
    no = prm[L.norm_out + j]
    for i in range(X.shape[0]):
        _normalise_x(X[i], prm, L, xn)
        yh, _, _ = _predict_output(F, G, S, prm, lay, ws, j, xn, cutoff, True, 0, True)
        out[i, j] = no * yh
    return OK


@jit(**_JIT)
def predict_batch(F, G, S, prm, lay, ws, X, cutoff, advance, want_conf, out, conf):
    """Predict every row of X (validated by the caller), in order."""
    for i in range(X.shape[0]):
        predict_one(F, G, S, prm, lay, ws, X[i], cutoff, advance, want_conf, out[i], conf[i])
    return OK
