"""Each figure beside its bound: µs per call from Python, µs in the compiled kernel, and
(SSGPR) the bytes an update streams per sample against the machine's memory bandwidth.

    python benchmarks/bounds.py [--rounds 7] [--skip-ssgpr] [--skip-lwpr]

Times are CPU time of this thread (``time.thread_time``: a shared machine's preemption
is not counted), medians over ``--rounds`` interleaved rounds, with the range.

* LWPR, 2 inputs (the 2-D cross, 20-60 RFs) and 21 inputs (6 outputs): ``update(x, y,
  out=)`` and ``predict(x, out=)`` from Python, beside the compiled kernel called with
  the same arrays without the wrapper (the wrapper's share is the difference).
* SSGPR, 18 inputs, 6 outputs: 450 orthogonal features + linear (one factor R of
  n = 919) and the per-output variant (6 factors of n = 619): one sample per
  ``update`` and blocks of 10 (``update(X, Y)``), timed twice: five blocks right after
  the round's single updates (the first of them recomputes U = R⁻ᵀB, which single
  updates invalidate), and five blocks after an untimed one (U carried from block to
  block, as in a stream of batches, e.g. FEL's sample every 10 ms). Bytes per sample:
  the packed factor (n(n+1)/2 doubles per group) is read and written by the rotations
  and read by the back substitution, i.e. 3 × its size per sample and group for single
  updates and per block for blocks; the bound is those bytes at the measured bandwidth.
* Bandwidth: a numpy copy of 400 MB (bytes read + written per second; main memory), and
  of 3.4 MB, the size of one 919 factor (which fits in this machine's last-level cache:
  then the cache, not main memory, bounds the streaming).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rlwpr import LWPR, SSGPR
from rlwpr import _kernels as K
from rlwpr import _ssgpr_kernels as SK


def bandwidth(nbytes: int = 400_000_000, reps: int = 5) -> float:
    """Bytes read + written per second by a numpy copy of ``nbytes`` (best of reps)."""
    a = np.ones(nbytes // 8)
    b = np.empty_like(a)
    np.copyto(b, a)
    best = float("inf")
    for _ in range(reps):
        t = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t)
    return 2 * a.nbytes / best


def _rounds(fns: dict, rounds: int) -> dict:
    """fns: name → f(round) returning µs; interleaved; name → (median, min, max)."""
    res: dict[str, list[float]] = {k: [] for k in fns}
    for r in range(rounds):
        for k, f in fns.items():
            res[k].append(f(r))
    return {k: (float(np.median(v)), min(v), max(v)) for k, v in res.items()}


def _loop(f, args) -> float:
    t = time.thread_time()
    for a in args:
        f(*a)
    return (time.thread_time() - t) / len(args) * 1e6


def _lwpr_stream(case: str):
    rng = np.random.default_rng(0)
    if case == "2 inputs":
        X = rng.uniform(-1, 1, (30000, 2))
        f = np.maximum.reduce([np.exp(-10 * X[:, 0] ** 2), np.exp(-50 * X[:, 1] ** 2),
                               1.25 * np.exp(-5 * (X ** 2).sum(1))])
        return X, (f + rng.normal(0, 0.05, len(X)))[:, None], \
            dict(init_D=50.0, init_alpha=250.0, w_gen=0.2), 5000
    r = np.random.default_rng(1234)
    A, b, C = r.normal(0, 1, (21, 4)), r.uniform(0, np.pi, 21), r.normal(0, 1, (6, 4))
    Z = rng.uniform(-1, 1, (6000, 4))
    return np.sin(Z @ A.T + b), np.sin(Z @ C.T), dict(init_D=2.0, init_alpha=5.0,
                                                      w_gen=0.2), 3000


def lwpr_rows(rounds: int) -> None:
    print("\n| LWPR | RFs per output | update µs (Python) | update µs (kernel) | "
          "predict µs (Python) | predict µs (kernel) |")
    print("|---|---|---|---|---|---|")
    for case in ("2 inputs", "21 inputs"):
        _lwpr_case(case, rounds)


def _lwpr_case(case: str, rounds: int) -> None:
    X, Y, kw, n0 = _lwpr_stream(case)
    m = LWPR(X.shape[1], Y.shape[1], **kw)
    m.partial_fit(X[:n0], Y[:n0])
    calls = 500 if case == "2 inputs" else 40
    rows = [(x.copy(), y.copy()) for x, y in zip(X[n0:], Y[n0:], strict=True)]
    probe = [(x.copy(),) for x in X[:calls]]
    out = np.zeros(m.n_out)
    conf = np.zeros(m.n_out)
    m.update(*rows[0], out=out)
    m.predict(probe[0][0], out=out)

    def k_up(x, y):
        return K.update(m._F, m._G, m._S, m._prm, m._lay, m._ws, x, y, out)

    def k_pr(x):
        return K.predict_one(m._F, m._G, m._S, m._prm, m._lay, m._ws, x, 0.001, False,
                             False, out, conf)

    def seg(r, j):
        i = 1 + (2 * r + j) * calls
        return rows[i:i + calls]

    res = _rounds({
        "up": lambda r: _loop(lambda x, y: m.update(x, y, out=out), seg(r, 0)),
        "kup": lambda r: _loop(k_up, seg(r, 1)),
        "pr": lambda r: _loop(lambda x: m.predict(x, out=out), probe),
        "kpr": lambda r: _loop(k_pr, probe),
    }, rounds)
    cell = {k: f"{v[0]:.2f} ({v[1]:.2f}-{v[2]:.2f})" for k, v in res.items()}
    print(f"| {case} | {m.num_rfs[0]}-{max(m.num_rfs)} | {cell['up']} | {cell['kup']} | "
          f"{cell['pr']} | {cell['kpr']} |")


def ssgpr_rows(rounds: int, bw: float) -> None:
    """The SSGPR table (bw: main-memory bandwidth, bytes/s)."""
    bw_c = bandwidth(3_400_000, 200)
    print(f"cache bandwidth (numpy copy of 3.4 MB, read + write): {bw_c / 1e9:.1f} GB/s")
    print("\n| SSGPR | n per factor | call | µs/sample (Python) | µs/sample (kernel) | "
          "MB streamed/sample | at memory bandwidth µs | at cache bandwidth µs |")
    print("|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (4000, 18))
    Y = np.sin(2 * X[:, :6]) + X[:, 6:12]
    configs = {"450 orthogonal + linear": dict(n_features=450, orthogonal=True, linear=True),
               "per output, 300 + linear": dict(n_features=300, linear=True,
                                                length_scales=np.ones((6, 18)))}
    for name, kw in configs.items():
        _ssgpr_case(name, kw, X, Y, rounds, bw, bw_c)


def _ssgpr_case(name: str, kw: dict, X: np.ndarray, Y: np.ndarray, rounds: int,
                bw: float, bw_c: float) -> None:
    m = SSGPR(18, 6, **kw)
    m.update(X[:10], Y[:10])
    m.update(X[10], Y[10])
    n, G = m.n_basis, m.n_groups
    out = np.zeros(6)
    mb = 3 * G * n * (n + 1) / 2 * 8 / 1e6
    it = iter(range(20, 4000))

    def single(r):
        i = [next(it) for _ in range(8)]
        return _loop(lambda j: m.update(X[j], Y[j], out=out), [(j,) for j in i])

    def kernel(r):
        i = [next(it) for _ in range(8)]
        return _loop(lambda j: SK.update(m._Om, m._Rp, m._W, m._B, m._ratio, m._st, m._lam,
                                         X[j], Y[j], m._ws, out), [(j,) for j in i])

    def block(r, warm=False):
        i = next(it)
        for _ in range(49 + 10 * warm):
            next(it)
        if warm:  # an untimed block first: it recomputes U = R⁻ᵀB after the single updates
            m.update(X[i:i + 10], Y[i:i + 10])
            i += 10
        return _loop(lambda j: m.update(X[j:j + 10], Y[j:j + 10]),
                     [(j,) for j in range(i, i + 50, 10)]) / 10

    res = _rounds({"single": single, "kernel": kernel, "block": block,
                   "steady": lambda r: block(r, True)}, rounds)
    c = {k: f"{v[0]:.0f} ({v[1]:.0f}-{v[2]:.0f})" for k, v in res.items()}
    print(f"| {name} | {n} ({G} factor{'s' if G > 1 else ''}) | one sample | "
          f"{c['single']} | {c['kernel']} | {mb:.1f} | {mb / bw * 1e12:.0f} | "
          f"{mb / bw_c * 1e12:.0f} |")
    print(f"| {name} | {n} | blocks of 10 (the first after single updates recomputes U) | "
          f"{c['block']} | - | {mb / 10:.2f} | {mb / 10 / bw * 1e12:.0f} | "
          f"{mb / 10 / bw_c * 1e12:.0f} |")
    print(f"| {name} | {n} | blocks of 10, one after the other (U carried: the stream of "
          f"batches) | {c['steady']} | - | {mb / 10:.2f} | {mb / 10 / bw * 1e12:.0f} | "
          f"{mb / 10 / bw_c * 1e12:.0f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--skip-ssgpr", action="store_true")
    ap.add_argument("--skip-lwpr", action="store_true")
    a = ap.parse_args()
    bw = bandwidth()
    print(f"memory bandwidth (numpy copy of 400 MB, read + write): {bw / 1e9:.1f} GB/s")
    if not a.skip_lwpr:
        lwpr_rows(a.rounds)
    if not a.skip_ssgpr:
        ssgpr_rows(a.rounds, bw)


if __name__ == "__main__":
    main()
