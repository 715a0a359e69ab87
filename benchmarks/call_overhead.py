"""Per-call cost of predict/update on the 2-D cross model (and of the semiparametric
model of the planar 2-link arm), as the best of many loops.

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
RLWPR ``predict_one(x, advance=False)``, ``update``); ``SemiparametricDynamics``
``predict(x)`` and ``update(x, tau)`` (one sample (3n,), n = 2) with each residual of
``SEMIPARAMETRIC``, trained by ``fit`` on 1,200 samples of 4 smooth trajectories.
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


#: The residual learners of the semiparametric rows.
SEMIPARAMETRIC = ("lwpr", "rlwpr", "none")


def _planar_arm(pkg, n: int):
    """n samples (x = (q, q̇, q̈), τ) of 4 smooth trajectories of the planar arm, τ from a
    20 % heavier truth plus a configuration-dependent error (something for the residual)."""
    robot = pkg.robots.from_urdf(pkg.robots.example_urdf("planar2"))
    t = np.arange(n // 4) * 0.01
    X = []
    for k in range(4):
        w = np.array([0.7 * (k + 1), 1.3])
        q = np.stack([np.sin(w[0] * t + k), 0.8 * np.cos(w[1] * t + 0.5 * k)], axis=1)
        qd = np.stack([w[0] * np.cos(w[0] * t + k), -0.8 * w[1] * np.sin(w[1] * t + 0.5 * k)],
                      axis=1)
        qdd = -q * w ** 2
        X.append(np.hstack([q, qd, qdd]))
    X = np.vstack(X)
    Y = 1.2 * robot.inverse_dynamics(X[:, :2], X[:, 2:4], X[:, 4:]) + 0.3 * np.sin(X[:, :2])
    return X, Y, np.repeat(np.arange(4), n // 4)


def _semiparametric_calls(pkg, residual: str, n_update: int):
    """(predict, update) callables on a SemiparametricDynamics of the planar arm with the
    given residual learner, fitted on 1,200 samples, and their argument lists (500 probe
    rows; ``n_update`` further samples)."""
    X, Y, g = _planar_arm(pkg, 1200 + n_update)
    m = pkg.semiparametric.SemiparametricDynamics(pkg.robots.example_urdf("planar2"),
                                                  residual=residual)
    m.fit(X[:1200], Y[:1200], groups=g[:1200])
    probe = [(np.ascontiguousarray(x),) for x in X[:1200:2][:500]]
    pairs = [(np.ascontiguousarray(x), np.ascontiguousarray(y))
             for x, y in zip(X[1200:], Y[1200:], strict=True)]
    return m.predict, m.update, probe, pairs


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
    import rlwpr.robots  # (pinocchio: rlwpr[robots])
    import rlwpr.semiparametric

    for res in SEMIPARAMETRIC:
        pred, upd, probe, pairs = _semiparametric_calls(rlwpr, res, 500)
        print(f"| Semiparametric, {res} residual | {best_us(pred, probe, 10):.2f} | "
              f"{best_us(upd, pairs, 1):.2f} |")


def ab(base: str, rounds: int, only_sp: bool = False) -> None:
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
        for t in tags:  # (pinocchio: rlwpr[robots])
            importlib.import_module(f"{t}.robots")
            importlib.import_module(f"{t}.semiparametric")
        print(f"| model | call | base {base} µs | this tree µs | this / base (median) | range |")
        print("|---|---|---|---|---|---|")
        for name in (*(("LWPR", "RFWR", "RLWPR") if not only_sp else ()),
                     *(f"Semiparametric, {r} residual" for r in SEMIPARAMETRIC)):
            if name.startswith("Semiparametric"):
                res_name = name.split(", ")[1].split()[0]
                c = {t: _semiparametric_calls(pk[t], res_name, 500 * rounds) for t in tags}
            else:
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
    ap.add_argument("--semiparametric-only", action="store_true",
                    help="with --base: only the semiparametric rows")
    a = ap.parse_args()
    if a.base:
        ab(a.base, a.rounds, a.semiparametric_only)
    else:
        single()


if __name__ == "__main__":
    main()
