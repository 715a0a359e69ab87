"""Per-call cost of predict/update on the 2-D cross model, as the best of many loops.

    python benchmarks/call_overhead.py

The best (minimum) mean over 40 loops of 500 calls is far less sensitive to a
loaded machine than a median of single calls; it is what the thread-safety
work (per-thread scratch, writer lock, version check; docs/robustness.md) was
measured with, before and after.
"""

from __future__ import annotations

import time

import numpy as np

from rlwpr import LWPR, RFWR, RLWPR


def cross(X):
    return np.maximum.reduce([np.exp(-10 * X[:, 0] ** 2), np.exp(-50 * X[:, 1] ** 2),
                              1.25 * np.exp(-5 * (X ** 2).sum(1))])


def best_us(f, args, reps=40):
    """Minimum over ``reps`` loops of the mean time of f(*a) for a in args, µs."""
    b = float("inf")
    for _ in range(reps):
        t = time.perf_counter()
        for a in args:
            f(*a)
        b = min(b, (time.perf_counter() - t) / len(args))
    return b * 1e6


def main() -> None:
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (5000, 2))
    Y = cross(X)[:, None]
    print("| model | us/predict | us/update |")
    print("|---|---|---|")
    for cls in (LWPR, RFWR, RLWPR):
        m = cls(2, 1, init_D=50.0, init_alpha=250.0, w_gen=0.2)
        for x, y in zip(X, Y, strict=True):
            m.update(x, y)
        probe = [(np.ascontiguousarray(x),) for x in X[:500]]
        f = (lambda x, m=m: m.predict_one(x, advance=False)) if cls is RLWPR else m.predict
        out = np.empty(1)
        pairs = [(np.ascontiguousarray(x), np.ascontiguousarray(y))
                 for x, y in zip(X[:500], Y[:500], strict=True)]
        up = best_us(lambda x, y, m=m, out=out: m.update(x, y, out=out), pairs, 10)
        print(f"| {cls.__name__} | {best_us(f, probe):.2f} | {up:.2f} |")


if __name__ == "__main__":
    main()
