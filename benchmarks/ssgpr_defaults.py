"""SSGPR configurations a user would write, on several data sets: which one to make the default.

    python benchmarks/ssgpr_defaults.py --e1 DATASET.npz [--kuka DIR] [--configs a,b,...]
        [--train-rows N]

Data sets (each: train rows in time order, test = held-out whole trajectories):

* ``e1``: a data set of ``rlwpr dataset`` (desired q, q̇, q̈ → gravity-free torque, 18 → 6);
* ``kuka``: the real KUKA LWR log (``kuka_lwr_log.csv`` in DIR; q, q̇ and q̈ by a
  Savitzky-Golay derivative of q̇ → measured torque, 21 → 7; trajectories 0-7 train, 8-9
  test: a time split), skipped when DIR has no log;
* ``synthetic``: 6 inputs of very different scales (0.01 … 100) along random-walk
  trajectories, 2 smooth non-linear outputs with noise (σ 0.02).

Configurations (``--configs``):

* ``plain``: ``SSGPR(n_in, n_out, n_features=500)`` + ``fit_hyperparameters(X, Y,
  holdout=0)`` — the call of the docstring before 0.3, inputs as they come;
* ``plain_std``: the same on inputs divided by their std;
* ``plain_holdout``: plain features, ``fit_hyperparameters(X, Y)`` with the hold-out selection;
* ``row_std``: 450 orthogonal features + linear, inputs / std, hold-out 0.2, noise floor
  1e-8, 20,000 selection rows: the README's peers row, by hand;
* ``row_raw``: the same on raw inputs;
* ``preset``: ``SSGPR.from_data(X, Y)`` (raw inputs: the preset scales them itself).

Prints test nMSE (averaged over the outputs), hyper-parameter seconds, train seconds.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from rlwpr import SSGPR


def nmse(Y: np.ndarray, P: np.ndarray) -> float:
    v = Y.var(axis=0)
    return float((((Y - P) ** 2).mean(axis=0) / np.where(v > 1e-12, v, 1.0)).mean())


def e1_data(path: str) -> tuple[np.ndarray, ...]:
    from rlwpr.datasets import load_dataset

    ds = load_dataset(path)
    return ds.train.inputs(), ds.train.targets(), ds.test.inputs(), ds.test.targets()


def kuka_data(folder: str, split: str = "trajectories") -> tuple[np.ndarray, ...] | None:
    """The KUKA log as (X train, Y train, X test, Y test): ``split`` "trajectories"
    (0-7 train, 8-9 test) or "time" (the last 30 % of every trajectory held out)."""
    from scipy.signal import savgol_filter

    f = os.path.join(folder, "kuka_lwr_log.csv")
    if not os.path.exists(f):
        return None
    a = np.genfromtxt(f, delimiter=",", names=True)
    traj = a["traj"].astype(int)
    q = np.column_stack([a[f"q{i}"] for i in range(1, 8)])
    qd = np.column_stack([a[f"qd{i}"] for i in range(1, 8)])
    tau = np.column_stack([a[f"tau{i}"] for i in range(1, 8)])
    qdd = np.empty_like(qd)
    for t in np.unique(traj):
        s = traj == t
        qdd[s] = savgol_filter(qd[s], 21, 3, deriv=1, delta=0.0097, axis=0)
    X = np.hstack([q, qd, qdd])
    if split == "time":
        tr = np.zeros(len(traj), bool)
        for t in np.unique(traj):
            i = np.flatnonzero(traj == t)
            tr[i[: int(0.7 * len(i))]] = True
    else:
        tr = traj <= 7
    return X[tr], tau[tr], X[~tr], tau[~tr]


def synthetic_data(seed: int = 0) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    scales = np.array([0.01, 0.1, 1.0, 10.0, 100.0, 1.0])
    trajs = []
    for _ in range(60):
        u = np.cumsum(rng.normal(0, 0.05, (300, 6)), axis=0) + rng.uniform(-1, 1, 6)
        y = np.column_stack([np.sin(3 * u[:, 0]) + u[:, 1] * u[:, 2] + 0.5 * u[:, 3],
                             np.exp(-u[:, 4] ** 2) + 2 * u[:, 5]])
        trajs.append((u * scales, y + 0.02 * rng.standard_normal(y.shape)))
    X = np.vstack([t[0] for t in trajs])
    Y = np.vstack([t[1] for t in trajs])
    n = 48 * 300
    return X[:n], Y[:n], X[n:], Y[n:]


def run(cfg: str, Xtr: np.ndarray, Ytr: np.ndarray, Xte: np.ndarray, Yte: np.ndarray
        ) -> tuple[float, float, float]:
    std = np.where(Xtr.std(axis=0) > 1e-12, Xtr.std(axis=0), 1.0)
    n_in, n_out = Xtr.shape[1], Ytr.shape[1]
    scaled = cfg in ("plain_std", "row_std")
    Xa, Xb = (Xtr / std, Xte / std) if scaled else (Xtr, Xte)
    t0 = time.perf_counter()
    if cfg == "preset":
        m = SSGPR.from_data(Xa, Ytr)
    else:
        if cfg.startswith("plain"):
            m = SSGPR(n_in, n_out, n_features=500)
            m.fit_hyperparameters(Xa, Ytr, holdout=0.2 if cfg == "plain_holdout" else 0.0)
        else:
            m = SSGPR(n_in, n_out, n_features=450, linear=True, orthogonal=True)
            m.fit_hyperparameters(Xa, Ytr, n_subsample=1000, min_noise=1e-8, holdout=0.2,
                                  n_select=20000)
        t_h = time.perf_counter() - t0
        idx = np.random.default_rng(0).permutation(len(Xa))
        m.partial_fit(Xa[idx], Ytr[idx])
    t_h = m.hyperparameter_fit["seconds"]
    return nmse(Yte, m.predict(Xb)), t_h, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--e1", required=True, metavar="DATASET.npz")
    ap.add_argument("--kuka", default="/work/shared/realdata/kuka_lwr", metavar="DIR")
    ap.add_argument("--configs", default="plain,plain_std,plain_holdout,row_std,row_raw,preset")
    ap.add_argument("--sets", default="e1,kuka,synthetic")
    a = ap.parse_args()
    sets = {"e1": lambda: e1_data(a.e1), "kuka": lambda: kuka_data(a.kuka),
            "synthetic": synthetic_data}
    print("| data set | configuration | test nMSE | hyper-parameters s | total s |")
    print("|---|---|---|---|---|")
    for name in a.sets.split(","):
        data = sets[name]()
        if data is None:
            print(f"| {name} | skipped: no data | | | |")
            continue
        for cfg in a.configs.split(","):
            e, th, tt = run(cfg, *data)
            print(f"| {name} | {cfg} | {e:.4g} | {th:.1f} | {tt:.1f} |", flush=True)


if __name__ == "__main__":
    main()
