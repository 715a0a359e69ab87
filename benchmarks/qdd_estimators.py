"""Which q̈ estimator should ``rlwpr import`` use by default? Measured on three arms.

For each data set and each candidate estimator (:mod:`rlwpr.data.derivatives`):

* **q̈ error** against the true acceleration, nMSE (MSE / var(true q̈) per joint,
  mean over joints), where the truth is known: the simulated PUMA 560 at 100 Hz
  (``rlwpr.data.make_dataset``, closed loop, then measurement noise added to q, q̇,
  τ) and the synthetic 7-DoF arm logged at 1 kHz (:mod:`rlwpr.data.synthetic`:
  jittered stamps, stale rows, noise);
* **downstream LWPR test nMSE** on τ from (q, q̇, q̈ estimated), train and test both
  with the estimate (as a user's learner would be fed): PUMA (split by movements),
  the synthetic arm (last 30 % of the time) and the KUKA LWR log (one fold: the last
  two trajectories held out; skipped when ``../shared/realdata/kuka_lwr`` is absent).
  LWPR as ``rlwpr train`` configures it for an imported set (init_D 0.5, w_gen 0.2,
  inputs divided by their std), ``--epochs`` shuffled epochs (default 2 to keep
  the run to minutes; the docs' final figures use ``rlwpr train`` with its default 10).

Run: ``python benchmarks/qdd_estimators.py [--epochs 2] [--kuka PATH] [--quick]``.
Prints one table per data set.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from rlwpr.data import Dataset, import_log
from rlwpr.data.derivatives import estimator
from rlwpr.data.synthetic import synthetic_log, write_csv

CANDIDATES = [
    "difference",
    "butter-causal:cutoff_hz=10",
    "butter-causal:cutoff_hz=20",
    "butter-causal:cutoff_hz=40",
    "butter-zero-phase:cutoff_hz=5",
    "butter-zero-phase:cutoff_hz=10",
    "butter-zero-phase:cutoff_hz=20",
    "savgol:window_s=0.03",
    "savgol:window_s=0.05",
    "savgol:window_s=0.1",
]
DOWNSTREAM = ["butter-causal:cutoff_hz=20", "butter-zero-phase:cutoff_hz=10",
              "savgol:window_s=0.05", "difference"]

def kuka_log() -> str:
    """The KUKA LWR log: $RLWPR_KUKA_LWR (its folder), else ``shared/realdata/kuka_lwr`` one
    or two folders above the repository (a main checkout or a worktree)."""
    env = os.environ.get("RLWPR_KUKA_LWR")
    roots = [env] if env else [os.path.join(os.path.dirname(os.path.abspath(__file__)), *up,
                                            "shared", "realdata", "kuka_lwr")
                               for up in ((os.pardir, os.pardir), (os.pardir,) * 3)]
    for r in roots:
        if os.path.exists(os.path.join(r, "kuka_lwr_log.csv")):
            return os.path.join(r, "kuka_lwr_log.csv")
    return os.path.join(roots[0], "kuka_lwr_log.csv")



def nmse(pred: np.ndarray, true: np.ndarray) -> float:
    return float(np.mean(np.mean((pred - true) ** 2, 0) / np.var(true, 0)))


def lwpr_nmse(ds: Dataset, epochs: int, seed: int = 0) -> float:
    from rlwpr.experiments.e1 import _evaluate, train_with_curve
    from rlwpr.lwpr import LWPR

    tr, te = ds.train, ds.test
    X, Y = tr.inputs("q,qd,qdd"), tr.targets("tau")
    Xt, Yt = te.inputs("q,qd,qdd"), te.targets("tau")
    m = LWPR(X.shape[1], Y.shape[1], init_D=0.5, w_gen=0.2)
    ev = {"train": (X[:1000], Y[:1000], tr.movement[:1000]), "test": (Xt, Yt, te.movement)}
    train_with_curve(m, X, Y, tr.movement, epochs * len(X), epochs * len(X), ev, seed=seed)
    return _evaluate(m, Xt, Yt, te.movement)[0]


def with_qdd(ds: Dataset, spec: str) -> Dataset:
    """``ds`` with q̈ replaced by the estimate from its (noisy) q̇, per movement."""
    est = estimator(spec)
    qdd = np.empty_like(ds.qd)
    for mv in ds.movements:
        s = ds.movement == mv
        qdd[s] = est.derivative(ds.t[s], ds.qd[s])
    data = {k: np.asarray(v) for k, v in ds.data.items()}
    data["qdd"] = qdd
    return Dataset(data, dict(ds.generation), dict(ds.fields), dict(ds.defaults))


def puma_case(quick: bool) -> tuple[Dataset, np.ndarray]:
    from rlwpr.data import make_dataset

    n = 6000 if quick else 20000
    base = make_dataset(n_samples=n, seed=0, n_test=n // 5)
    rng = np.random.default_rng(1)
    data = {k: np.asarray(v) for k, v in base.data.items() if k in
            ("t", "movement", "is_test", "q", "qd", "qdd", "tau")}
    true_qdd = data["qdd"].copy()
    data["q"] = data["q"] + 1e-4 * rng.standard_normal(data["q"].shape)
    data["qd"] = data["qd"] + 0.01 * rng.standard_normal(data["qd"].shape)
    data["tau"] = data["tau"] + 0.1 * rng.standard_normal(data["tau"].shape)
    return Dataset(data, {"case": "puma"}, None, {"inputs": "q,qd,qdd", "target": "tau"}), true_qdd


def synthetic_case(quick: bool, tmp: str) -> tuple[str, dict]:
    log = synthetic_log(20.0 if quick else 60.0, 1000.0, seed=0)
    path = os.path.join(tmp, "synthetic7.csv")
    write_csv(path, log, trajectory=False)
    return path, log


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--kuka", default=None, help="the KUKA CSV (default: kuka_log())")
    ap.add_argument("--quick", action="store_true", help="smaller data sets (a smoke run)")
    ap.add_argument("--tmp", default="/tmp")
    ap.add_argument("--no-lwpr", action="store_true", help="q̈ errors only")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    a.kuka = a.kuka or kuka_log()

    print(f"# q̈ estimators; downstream LWPR with {a.epochs} shuffled epochs\n")
    print("## simulated PUMA 560, 100 Hz, noise q 1e-4 rad, qd 0.01 rad/s, tau 0.1 N m")
    ds, true_qdd = puma_case(a.quick)
    print("| estimator | q̈ nMSE vs truth | LWPR test nMSE |\n|---|---|---|")
    for spec in CANDIDATES:
        d = with_qdd(ds, spec)
        e = nmse(d.qdd, true_qdd)
        lw = (f"{lwpr_nmse(d, a.epochs):.4f}" if spec in DOWNSTREAM and not a.no_lwpr
              else "")
        print(f"| {spec} | {e:.4f} | {lw} |", flush=True)
    print(f"| true q̈ (noise-free) | 0 | "
          f"{'' if a.no_lwpr else f'{lwpr_nmse(with_true(ds, true_qdd), a.epochs):.4f}'} |")

    print("\n## synthetic 7-DoF arm, 1 kHz, jitter ±10 % of the step, 1 % stale rows, "
          "no q̈ column; time split 70/30")
    path, log = synthetic_case(a.quick, a.tmp)
    print("| estimator | q̈ nMSE vs truth | LWPR test nMSE |\n|---|---|---|")
    for spec in CANDIDATES:
        d = import_log(path, estimator=spec, test=0.3)
        # the truth at the kept rows: the import keeps rows in order, dropping stale ones
        keep = _kept_rows(log)
        e = nmse(d.qdd, log["qdd_true"][keep])
        lw = (f"{lwpr_nmse(d, a.epochs):.4f}" if spec in DOWNSTREAM and not a.no_lwpr
              else "")
        print(f"| {spec} | {e:.4f} | {lw} |", flush=True)

    if os.path.exists(a.kuka) and not a.no_lwpr:
        print("\n## KUKA LWR (real), 100 Hz; test: the last two trajectories")
        print("| estimator | LWPR test nMSE |\n|---|---|")
        for spec in DOWNSTREAM:
            d = import_log(a.kuka, estimator=spec, test=0.2)
            print(f"| {spec} | {lwpr_nmse(d, a.epochs):.4f} |", flush=True)
    else:
        print(f"\nKUKA LWR skipped: {a.kuka} not found", file=sys.stderr)
    print(f"\n({time.perf_counter() - t0:.0f} s)")
    return 0


def with_true(ds: Dataset, qdd: np.ndarray) -> Dataset:
    data = {k: np.asarray(v) for k, v in ds.data.items()}
    data["qdd"] = qdd
    return Dataset(data, dict(ds.generation), dict(ds.fields), dict(ds.defaults))


def _kept_rows(log: dict) -> np.ndarray:
    same = np.all(np.hstack([log["q"], log["qd"], log["tau"]])[1:] ==
                  np.hstack([log["q"], log["qd"], log["tau"]])[:-1], axis=1)
    return np.flatnonzero(np.r_[True, ~same])


if __name__ == "__main__":
    sys.exit(main())
