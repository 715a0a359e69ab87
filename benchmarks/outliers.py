"""Outliers in a stream: RF growth and error with and without the robust mode.

    python benchmarks/outliers.py

2-D cross stream (20,000 samples, noise σ = 0.05); every 1000th target
replaced by 1e6 (learned unless robust) or 1e80 (refused: beyond VALUE_MAX).
RLWPR: an ordered stream, median absolute error over its second half.
Numbers in docs/robustness.md.
"""

from __future__ import annotations

import numpy as np

from rlwpr import LWPR, RFWR, RLWPR

KW = {"init_D": 50.0, "init_alpha": 250.0, "w_gen": 0.2}


def cross(X):
    return np.maximum.reduce([np.exp(-10 * X[:, 0] ** 2), np.exp(-50 * X[:, 1] ** 2),
                              1.25 * np.exp(-5 * (X ** 2).sum(1))])


def stream(model, X, Y):
    """Update sample by sample; returns (predictions while learning, refused count)."""
    out, refused = np.zeros(len(X)), 0
    for i, (x, y) in enumerate(zip(X, Y, strict=True)):
        try:
            out[i] = model.update(x, y)[0]
        except ValueError:
            refused += 1
    return out, refused


def main() -> None:
    rng = np.random.default_rng(0)
    N = 20000
    X = rng.uniform(-1, 1, (N, 2))
    Y = cross(X) + rng.normal(0, 0.05, N)
    Xt = rng.uniform(-1, 1, (2000, 2))
    print("| model | outlier | robust | RFs | test MSE | refused | state finite |")
    print("|---|---|---|---|---|---|---|")
    for cls in (LWPR, RFWR):
        for big in (None, 1e6, 1e80):
            for rob in (None, 5.0):
                m = cls(2, 1, robust=rob, **KW)
                Yo = Y.copy()
                if big:
                    Yo[500::1000] = big
                _, refused = stream(m, X, Yo)
                mse = float(np.mean((m.predict(Xt)[:, 0] - cross(Xt)) ** 2))
                fin = all(np.isfinite(a).all() for a in m._state().values())
                print(f"| {cls.__name__} | {big} | {rob} | {m.num_rfs[0]} | {mse:.5f} | "
                      f"{refused} | {fin} |")
    t = np.arange(N) * 0.01
    Xs = np.c_[np.sin(t), np.cos(0.7 * t)]
    Ys = np.sin(t) * np.cos(0.7 * t) + 0.01 * rng.normal(size=N)
    print("\n| RLWPR | outlier | robust | RFs | median abs error, 2nd half |")
    print("|---|---|---|---|---|")
    for big in (None, 1e6):
        for rob in (None, 5.0):
            m = RLWPR(2, 1, robust=rob, **KW)
            Yo = Ys.copy()
            if big:
                Yo[500::1000] = big
            P, _ = stream(m, Xs, Yo)
            err = float(np.median(np.abs(P[N // 2:] - Ys[N // 2:])))
            print(f"| RLWPR | {big} | {rob} | {m.num_rfs[0]} | {err:.4f} |")


if __name__ == "__main__":
    main()
