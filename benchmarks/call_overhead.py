"""Per-call cost of predict/update on the 2-D cross model, as the best of many loops.

    python benchmarks/call_overhead.py
    python benchmarks/call_overhead.py --base main [--rounds 9]   # A/B in one process

The best (minimum) mean over 40 loops of 500 calls is far less sensitive to a
loaded machine than a median of single calls; it is what the thread-safety
work (per-thread scratch, writer lock, version check; docs/robustness.md) was
measured with, before and after. Times are CPU time of this thread
(``time.thread_time``).

``--base REF``: this source tree and the package at git ref REF imported side by side
(``benchmarks/kernel_ab.py`` copies them as ``rlwpr_head`` / ``rlwpr_base``), the same
models trained in both, and the calls timed in alternating rounds; prints each version's
median µs per call and the median per-round ratio head / base with its range. The
call is the control loop's: float64 rows, ``out=`` given (LWPR/RFWR ``predict``,
RLWPR ``predict_one(x, advance=False)``, ``update``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def cross(X):
    return np.maximum.reduce([np.exp(-10 * X[:, 0] ** 2), np.exp(-50 * X[:, 1] ** 2),
                              1.25 * np.exp(-5 * (X ** 2).sum(1))])


def best_us(f, args, reps=40):
    """Minimum over ``reps`` loops of the mean time of f(*a) for a in args, µs."""
    b = float("inf")
    for _ in range(reps):
        t = time.thread_time()
        for a in args:
            f(*a)
        b = min(b, (time.thread_time() - t) / len(args))
    return b * 1e6


def _calls(pkg, name, X, Y):
    """(predict, update) callables on a model of class ``name`` of package pkg trained on
    5,000 samples, and their argument lists."""
    cls = getattr(pkg, name)
    m = cls(2, 1, init_D=50.0, init_alpha=250.0, w_gen=0.2)
    for x, y in zip(X[:5000], Y[:5000], strict=True):
        m.update(x, y)
    out = np.empty(1)
    if name == "RLWPR":
        def pred(x, m=m, out=out):
            return m.predict_one(x, advance=False, out=out)
    else:
        def pred(x, m=m, out=out):
            return m.predict(x, out=out)

    def upd(x, y, m=m, out=out):
        return m.update(x, y, out=out)

    probe = [(np.ascontiguousarray(x),) for x in X[:500]]
    pairs = [(np.ascontiguousarray(x), np.ascontiguousarray(y))
             for x, y in zip(X[5000:], Y[5000:], strict=True)]
    return pred, upd, probe, pairs


def single() -> None:
    import rlwpr

    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (5500, 2))
    Y = cross(X)[:, None]
    print("| model | us/predict | us/update |")
    print("|---|---|---|")
    for name in ("LWPR", "RFWR", "RLWPR"):
        pred, upd, probe, pairs = _calls(rlwpr, name, X, Y)
        print(f"| {name} | {best_us(pred, probe):.2f} | {best_us(upd, pairs, 10):.2f} |")


def ab(base: str, rounds: int) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _table import ratio_row
    from kernel_ab import _copy_package

    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (5000 + 500 * rounds * 2, 2))
    Y = cross(X)[:, None]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        _copy_package(tmp, "rlwpr_base", base)
        _copy_package(tmp, "rlwpr_head", None)
        sys.path.insert(0, str(tmp))
        tags = ("rlwpr_base", "rlwpr_head")
        pk = {t: importlib.import_module(t) for t in tags}
        print(f"| model | call | base {base} µs | this tree µs | this / base (median) | range |")
        print("|---|---|---|---|---|---|")
        for name in ("LWPR", "RFWR", "RLWPR"):
            c = {t: _calls(pk[t], name, X, Y) for t in tags}
            res: dict[str, dict[str, list[float]]] = {"predict": {t: [] for t in tags},
                                                      "update": {t: [] for t in tags}}
            for r in range(rounds):
                for t in tags:
                    pred, upd, probe, pairs = c[t]
                    res["predict"][t].append(best_us(pred, probe, 3))
                    seg = pairs[r * 500:(r + 1) * 500]
                    res["update"][t].append(best_us(upd, seg, 1))
            for call, v in res.items():
                print(ratio_row(f"{name} | {call}", v["rlwpr_base"], v["rlwpr_head"]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default=None, help="git ref to compare with, in one process")
    ap.add_argument("--rounds", type=int, default=9)
    a = ap.parse_args()
    if a.base:
        ab(a.base, a.rounds)
    else:
        single()


if __name__ == "__main__":
    main()
