"""rlwpr.LWPR beside the reference LWPR C library, both called from Python, in one process.

    RLWPR_LWPR_C_LIB=/path/to/liblwpr.so python benchmarks/c_library_ab.py [--rounds 9]
    python benchmarks/c_library_ab.py --lib /path/to/liblwpr.so --cases 2d

The C library is not part of this project: build it yourself from its own sources
(a shared library exporting ``lwpr_init_model``, ``lwpr_update``, ``lwpr_predict``,
``lwpr_set_init_D_spherical``, ``lwpr_set_init_alpha``, ``lwpr_free_model``) and point
``RLWPR_LWPR_C_LIB`` or ``--lib`` at it; without it this script prints one line and
exits 0. C is called through ``ctypes`` with its arguments prepared once (pointers to
preallocated rows): the cheapest way Python can call it. rlwpr is called the way a
control loop calls it: ``model.update(x, y, out=buf)`` and ``model.predict(x, out=buf)``
with float64 rows.

Both models get the same parameters and the same stream; the RF counts and the largest
prediction difference are printed (the two are the same algorithm: tests/test_reference_c.py).
Timing: ``--rounds`` rounds, each timing ``--calls`` calls of C update, rlwpr update, C
predict, rlwpr predict one after the other (the update calls continue the stream, so both
models keep learning alike); times are CPU time of this thread (``time.thread_time``:
a shared machine's preemption is not counted); the figure is the median over rounds of
the per-round ratio rlwpr / C, with its range. On a loaded machine only these in-process ratios mean
something. Cases: ``2d`` (the 2-D cross of learner_speed.py, ~20-60 RFs), ``21d`` (21
inputs on a 4-D manifold, 6 outputs, hundreds of RFs per output; ~1-2 min),
``21d-large`` (the same stream with narrower RFs, ``init_D`` 8: ~3,500 RFs per output
after 7,500 updates; ~3-5 min, most of it the C library's training).
"""

from __future__ import annotations

import argparse
import ctypes as ct
import os
import sys
import time

import numpy as np

from rlwpr import LWPR

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _table import ratio_row


class _CModel(ct.Structure):
    """The head of the C library's LWPR_Model (lwpr.h), up to the sub-model array."""

    _fields_ = [("nIn", ct.c_int), ("nInStore", ct.c_int), ("nOut", ct.c_int),
                ("n_data", ct.c_int), ("mean_x", ct.c_void_p), ("var_x", ct.c_void_p),
                ("name", ct.c_char_p), ("diag_only", ct.c_int), ("meta", ct.c_int),
                ("meta_rate", ct.c_double), ("penalty", ct.c_double),
                ("init_alpha", ct.c_void_p), ("norm_in", ct.c_void_p),
                ("norm_out", ct.c_void_p), ("init_D", ct.c_void_p), ("init_M", ct.c_void_p),
                ("w_gen", ct.c_double), ("w_prune", ct.c_double),
                ("init_lambda", ct.c_double), ("final_lambda", ct.c_double),
                ("tau_lambda", ct.c_double), ("init_S2", ct.c_double),
                ("add_threshold", ct.c_double), ("kernel", ct.c_int), ("update_D", ct.c_int),
                ("sub", ct.c_void_p), ("ws", ct.c_void_p), ("storage", ct.c_void_p),
                ("xn", ct.c_void_p), ("yn", ct.c_void_p), ("_pad", ct.c_char * 256)]


class _CSub(ct.Structure):
    """LWPR_SubModel (lwpr.h)."""

    _fields_ = [("numRFS", ct.c_int), ("numPointers", ct.c_int), ("n_pruned", ct.c_int),
                ("rf", ct.c_void_p), ("model", ct.c_void_p)]


def load_library(path: str | None) -> ct.CDLL | None:
    """The C library at ``path`` (or $RLWPR_LWPR_C_LIB) with its signatures, or None."""
    path = path or os.environ.get("RLWPR_LWPR_C_LIB")
    if not path or not os.path.exists(path):
        return None
    lib = ct.CDLL(path)
    vp, d = ct.c_void_p, ct.c_double
    lib.lwpr_init_model.argtypes = [vp, ct.c_int, ct.c_int, ct.c_char_p]
    lib.lwpr_update.argtypes = [vp, vp, vp, vp, vp]
    lib.lwpr_predict.argtypes = [vp, vp, d, vp, vp, vp]
    lib.lwpr_predict.restype = None
    lib.lwpr_set_init_D_spherical.argtypes = [vp, d]
    lib.lwpr_set_init_alpha.argtypes = [vp, d]
    lib.lwpr_free_model.argtypes = [vp]
    return lib


class CLWPR:
    """A C-library model with the parameters rlwpr's LWPR(n, m, **kw) gets."""

    def __init__(self, lib: ct.CDLL, n: int, m: int, init_D: float, init_alpha: float,
                 w_gen: float) -> None:
        self.lib, self.n, self.m = lib, n, m
        self.model = _CModel()
        if not lib.lwpr_init_model(ct.byref(self.model), n, m, b"bench"):
            raise RuntimeError("lwpr_init_model failed")
        lib.lwpr_set_init_D_spherical(ct.byref(self.model), init_D)
        lib.lwpr_set_init_alpha(ct.byref(self.model), init_alpha)
        self.model.w_gen = w_gen
        self.ptr = ct.addressof(self.model)

    def num_rfs(self) -> list[int]:
        size = ct.sizeof(_CSub)
        return [_CSub.from_address(self.model.sub + j * size).numRFS for j in range(self.m)]

    def __del__(self) -> None:
        self.lib.lwpr_free_model(ct.byref(self.model))


def _streams(case: str):
    rng = np.random.default_rng(0)
    if case == "2d":
        X = rng.uniform(-1, 1, (20000, 2))
        f = np.maximum.reduce([np.exp(-10 * X[:, 0] ** 2), np.exp(-50 * X[:, 1] ** 2),
                               1.25 * np.exp(-5 * (X ** 2).sum(1))])
        Y = (f + rng.normal(0, 0.05, len(X)))[:, None]
        return X, Y, dict(init_D=50.0, init_alpha=250.0, w_gen=0.2), 5000
    r = np.random.default_rng(1234)
    A, b, C = r.normal(0, 1, (21, 4)), r.uniform(0, np.pi, 21), r.normal(0, 1, (6, 4))
    large = case == "21d-large"
    Z = rng.uniform(-1, 1, (10000 if large else 8000, 4))
    X = np.sin(Z @ A.T + b)
    Y = np.sin(Z @ C.T) + rng.normal(0, 0.02, (len(Z), 6))
    if large:  # narrower RFs: ~3,500 per output, the size of the 21-input model
        return X, Y, dict(init_D=8.0, init_alpha=5.0, w_gen=0.2), 7500
    return X, Y, dict(init_D=2.0, init_alpha=5.0, w_gen=0.2), 3000


def _loop_c_update(lib, ptr, rows):
    upd = lib.lwpr_update
    t = time.thread_time()
    for xp, yp, op in rows:
        upd(ptr, xp, yp, op, None)
    return (time.thread_time() - t) / len(rows) * 1e6


def _loop_c_predict(lib, ptr, rows):
    pred = lib.lwpr_predict
    t = time.thread_time()
    for xp, op in rows:
        pred(ptr, xp, 0.001, op, None, None)
    return (time.thread_time() - t) / len(rows) * 1e6


def _loop_update(m, rows, out):
    upd = m.update
    t = time.thread_time()
    for x, y in rows:
        upd(x, y, out=out)
    return (time.thread_time() - t) / len(rows) * 1e6


def _loop_predict(m, rows, out):
    pred = m.predict
    t = time.thread_time()
    for x in rows:
        pred(x, out=out)
    return (time.thread_time() - t) / len(rows) * 1e6


def run_case(lib, case: str, rounds: int, calls: int) -> None:
    X, Y, kw, n_train = _streams(case)
    n, m = X.shape[1], Y.shape[1]
    c = CLWPR(lib, n, m, **kw)
    py = LWPR(n, m, **kw)
    X = np.ascontiguousarray(X)
    Y = np.ascontiguousarray(Y)
    outc = np.zeros(m)
    outp = np.zeros(m)
    vp = ct.c_void_p
    po = vp(outc.ctypes.data)
    for i in range(n_train):
        lib.lwpr_update(c.ptr, vp(X[i].ctypes.data), vp(Y[i].ctypes.data), po, None)
        py.update(X[i], Y[i])
    probe = X[n_train - 500:n_train]  # where both models have RFs
    Pc = np.zeros((len(probe), m))
    for i, x in enumerate(probe):
        lib.lwpr_predict(c.ptr, vp(x.ctypes.data), 0.001, vp(Pc[i].ctypes.data), None, None)
    diff = float(np.abs(py.predict(probe) - Pc).max())
    print(f"\n{case}: {n} inputs, {m} outputs, after {n_train} updates RFs C {c.num_rfs()} "
          f"rlwpr {py.num_rfs}; max |prediction difference| {diff:.1e} (predictions up to "
          f"{float(np.abs(Pc).max()):.2f})")
    rows_py = [(X[i].copy(), Y[i].copy()) for i in range(n_train, n_train + rounds * calls)]
    keep = [(x, y, vp(x.ctypes.data), vp(y.ctypes.data)) for x, y in rows_py]
    rows_c = [(xp, yp, po) for _, _, xp, yp in keep]
    prow_py = [probe[i % len(probe)].copy() for i in range(calls)]
    prow_c = [(vp(x.ctypes.data), po) for x in prow_py]
    res = {"update": [], "predict": []}
    for r in range(rounds):
        s = slice(r * calls, (r + 1) * calls)
        tc = _loop_c_update(lib, c.ptr, rows_c[s])
        tp = _loop_update(py, rows_py[s], outp)
        res["update"].append((tc, tp))
        tc = _loop_c_predict(lib, c.ptr, prow_c)
        tp = _loop_predict(py, prow_py, outp)
        res["predict"].append((tc, tp))
    print(f"RFs at the end: C {c.num_rfs()} rlwpr {py.num_rfs}")
    print("| call | C µs (median) | rlwpr µs (median) | rlwpr / C median | range over rounds |")
    print("|---|---|---|---|---|")
    for k, v in res.items():
        print(ratio_row(k, [q for q, _ in v], [p for _, p in v]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lib", default=None, help="path of the C library (else $RLWPR_LWPR_C_LIB)")
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--calls", type=int, default=500)
    ap.add_argument("--cases", nargs="*", default=["2d", "21d"],
                    choices=["2d", "21d", "21d-large"])
    a = ap.parse_args()
    lib = load_library(a.lib)
    if lib is None:
        print("c_library_ab: skipped (no C library: set RLWPR_LWPR_C_LIB or pass --lib)")
        sys.exit(0)
    for case in a.cases:
        run_case(lib, case, a.rounds, a.calls if case == "2d" else max(
            20 if case == "21d" else 8, a.calls // (25 if case == "21d" else 60)))


if __name__ == "__main__":
    main()
