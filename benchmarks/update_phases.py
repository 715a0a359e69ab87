"""Where the compiled LWPR update spends its time, phase by phase, on the 2-D cross.

    python benchmarks/update_phases.py [--rounds 21] [--calls 500] [--case 2d|21d]

The stream and model are those of ``c_library_ab.py --cases 2d`` (5,000 updates, then
the timed rows continue the stream), or with ``--case 21d`` its 21-input, 6-output
stream (3,000 updates first). The update kernel is rebuilt here several times,
each copy stopping after one more phase of the per-RF step (``_kernels.update``:
``_update_output`` and ``_rf_learn`` with the phases cut; everything else is the
package's own compiled helpers), and every copy runs the same rows in a compiled loop
(no Python per call) on a fresh copy of the trained state; the copies are timed
interleaved, in one process, CPU time of the thread, over ``--rounds`` rounds. A phase's
cost is the difference of the medians of two consecutive copies. The last copy is the
whole update; it is checked to give the package kernel's outputs bit for bit and timed
beside it. Also printed: the number of active RFs (w > w_cutoff) per update.

Compare a copy with the package kernel only with an empty ``NUMBA_CACHE_DIR``: the
copies and the loops are compiled in this process and can inline what is compiled here
too, but only call a kernel loaded from numba's on-disk cache (object code), which made the
package kernel look 10-20 % slower than its own copy (docs/architecture.md, "Where the
microseconds go", sixth round).
The phase differences between the copies are not affected.

The copies that stop early do not learn, so their state stays the trained one; the
active set changes little over a few hundred updates of a trained model, so the
differences are the cost of each phase on that model (the table is in
docs/architecture.md, "Where the microseconds go").
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from numba import njit

from rlwpr import LWPR
from rlwpr import _kernels as K
from rlwpr._kernels._config import _JIT, as_layout
from rlwpr._kernels.activation import _find_active
from rlwpr._kernels.lifecycle import _delete_rf, _init_rf, _trace_d
from rlwpr._kernels.local_models import lm_dm_terms, lm_fit, lm_grow, lm_traces
from rlwpr._kernels.metric import _dm_update
from rlwpr._kernels.params import _normalise_x
from rlwpr._layout import (
    F_NREG,
    F_NSEEN,
    F_TRUST,
    F_W,
    P_FINAL_LAMBDA,
    P_MAX_RFS,
    P_META,
    P_PRUNE_MODE,
    P_TAU_LAMBDA,
    P_UPDATE_D,
    P_W_CUTOFF,
    P_W_GEN,
    P_W_PRUNE,
    S_N_UPDATES,
    S_NUM_RFS,
    S_PREV_WIN,
)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from c_library_ab import _streams

# (name, phase added by this copy)
PHASES = [
    ("entry", "update(): checks, normalisation, the output loop, no RF looked at"),
    ("scan", "activation scan (_find_active) + create/prune decision"),
    ("call", "one out-of-line call per active RF (writes w only)"),
    ("fit", "lm_fit: PLS fit (means, projections, statistics, e_cv, e_fit)"),
    ("dm_terms", "lm_dm_terms: h, W, E, dJ1/dw (local-model part of §6)"),
    ("dm_update", "_dm_update: gradient step on M, D = MᵀM, T"),
    ("traces", "lm_traces: memory traces H, r"),
    ("bookkeeping", "lm_grow (§5) + forgetting bookkeeping (§4h) = the whole update"),
]


def make_update(stop: int):
    """A copy of _kernels.update.update for LWPR/RFWR (no recurrence) whose per-RF step
    stops after phase ``stop`` (index into PHASES)."""
    opts = {k: v for k, v in _JIT.items() if k != "cache"}

    @njit(**opts)
    def rf_learn(row, g, lay, prm, ws, x, y, w, upd_d, want2):
        L = as_layout(lay)
        n = L.n
        olam, ond = L.lam, L.n_data
        tau = prm[P_TAU_LAMBDA]
        fin = prm[P_FINAL_LAMBDA] * (1.0 - tau)
        row[F_W] = w
        if stop < 3:
            return 0.0
        yfit, e_cv, e_fit = lm_fit(row, g, lay, prm, x, y, w, n, ws)
        if upd_d and stop >= 4:
            ok, h, W, E, dj1, d2j1 = lm_dm_terms(row, lay, w, e_cv, e_fit, want2, ws)
            if ok and stop >= 5:
                T = _dm_update(row, g, lay, prm, x, w, h, W, E, dj1, d2j1, ws)
                if stop >= 6:
                    lm_traces(row, L, w, e_cv, h, T, ws)
        if stop >= 7:
            lm_grow(row, L, prm, n)
            R = int(row[F_NREG])
            for i in range(R):
                lam = row[olam + i]
                row[ond + i] = row[ond + i] * lam + 1.0
                row[olam + i] = tau * lam + fin
            row[F_NSEEN] += 1.0
        return yfit

    @njit(**opts)
    def update_output(F, G, S, prm, lay, ws, j, x, y):
        L = as_layout(lay)
        n = L.n
        cut = prm[P_W_CUTOFF]
        upd_d = prm[P_UPDATE_D] != 0.0
        want2 = prm[P_META] != 0.0
        nrf = int(S[j, S_NUM_RFS])
        sw = 0.0
        swy = 0.0
        wgen = prm[P_W_GEN]
        if stop < 1:
            S[j, S_N_UPDATES] += 1.0
            return 0.0
        na, wmax, imax, wsec, isec = _find_active(F, G, S, prm, lay, ws, j, x, cut, True)
        cap = prm[P_MAX_RFS]
        can_create = cap <= 0.0 or S[j, S_NUM_RFS] < cap
        ia = L.ws_size
        iw = ia + F.shape[1]
        if stop >= 2:
            for q in range(na):
                k = int(ws[ia + q])
                w = ws[iw + q]
                row = F[j, k]
                yfit = rf_learn(row, G[j, k], lay, prm, ws, x, y, w, upd_d, want2)
                if row[F_TRUST] != 0.0:
                    sw += w
                    swy += w * yfit
        S[j, S_PREV_WIN] = imax if wmax > cut else -1.0
        if wmax <= wgen:
            if can_create:
                tmpl = -1
                if imax >= 0 and wmax > 0.1 * wgen and F[j, imax, F_TRUST] != 0.0:
                    tmpl = imax
                _init_rf(F, G, S, lay, prm, j, nrf, x, y, tmpl)
                S[j, S_PREV_WIN] = nrf
        elif wsec > prm[P_W_PRUNE]:
            ta = _trace_d(F[j, imax], lay, n)
            tb = _trace_d(F[j, isec], lay, n)
            if prm[P_PRUNE_MODE] == 0.0:
                victim = imax if ta > tb else isec
            else:
                victim = imax if ta < tb else isec
            _delete_rf(F, G, S, lay, prm, j, victim)
        S[j, S_N_UPDATES] += 1.0
        return swy / sw if sw > 0.0 else 0.0

    @njit(**opts)
    def update(F, G, S, prm, lay, ws, x, y, out):
        L = as_layout(lay)
        n = L.n
        xn = ws[L.w_xn:L.w_xn + n]
        if not _normalise_x(x, prm, L, xn):
            return -1
        ono = L.norm_out
        for j in range(L.n_out):
            no = prm[ono + j]
            out[j] = no * update_output(F, G, S, prm, lay, ws, j, xn, y[j] / no)
        return 0

    return update


def make_loop(upd):
    @njit(**{k: v for k, v in _JIT.items() if k != "cache"})
    def loop(F, G, S, prm, lay, ws, X, Y, out, start, count):
        for i in range(start, start + count):
            upd(F, G, S, prm, lay, ws, X[i], Y[i], out[i])
    return loop


@njit(**{k: v for k, v in _JIT.items() if k != "cache"})
def count_active(F, G, S, prm, lay, ws, X, Y, out, start, count, na_out):
    """The package kernel over the rows, recording the active count before each update
    (summed over the outputs)."""
    L = as_layout(lay)
    cut = prm[P_W_CUTOFF]
    for i in range(start, start + count):
        xn = ws[L.w_xn:L.w_xn + L.n]
        _normalise_x(X[i], prm, L, xn)
        na = 0
        for j in range(L.n_out):
            na += _find_active(F, G, S, prm, lay, ws, j, xn, cut, True)[0]
        na_out[i - start] = na
        K.update(F, G, S, prm, lay, ws, X[i], Y[i], out[i])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=21)
    ap.add_argument("--calls", type=int, default=500)
    ap.add_argument("--case", choices=("2d", "21d"), default="2d")
    a = ap.parse_args()
    X, Y, kw, n_train = _streams(a.case)
    X, Y = np.ascontiguousarray(X), np.ascontiguousarray(Y)
    m = LWPR(X.shape[1], Y.shape[1], **kw)
    for i in range(n_train):
        m.update(X[i], Y[i])
    state = (m._F, m._G, m._S, m._prm, m._lay, m._ws)
    loops = {name: make_loop(make_update(s)) for s, (name, _) in enumerate(PHASES)}
    loops["package kernel"] = make_loop(K.update)
    names = list(loops)
    total = a.rounds * a.calls
    if n_train + total > len(X):
        ap.error("--rounds × --calls too large for the stream")
    outs = {}
    for name in ("bookkeeping", "package kernel"):  # compile all; check the copy
        st = [s.copy() for s in state]
        o = np.zeros(Y.shape)
        loops[name](*st, X, Y, o, n_train, total)
        outs[name] = o
        for other in names:
            if other not in outs:
                loops[other](*[s.copy() for s in state], X, Y, o.copy(), n_train, 1)
    same = bool(np.array_equal(outs["bookkeeping"], outs["package kernel"]))
    st = [s.copy() for s in state]
    na = np.zeros(total, np.int64)
    count_active(*st, X, Y, np.zeros(Y.shape), n_train, total, na)
    res = {name: [] for name in names}
    for r in range(a.rounds):
        order = names if r % 2 else names[::-1]
        start = n_train + r * a.calls
        for name in order:
            st = [s.copy() for s in state]
            o = np.zeros(Y.shape)
            t = time.thread_time()
            loops[name](*st, X, Y, o, start, a.calls)
            res[name].append((time.thread_time() - t) / a.calls * 1e6)
    what = "2-D cross" if a.case == "2d" else "21 inputs, 6 outputs"
    print(f"{what}, {m.num_rfs} RFs after {n_train} updates; active RFs per update "
          f"(w > w_cutoff, over all outputs): median {np.median(na):.0f}, mean {na.mean():.2f}, "
          f"range {na.min()}-{na.max()}; whole copy = package kernel bit for bit: {same}")
    print(f"µs per update in a compiled loop, {a.rounds} interleaved rounds of {a.calls}; "
          f"load {os.getloadavg()[0]:.1f}\n")
    print("| copy stops after | median µs | min µs | phase µs (Δ medians) | per active RF |")
    print("|---|---|---|---|---|")
    prev = 0.0
    for s, (name, what) in enumerate(PHASES):
        v = np.array(res[name])
        med = float(np.median(v))
        per = f"{(med - prev) / na.mean():.3f}" if s >= 2 else ""
        print(f"| {name}: {what} | {med:.3f} | {v.min():.3f} | {med - prev:.3f} | {per} |")
        prev = med
    v = np.array(res["package kernel"])
    print(f"| package kernel (K.update) | {np.median(v):.3f} | {v.min():.3f} | | |")


if __name__ == "__main__":
    main()
