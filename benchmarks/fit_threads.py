"""fit with the outputs in parallel threads against one thread (prints markdown).

    python benchmarks/fit_threads.py [--rounds 3] [--epochs 1] [--rows 30000]

E1's data set (``configs/paper.json`` dataset, seed 0, ``--rows`` samples), LWPR with
E1's parameters on (q_d, q̇_d, q̈_d) → 6 torques, a fresh network per fit. Rounds
alternate ``numba.set_num_threads(1)`` and ``(2)`` in one process; every fit's state is
compared with the one-thread state of its round (it must be equal bit for bit:
``Network._learn_outputs``). Wall seconds per fit, the median and range of the ratios.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numba
import numpy as np

from rlwpr import LWPR
from rlwpr.datasets import make_dataset
from rlwpr.experiments.reproduce import load_config


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--epochs", type=int, default=1)
    ap.add_argument("--rows", type=int, default=30000)
    a = ap.parse_args(argv)
    for name in ("rounds", "epochs"):
        if getattr(a, name) < 1:
            ap.error(f"--{name} must be a positive integer, got {getattr(a, name)}")
    if a.rows < 4000:
        ap.error(f"--rows must be at least 4000 (2000 of them are test rows), got {a.rows}")
    if numba.config.NUMBA_NUM_THREADS < 2:
        print("skipped: numba has one thread here (NUMBA_NUM_THREADS=1)")
        return 0
    ds = make_dataset(n_samples=a.rows, seed=0, n_test=2000)
    X, Y = ds.train.inputs("q_d,qd_d,qdd_d"), ds.train.targets()
    params = load_config()["e1"]["lwpr"]["params"]
    secs: dict[int, list[float]] = {1: [], 2: []}
    before = numba.get_num_threads()
    try:
        for _ in range(a.rounds):
            states = {}
            for threads in (1, 2):
                numba.set_num_threads(threads)
                m = LWPR(X.shape[1], Y.shape[1], **params)
                t = time.perf_counter()
                m.fit(X, Y, epochs=a.epochs, seed=0)
                secs[threads].append(time.perf_counter() - t)
                states[threads] = (m._F, m._G, m._S)
            if not all(np.array_equal(u, v) for u, v in zip(*states.values(), strict=True)):
                print("error: the two-thread state differs from the one-thread state")
                return 1
    finally:
        numba.set_num_threads(before)
    ratios = [b / c for b, c in zip(secs[1], secs[2], strict=True)]
    print(f"LWPR {X.shape[1]} → {Y.shape[1]}, {X.shape[0]} rows × {a.epochs} epoch(s), "
          f"{min(m.num_rfs)}-{max(m.num_rfs)} RFs per output; states equal")
    print("| threads | s per fit (median) | range |\n|---|---|---|")
    for k, v in secs.items():
        print(f"| {k} | {statistics.median(v):.2f} | {min(v):.2f}-{max(v):.2f} |")
    print(f"speed-up (1 thread / 2 threads, per round): median {statistics.median(ratios):.2f}, "
          f"range {min(ratios):.2f}-{max(ratios):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
