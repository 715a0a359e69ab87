"""SSGPR on E1's task, algorithm against hyper-parameters: the closed-form posterior mean
of the model's own features, W = (ΦᵀΦ + r I)⁻¹ΦᵀY (r = σ_n²/σ_f²), for a grid of r,
beside the fitted r, on the project split and the other-toolbox set.

    python benchmarks/ssgpr_batch.py --dataset FILE [--features 300,500] [--linear]
        [--orthogonal]
        [--scale 1.0] [--n-subsample 1000] [--min-noise 1e-8] [--online]

ℓ, σ_f², σ_n² come from ``SSGPR.fit_hyperparameters`` (shared ARD, exact-GP marginal
likelihood on ``--n-subsample`` rows, no hold-out selection), ℓ multiplied by ``--scale``.
``--online``: also train the on-line model (one pass, seeded order) at the fitted r and
print its nMSE, which must equal the batch row of that r (the recursion is exact).
"""

from __future__ import annotations

import argparse

import numpy as np

from rlwpr import SSGPR
from rlwpr.datasets import load_dataset
from rlwpr.experiments.e1 import nmse
from rlwpr.experiments.peers import other_toolbox_set


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--features", default="300,500")
    ap.add_argument("--linear", action="store_true")
    ap.add_argument("--orthogonal", action="store_true")
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--n-subsample", type=int, default=1000)
    ap.add_argument("--min-noise", type=float, default=1e-8)
    ap.add_argument("--ratios", default="1e-8,1e-6,1e-5,1e-4,1e-3,1e-2")
    ap.add_argument("--online", action="store_true")
    a = ap.parse_args()
    ds = load_dataset(a.dataset)
    Xtr, Ytr = ds.train.inputs(), ds.train.targets()
    std = np.where(Xtr.std(axis=0) > 1e-12, Xtr.std(axis=0), 1.0)
    Xs = Xtr / std
    Xo, Yo = other_toolbox_set(5000, 1000)
    tests = {"test": (ds.test.inputs() / std, ds.test.targets()), "other": (Xo / std, Yo)}
    fit = SSGPR(18, 6, n_features=10).fit_hyperparameters(
        Xs, Ytr, n_subsample=a.n_subsample, min_noise=a.min_noise)
    p = fit.params
    r_fit = float(p["noise_var"][0] / p["signal_var"][0])
    print(f"hyper-parameters: {fit.hyperparameter_fit['seconds']:.1f} s, fitted r = "
          f"{r_fit:.3g}, ℓ × {a.scale}")
    print("| features | r | test nMSE | other nMSE | test nMSE per joint |\n|---|---|---|---|---|")
    for D in (int(s) for s in a.features.split(",")):
        m = SSGPR(18, 6, n_features=D, linear=a.linear, orthogonal=a.orthogonal,
                  length_scales=np.asarray(p["length_scales"]) * a.scale,
                  signal_var=p["signal_var"], noise_var=p["noise_var"])

        def phi(X: np.ndarray, m: SSGPR = m, D: int = D) -> np.ndarray:
            A = X @ m._Om[0].T
            parts = [np.cos(A), np.sin(A)] + ([X, np.ones((len(X), 1))] if a.linear else [])
            return np.hstack(parts) / np.sqrt(D)

        P = phi(Xs)
        ev, V = np.linalg.eigh(P.T @ P)
        VB = V.T @ (P.T @ Ytr)
        for r in sorted({r_fit, *(float(s) for s in a.ratios.split(","))}):
            W = V @ (VB / (np.maximum(ev, 0.0) + r)[:, None])
            res = {k: nmse(phi(X) @ W, Y) for k, (X, Y) in tests.items()}
            print(f"| {D} | {r:.1e}{' (fitted)' if r == r_fit else ''} | "
                  f"{res['test'][0]:.4f} | {res['other'][0]:.4f} | "
                  f"{np.array2string(res['test'][1], precision=4)} |", flush=True)
        if a.online:
            idx = np.random.default_rng(0).permutation(len(Xs))
            m.partial_fit(Xs[idx], Ytr[idx])
            res = {k: nmse(m.predict(X), Y) for k, (X, Y) in tests.items()}
            print(f"| {D} on-line | {r_fit:.1e} | {res['test'][0]:.4f} | "
                  f"{res['other'][0]:.4f} | {np.array2string(res['test'][1], precision=4)} |")


if __name__ == "__main__":
    main()
