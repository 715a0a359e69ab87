"""Why output feedback cannot replace q̈ in E1: the exact linear least-squares evidence.

    python benchmarks/rlwpr_e1_linear_fit.py [--samples 50000] [--seed 0]

On E1's data set (the same generator, seed and split as ``rlwpr reproduce``)
and per joint, the best *linear* predictors of the gravity-free torque τ_ff,
all fitted by exact least squares on the 45,000 training samples and scored on
the held-out movements (nMSE per joint, then averaged, as E1):

1. static: τ ≈ bᵀ[q, q̇, 1];
2. output feedback, free-running: τ̂(n) = bᵀx(n) + Σ_i r_i τ̂(n−i) (the form of
   RLWPR's recurrence with the model's own past output). For fixed poles the
   output is bᵀ applied to the inputs passed through the all-pole filter
   1/Π(1 − p_i z⁻¹) (started at rest in steady state at every movement), so the
   best b is exact least squares on the filtered inputs; the poles are
   grid-searched per joint (order 1: p ∈ [−0.999, 0.995]; order 2: pairs of real
   poles on a coarser grid over the same interval), chosen on the training set;
3. a zero at DC instead: τ ≈ bᵀ[q, q̇, q̇(n−1), 1] (the difference q̇(n) − q̇(n−1)
   is Δt·q̈ to first order);
4. τ ≈ bᵀ[q, q̇, q̈, 1] (what LWPR gets in E1);
5. series-parallel echoes, not models: persistence τ(n−1) and linear
   extrapolation 2τ(n−1) − τ(n−2) of the *true* past torque.

(2) is no better than (1): an all-pole filter of (q, q̇) has no zero at DC and
cannot differentiate, so it cannot form q̈; (3) can. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from rlwpr.datasets import make_dataset


def _nmse(P: np.ndarray, Y: np.ndarray) -> np.ndarray:
    return ((P - Y) ** 2).mean(0) / Y.var(0)


def _starts(g: np.ndarray) -> np.ndarray:
    return np.r_[True, g[1:] != g[:-1]]


def _allpole(X: np.ndarray, g: np.ndarray, poles: tuple[float, ...]) -> np.ndarray:
    """X filtered by Π 1/(1 − p z⁻¹) along each movement, started in steady state."""
    out = X
    st = _starts(g)
    for p in poles:
        Z = np.empty_like(out)
        for i in range(len(out)):
            Z[i] = out[i] / (1.0 - p) if st[i] else out[i] + p * Z[i - 1]
        out = Z
    return out


def _lsq(Xtr: np.ndarray, ytr: np.ndarray) -> np.ndarray:
    A = np.hstack([Xtr, np.ones((len(Xtr), 1))])
    return np.linalg.lstsq(A, ytr, rcond=None)[0]


def _pred(X: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.hstack([X, np.ones((len(X), 1))]) @ b


def _prev(X: np.ndarray, g: np.ndarray, k: int = 1) -> np.ndarray:
    """X(n−k) within each movement (the first sample repeated at the start)."""
    out = X.copy()
    for _ in range(k):
        sh = np.vstack([out[:1], out[:-1]])
        st = _starts(g)
        sh[st] = out[st]
        out = sh
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=50_000)
    ap.add_argument("--test", type=int, default=5_000)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    ds = make_dataset(a.samples, seed=a.seed, n_test=a.test)
    tr, te = ds.train, ds.test
    X12tr, X12te = tr.inputs("q_d,qd_d"), te.inputs("q_d,qd_d")
    Ytr, Yte = tr.targets(), te.targets()
    gtr, gte = tr.movement, te.movement
    rows: list[tuple[str, str, np.ndarray]] = []

    b = _lsq(X12tr, Ytr)
    rows.append(("linear bᵀ[q, q̇, 1]", "free-running (static)", _nmse(_pred(X12te, b), Yte)))

    for order, grid in ((1, np.r_[[-0.999, -0.995, -0.99], np.linspace(-0.98, 0.9, 48),
                                  np.linspace(0.91, 0.995, 18)]),
                        (2, np.r_[[-0.999, -0.99, -0.97], np.linspace(-0.9, 0.9, 7),
                                  [0.95, 0.98, 0.995]])):
        pole_sets = [(p,) for p in grid] if order == 1 else [
            (p, q) for p, q in itertools.combinations_with_replacement(grid, 2)]
        best_tr = np.full(6, np.inf)
        best_te = np.zeros(6)
        best_p: list[tuple[float, ...]] = [()] * 6
        for ps in pole_sets:
            Ftr, Fte = _allpole(X12tr, gtr, ps), _allpole(X12te, gte, ps)
            bb = _lsq(Ftr, Ytr)
            etr, ete = _nmse(_pred(Ftr, bb), Ytr), _nmse(_pred(Fte, bb), Yte)
            better = etr < best_tr
            best_tr = np.where(better, etr, best_tr)
            best_te = np.where(better, ete, best_te)
            best_p = [ps if better[j] else best_p[j] for j in range(6)]
        poles = "; ".join(",".join(f"{p:.3f}" for p in ps) for ps in best_p)
        rows.append((f"output feedback, order {order}, best poles per joint ({poles})",
                     "free-running", best_te))

    Xz_tr = np.hstack([X12tr, _prev(tr.inputs("qd_d"), gtr)])
    Xz_te = np.hstack([X12te, _prev(te.inputs("qd_d"), gte)])
    b = _lsq(Xz_tr, Ytr)
    rows.append(("linear bᵀ[q, q̇, q̇(n−1), 1] (a zero at DC)", "free-running (static)",
                 _nmse(_pred(Xz_te, b), Yte)))
    X18tr, X18te = tr.inputs("q_d,qd_d,qdd_d"), te.inputs("q_d,qd_d,qdd_d")
    b = _lsq(X18tr, Ytr)
    rows.append(("linear bᵀ[q, q̇, q̈, 1]", "free-running (static)", _nmse(_pred(X18te, b), Yte)))
    rows.append(("persistence τ(n−1)", "series-parallel (true past torque)",
                 _nmse(_prev(Yte, gte), Yte)))
    rows.append(("extrapolation 2τ(n−1) − τ(n−2)", "series-parallel (true past torque)",
                 _nmse(2 * _prev(Yte, gte) - _prev(Yte, gte, 2), Yte)))

    print(f"\n### E1 data set ({len(tr)} train / {len(te)} test samples, seed {a.seed}): "
          "exact linear fits of τ_ff, test nMSE\n")
    print("| predictor | evaluation | test nMSE (mean of joints) | per joint |")
    print("|---|---|---|---|")
    for name, kind, per in rows:
        print(f"| {name} | {kind} | {per.mean():.4g} | "
              f"{', '.join(f'{v:.3g}' for v in per)} |")


if __name__ == "__main__":
    main()
