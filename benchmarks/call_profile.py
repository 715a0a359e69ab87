"""Where the microseconds of one LWPR call from Python go (2 inputs, ~55 RFs).

    python benchmarks/call_profile.py [--rounds 15]

Each step is timed on its own, as the minimum over ``--rounds`` of the mean of 500
calls (CPU time of this thread), on the 2-D cross model after 5,000 updates:

* the whole call, ``update(x, y, out=)`` / ``predict(x, out=)`` (the fast path), and
  the validating path every other input takes (``_update``; ``predict`` with a
  ``float`` subclass cut-off, which skips the fast path);
* the parts of the fast path: its checks of the arguments in Python (type, dtype,
  ndim; ``out`` writeable); the lock and version counter (update); the per-thread
  scratch and version check (predict); numba's type dispatch (the kernel called
  through its dispatcher minus through its compiled entry point); handing the arrays
  to compiled code (a compiled function of the same argument types that does
  nothing, through its entry point); the fast kernel's entry point
  (``K.update_fast`` / ``K.predict_fast``: lengths and strides checked, then the
  kernel); and the kernel's own work (``K.update`` / ``K.predict_one`` through their
  entry points minus that no-op).

The table in docs/architecture.md ("Where the microseconds go") is this output.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from rlwpr import LWPR
from rlwpr import _kernels as K
from rlwpr.network import _F64, _ND, _entry_points

_A1, _A2, _A3 = numba.float64[::1], numba.float64[:, ::1], numba.float64[:, :, ::1]
_STATE = (_A3, _A3, _A2, _A1, numba.int64[::1], _A1)


@numba.njit(nogil=True, cache=True, _nrt=False)
def _nop9(F, G, S, prm, lay, ws, x, y, out):
    return 0


@numba.njit(nogil=True, cache=True, _nrt=False)
def _nop11(F, G, S, prm, lay, ws, x, cutoff, want, out, conf):
    return 0


def _entry(f, sig):
    """The compiled entry point of f for the signature ``sig``."""
    f.compile(sig)
    return f.overloads[sig].entry_point


class _Cut(float):
    """A float subclass: a valid cut-off that the fast path does not take."""


def _mean_us(f, args) -> float:
    t = time.thread_time()
    for a in args:
        f(*a)
    return (time.thread_time() - t) / len(args) * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (5000 + 1000 * a.rounds * 3, 2))
    Y = np.maximum.reduce([np.exp(-10 * X[:, 0] ** 2), np.exp(-50 * X[:, 1] ** 2),
                           1.25 * np.exp(-5 * (X ** 2).sum(1))])[:, None]
    m = LWPR(2, 1, init_D=50.0, init_alpha=250.0, w_gen=0.2)
    for x, y in zip(X[:5000], Y[:5000], strict=True):
        m.update(x, y)
    out = np.zeros(1)
    conf = np.zeros(1)
    m.predict(X[0], out=out)
    ent = _entry_points()
    upf, prf = ent[0], ent[1]  # update_fast, predict_fast
    st = (m._F, m._G, m._S, m._prm, m._lay, m._ws)
    v = numba.float64[:]
    ku = _entry(K.update, (*_STATE, _A1, _A1, _A1))
    kp = _entry(K.predict_one, (*_STATE, _A1, numba.float64, numba.boolean, numba.int64, _A1,
                                _A1))
    n9 = _entry(_nop9, (*_STATE, v, v, v))
    n11 = _entry(_nop11, (*_STATE, v, numba.float64, numba.int64, v, _A1))
    ws_t, conf_t = m._scratch(m._F)

    def guard_u(x, y):
        return (m._plain and type(x) is _ND and type(y) is _ND and x.ndim == 1
                and y.ndim == 1 and x.dtype is _F64 and y.dtype is _F64 and type(out) is _ND
                and out.ndim == 1 and out.dtype is _F64 and out.flags.writeable)

    c = 0.001

    def guard_p(x, y):
        return (m._plain and type(x) is _ND and x.ndim == 1 and x.dtype is _F64
                and type(c) is float and type(out) is _ND and out.ndim == 1
                and out.dtype is _F64 and out.flags.writeable)

    def lock(x, y):
        lk = m._lock
        lk.acquire()
        m._ver += 1
        try:
            pass
        finally:
            m._ver += 1
            lk.release()

    def scratch(x, y):
        v = m._ver
        F = m._F
        sc = m._tls.sc
        if sc[0] is not F:
            m._scratch(F)
        return v & 1 or m._ver != v

    cut = _Cut(0.001)
    steps = {
        "update: whole call (fast path)": (lambda x, y: m.update(x, y, out=out), True),
        "update: validating path": (lambda x, y: m._update(x, y, out), True),
        "update: argument checks": (guard_u, False),
        "update: lock and version counter": (lock, False),
        "update: kernel through the dispatcher": (
            lambda x, y: K.update(*st, x, y, out), True),
        "update: fast kernel through its entry point": (
            lambda x, y: upf(*st, x, y, out), True),
        "update: kernel through its entry point": (lambda x, y: ku(*st, x, y, out), True),
        "update: arrays into compiled code (no-op, 9 arguments)": (
            lambda x, y: n9(*st, x, y, out), False),
        "predict: whole call (fast path)": (lambda x, y: m.predict(x, out=out), False),
        "predict: validating path": (lambda x, y: m.predict(x, cut, out=out), False),
        "predict: argument checks": (guard_p, False),
        "predict: per-thread scratch and version check": (scratch, False),
        "predict: kernel through the dispatcher": (
            lambda x, y: K.predict_one(*st, x, 0.001, False, False, out, conf), False),
        "predict: fast kernel through its entry point": (
            lambda x, y: prf(*st[:5], ws_t, x, 0.001, 0, out, conf_t), False),
        "predict: kernel through its entry point": (
            lambda x, y: kp(*st, x, 0.001, False, 0, out, conf), False),
        "predict: arrays into compiled code (no-op, 11 arguments)": (
            lambda x, y: n11(*st, x, 0.001, 0, out, conf), False),
        "an empty Python call": (lambda x, y: None, False),
    }
    probe = [(x.copy(), y.copy()) for x, y in zip(X[:500], Y[:500], strict=True)]
    fresh = iter(range(5000, len(X), 500))
    best = {k: float("inf") for k in steps}
    for _ in range(a.rounds):
        for k, (f, learns) in steps.items():
            if learns:  # updates continue the stream (the model keeps learning alike)
                i = next(fresh)
                args = [(x.copy(), y.copy()) for x, y in zip(X[i:i + 500], Y[i:i + 500],
                                                              strict=True)]
            else:
                args = probe
            best[k] = min(best[k], _mean_us(f, args))
    b = best
    print(f"RFs: {m.num_rfs[0]}")
    print("| step | µs |")
    print("|---|---|")
    for k, v in b.items():
        print(f"| {k} | {v:.2f} |")
    print("\nderived:")
    for call, nop in (("update", "9"), ("predict", "11")):
        disp = b[f"{call}: kernel through the dispatcher"]
        entry = b[f"{call}: kernel through its entry point"]
        empty = b[f"{call}: arrays into compiled code (no-op, {nop} arguments)"]
        print(f"| {call}: numba type dispatch | {disp - entry:.2f} |")
        print(f"| {call}: kernel compute | {entry - empty:.2f} |")

if __name__ == "__main__":
    main()
