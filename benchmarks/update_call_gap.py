"""Where a 2-input LWPR update's time goes between compiled code and Python, beside C.

    python benchmarks/update_call_gap.py [--rounds 29] [--calls 500]

On the 2-D stream of ``benchmarks/c_library_ab.py`` (5,000 training updates, then
fresh rows), each round times ``--calls`` updates in four ways, interleaved, each
from the same trained state (a copy per way and round; CPU time of the thread):

* ``compiled loop``: ``K.update`` called from a compiled loop over the rows (no Python
  per call: the kernel's own time, with its code and data hot);
* ``entry point``: the compiled entry point of ``K.update_fast`` called from a Python
  loop (numba's hand-over of the 9 arguments, no dispatch, no wrapper);
* ``update(x, y, out=)``: the public call (the wrapper's fast path);
* ``C``: the reference C library's ``lwpr_update`` through ``ctypes`` with its arguments
  prepared once, on its own model trained on the same rows (only when
  ``RLWPR_LWPR_C_LIB`` names the library; see c_library_ab.py).

Also ``entry point + Python work``: the entry point with a small Python call between
updates (``sorted`` of 50 floats, timed alone and subtracted), to see whether the
interpreter's work between calls evicts the kernel's code or data (it would show as a
larger difference than the entry point's own).

Prints the medians over rounds and their ratios (docs/architecture.md, "Where the
microseconds go", fourth round).
"""

from __future__ import annotations

import argparse
import copy
import ctypes as ct
import os
import sys
import time

import numba
import numpy as np

from rlwpr import LWPR
from rlwpr import _kernels as K
from rlwpr.network import _entry_points

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from c_library_ab import CLWPR, _streams, load_library


@numba.njit(nogil=True)
def _loop(F, G, S, prm, lay, ws, X, Y, s, e, out):
    for i in range(s, e):
        K.update(F, G, S, prm, lay, ws, X[i], Y[i], out)
    return 0


def _state(m: LWPR) -> tuple:
    return m._F.copy(), m._G.copy(), m._S.copy(), m._prm.copy(), m._lay, m._ws.copy()


def _entry_loop(upf, st, rows, s: int, e: int, out, junk=None) -> float:
    """µs per call of the entry point ``upf`` over rows s..e; with ``junk``, a
    ``sorted(junk)`` after every call (its own time is the caller's to subtract)."""
    t = time.thread_time()
    if junk is None:
        for i in range(s, e):
            x, y = rows[i]
            upf(*st, x, y, out)
    else:
        for i in range(s, e):
            x, y = rows[i]
            upf(*st, x, y, out)
            sorted(junk)
    return (time.thread_time() - t) / (e - s) * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=29)
    ap.add_argument("--calls", type=int, default=500)
    a = ap.parse_args()
    X, Y, kw, _ = _streams("2d")
    n_train = 5000
    need = n_train + a.rounds * a.calls
    if need > len(X):
        ap.error(f"--rounds × --calls must be at most {len(X) - n_train} (the stream's rows)")
    lib = load_library(os.environ.get("RLWPR_LWPR_C_LIB"))
    X, Y = np.ascontiguousarray(X), np.ascontiguousarray(Y)
    m = LWPR(2, 1, **kw)
    vp = ct.c_void_p
    outc = np.zeros(1)
    po = vp(outc.ctypes.data)
    c = CLWPR(lib, 2, 1, **kw) if lib is not None else None
    for i in range(n_train):
        m.update(X[i], Y[i])
        if c is not None:
            lib.lwpr_update(c.ptr, vp(X[i].ctypes.data), vp(Y[i].ctypes.data), po, None)
    upf = _entry_points()[0]
    Xr, Yr = X[n_train:need].copy(), Y[n_train:need].copy()
    rows = [(Xr[i].copy(), Yr[i].copy()) for i in range(len(Xr))]
    rows_c = [(vp(x.ctypes.data), vp(y.ctypes.data)) for x, y in rows]
    out = np.zeros(1)
    _loop(*_state(m), Xr, Yr, 0, 1, out)  # compile
    junk = list(np.random.default_rng(0).random(50))
    t = time.thread_time()
    for _ in range(20000):
        sorted(junk)
    work = (time.thread_time() - t) / 20000 * 1e6
    res: dict[str, list[float]] = {k: [] for k in (
        "compiled loop", "entry point", "entry point + Python work", "update(x, y, out=)", "C")}
    for r in range(a.rounds):
        s, e = r * a.calls, (r + 1) * a.calls
        st = _state(m)
        t = time.thread_time()
        _loop(*st, Xr, Yr, s, e, out)
        res["compiled loop"].append((time.thread_time() - t) / a.calls * 1e6)
        res["entry point"].append(_entry_loop(upf, _state(m), rows, s, e, out))
        res["entry point + Python work"].append(
            _entry_loop(upf, _state(m), rows, s, e, out, junk) - work)
        m2 = copy.deepcopy(m)
        upd = m2.update
        t = time.thread_time()
        for i in range(s, e):
            x, y = rows[i]
            upd(x, y, out=out)
        res["update(x, y, out=)"].append((time.thread_time() - t) / a.calls * 1e6)
        if c is not None:  # the C model continues its stream (it has no cheap copy)
            upc = lib.lwpr_update
            t = time.thread_time()
            for i in range(s, e):
                xp, yp = rows_c[i]
                upc(c.ptr, xp, yp, po, None)
            res["C"].append((time.thread_time() - t) / a.calls * 1e6)
    med = {k: float(np.median(v)) for k, v in res.items() if v}
    print(f"2-D stream, {m.num_rfs[0]} RFs after {n_train} updates; {a.rounds} rounds of "
          f"{a.calls} updates; medians (µs per update):")
    print("| way | µs | / compiled loop |" + (" / C |" if "C" in med else ""))
    print("|---|---|---|" + ("---|" if "C" in med else ""))
    for k, v in med.items():
        row = f"| {k} | {v:.2f} | {v / med['compiled loop']:.2f} |"
        if "C" in med:
            row += f" {v / med['C']:.2f} |"
        print(row)
    if "C" not in med:
        print("(no C column: set RLWPR_LWPR_C_LIB to the reference library to add it)")


if __name__ == "__main__":
    main()
