"""The real-arm experiment: the KUKA LWR log, leave-two-trajectories-out, every learner.

Imports ``kuka_lwr_log.csv`` (``rlwpr.data.import_log``) once per q̈ estimator,
holds out two whole trajectories per fold (folds (0, 1), (2, 3), …, (8, 9)),
trains on the other eight and prints the test nMSE (MSE / var(test τ) per
joint, mean over joints; then mean over folds) of

* ridge regression (scikit-learn ``Ridge``, α = 1e-3, inputs and torques
  standardised on the training split) — the linear baseline;
* MLP 2×128 (scikit-learn ``MLPRegressor``, ReLU, Adam, early stopping on 10 %
  of the training rows, standardised inputs/outputs) — a batch peer;
* LWPR as ``rlwpr train`` configures it (init_D 0.5, w_gen 0.2, inputs divided by
  their std, ``--epochs`` shuffled epochs, default 10);
* SSGPR as the peers' table (450 orthogonal features + linear, ARD length-scales
  from the inputs' std, hold-out selection, one pass).

Rows: the q̈ estimators (``--estimators``), and LWPR on (q, q̇) without q̈. The
column "LWPR on-line" is the same trained LWPR fed, at test time, the q̈ a
controller has (the causal default estimator's) instead of the estimator it was
trained with: what an off-line (zero-phase) q̈ is worth once the model runs in a
control loop.
``--figure PNG``: measured against predicted torque per joint on the first
held-out trajectory of fold 1 (LWPR, the default estimator).

The data are not shipped with rlwpr (no licence is stated): the log is found
at ``$RLWPR_KUKA_LWR`` or ``shared/realdata/kuka_lwr`` above the repository;
without it the benchmark prints one line and exits 0.

Run: ``python benchmarks/real_arm.py [--epochs 10] [--folds 5] [--figure F.png]``.
At 10 epochs LWPR takes ~6 min per fold on an idle core (~1,500 RFs per output):
the whole table is about 1.5 h; ``--epochs 2 --learners lwpr,ridge`` is minutes.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from qdd_estimators import kuka_log  # noqa: E402
from rlwpr.data import DEFAULT_ESTIMATOR, Dataset, import_log  # noqa: E402
from rlwpr.experiments.e1 import nmse, train_with_curve  # noqa: E402

ESTIMATORS = [DEFAULT_ESTIMATOR, "butter-zero-phase:cutoff_hz=10", "savgol:window_s=0.05"]
LEARNERS = ["ridge", "mlp", "lwpr", "ssgpr"]


def with_split(ds: Dataset, test_traj: tuple[int, ...]) -> Dataset:
    """``ds`` with the movements of trajectories ``test_traj`` as its test split."""
    traj = np.asarray(ds.generation["movement_trajectory"])[ds.movement]
    data = {k: np.asarray(v) for k, v in ds.data.items()}
    data["is_test"] = np.isin(traj, test_traj)
    gen = dict(ds.generation)
    gen["split"] = {"method": "leave trajectories out", "test_trajectories": list(test_traj)}
    return Dataset(data, gen, dict(ds.fields), dict(ds.defaults))


def _std(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = A.std(0)
    return A.mean(0), np.where(s > 0, s, 1.0)


def fit_predict(learner: str, ds: Dataset, inputs: str, epochs: int, seed: int
                ) -> tuple[np.ndarray, object]:
    tr, te = ds.train, ds.test
    X, Y, Xt = tr.inputs(inputs), tr.targets(), te.inputs(inputs)
    if learner in ("ridge", "mlp"):
        from sklearn.linear_model import Ridge
        from sklearn.neural_network import MLPRegressor

        mx, sx = _std(X)
        my, sy = _std(Y)
        m = (Ridge(alpha=1e-3) if learner == "ridge" else
             MLPRegressor(hidden_layer_sizes=(128, 128), early_stopping=True, max_iter=200,
                          random_state=seed))
        m.fit((X - mx) / sx, (Y - my) / sy)
        return m.predict((Xt - mx) / sx) * sy + my, m
    if learner == "lwpr":
        from rlwpr.lwpr import LWPR

        m = LWPR(X.shape[1], Y.shape[1], init_D=0.5, w_gen=0.2)
        ev = {"train": (X[:500], Y[:500], tr.movement[:500]),
              "test": (Xt[:500], te.targets()[:500], te.movement[:500])}
        train_with_curve(m, X, Y, tr.movement, epochs * len(X), epochs * len(X), ev, seed=seed)
        return m.predict(Xt), m
    if learner == "ssgpr":
        from rlwpr.experiments.peers import fit_ssgpr
        from rlwpr.experiments.reproduce import load_config

        m, _ = fit_ssgpr(X, Y, load_config()["peers"]["ssgpr"], seed=seed)
        return m.predict(Xt), m
    raise ValueError(learner)


def figure(path: str, ds: Dataset, pred: np.ndarray, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rlwpr._files import save_figure

    te = ds.test
    first = te.movement == te.movement[0]
    t = te.t[first] - te.t[first][0]
    n = ds.n_joints
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.6 * n), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(t, te.tau[first, j], "k-", lw=1.2, label="measured τ")
        ax.plot(t, pred[first, j], "C1-", lw=1.0, label="LWPR prediction")
        e = nmse(pred[first, j:j + 1], te.tau[first, j:j + 1])[0]
        ax.set_ylabel(f"τ{j + 1} [N m]")
        ax.text(0.99, 0.9, f"nMSE {e:.3f}", transform=ax.transAxes, ha="right", va="top",
                fontsize=8)
    axes[0].legend(loc="upper left", fontsize=8, ncol=2)
    axes[0].set_title(title, fontsize=9)
    axes[-1].set_xlabel("time within the held-out trajectory [s]")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--epochs", type=int, default=10, help="LWPR shuffled epochs (default 10)")
    ap.add_argument("--folds", type=int, default=5, help="how many of the 5 folds to run")
    ap.add_argument("--estimators", default=",".join(ESTIMATORS),
                    help="q̈ estimators (rows), comma-separated; 'none' = LWPR on (q, q̇)")
    ap.add_argument("--learners", default=",".join(LEARNERS))
    ap.add_argument("--figure", default=None, metavar="PNG")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    path = kuka_log()
    if not os.path.exists(path):
        print(f"real_arm: skipped, the KUKA LWR log is not at {path} (set RLWPR_KUKA_LWR)")
        return 0
    learners = a.learners.split(",")
    online = "lwpr" in learners
    causal_ds = import_log(path, estimator=DEFAULT_ESTIMATOR) if online else None
    folds = [(2 * k, 2 * k + 1) for k in range(5)][: a.folds]
    t0 = time.perf_counter()
    print(f"# KUKA LWR, leave two trajectories out ({len(folds)} folds), LWPR {a.epochs} "
          "epochs; test nMSE, mean over folds (min-max)\n")
    cols = learners + (["LWPR on-line (causal q̈ at test)"] if online else [])
    print("| q̈ estimator | " + " | ".join(cols) + " |")
    print("|---|" + "---|" * len(cols))
    for spec in a.estimators.split(","):
        ds = import_log(path, estimator=DEFAULT_ESTIMATOR if spec == "none" else spec)
        inputs = "q,qd" if spec == "none" else "q,qd,qdd"
        cells = []
        on_scores = []
        for learner in learners:
            if spec == "none" and learner != "lwpr":
                cells.append("")
                continue
            scores = []
            for k, fold in enumerate(folds):
                d = with_split(ds, fold)
                pred, model = fit_predict(learner, d, inputs, a.epochs, a.seed)
                scores.append(nmse(pred, d.test.tau)[0])
                if learner == "lwpr" and spec != "none":
                    te = with_split(causal_ds, fold).test
                    on_scores.append(nmse(model.predict(te.inputs(inputs)), te.tau)[0])
                if (a.figure and k == 0 and learner == "lwpr" and spec == DEFAULT_ESTIMATOR):
                    figure(a.figure, d, pred, f"KUKA LWR, held-out trajectory {fold[0]}: LWPR "
                           f"on (q, q̇, q̈ by {spec}), {a.epochs} epoch(s) on the other 8")
            cells.append(f"{np.mean(scores):.3f} ({min(scores):.3f}-{max(scores):.3f})")
        if online:
            cells.append(f"{np.mean(on_scores):.3f} ({min(on_scores):.3f}-{max(on_scores):.3f})"
                         if on_scores else "")
        label = "none: LWPR on (q, q̇)" if spec == "none" else spec
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)
    print(f"\n({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
