"""µs per update / predict of rlwpr.SSGPR (18 inputs, 6 outputs, shared features) for
several sizes, A/B in one process: the configurations are timed in alternating rounds
(the machine may be shared; only ratios within one run are meaningful).

    python benchmarks/ssgpr_speed.py [--configs 300,400+lin,450+lin] [--rounds 5]

A configuration is ``D`` (n_features) with ``+lin`` for linear=True (2D + 19 basis
functions). Each round: 300 updates and 300 single-sample predictions per
configuration, on random data (the cost does not depend on the values); the
median over all rounds is printed, with the spread of the per-round medians.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rlwpr import LWPR, SSGPR


def _median_us(f, n: int) -> float:
    ts = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        f(i)
        ts[i] = time.perf_counter() - t0
    return float(np.median(ts) * 1e6)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", default="300,400+lin,450+lin,500+lin")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--lwpr", action="store_true", help="also time an LWPR(18, 6) as reference")
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    X, Y = rng.normal(size=(2000, 18)), rng.normal(size=(2000, 6))
    models = {}
    for c in a.configs.split(","):
        D, lin = int(c.split("+")[0]), c.endswith("+lin")
        m = SSGPR(18, 6, n_features=D, linear=lin, noise_var=1e-3)
        m.partial_fit(X[:500], Y[:500])
        models[c] = m
    if a.lwpr:
        lw = LWPR(18, 6, init_D=0.5, w_gen=0.2)
        for i in range(2000):
            lw.update(X[i], Y[i])
        models["LWPR"] = lw
    out = np.zeros(6)
    res: dict[str, dict[str, list[float]]] = {k: {"update": [], "predict": []} for k in models}
    for _ in range(a.rounds):
        for k, m in models.items():
            res[k]["update"].append(_median_us(lambda i, m=m: m.update(X[i], Y[i], out=out), 300))
            res[k]["predict"].append(_median_us(lambda i, m=m: m.predict(X[i], out=out), 300))
    print("| model | basis functions | µs/update | µs/predict |\n|---|---|---|---|")
    for k, m in models.items():
        u, p = np.array(res[k]["update"]), np.array(res[k]["predict"])
        nb = m.n_basis if isinstance(m, SSGPR) else "—"
        print(f"| {k} | {nb} | {np.median(u):.0f} ({u.min():.0f}–{u.max():.0f}) | "
              f"{np.median(p):.1f} ({p.min():.1f}–{p.max():.1f}) |")


if __name__ == "__main__":
    main()
