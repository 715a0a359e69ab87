"""LWPR variants on E1's task (issue 13, "what closes the gap"): test nMSE on the
project split and on the other-toolbox set, training time, RFs.

Usage::

    python benchmarks/lwpr_gap.py --dataset FILE [--presentations 120000]
        [--variants NAME ...] [--out lwpr_gap.json]

Every variant is E1's LWPR (``configs/paper.json``: init_D 0.5, w_gen 0.2 on
inputs normalised by their std) with the overrides below; the same seeded
presentation order for all. Rows are appended to ``--out`` as they finish.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from rlwpr import LWPR
from rlwpr.datasets import load_dataset
from rlwpr.experiments.e1 import nmse, train_with_curve
from rlwpr.experiments.peers import other_toolbox_set
from rlwpr.experiments.reproduce import load_config

VARIANTS: dict[str, dict] = {
    "E1 settings": {},
    "linear": {"linear": True},
    "linear, init_D 0.25": {"linear": True, "init_D": 0.25},
    "linear, init_D 1.0": {"linear": True, "init_D": 1.0},
    "linear, init_D from data (ARD)": {"linear": True, "init_D": "ard"},
    "linear, meta": {"linear": True, "meta": True, "meta_rate": 100.0},
    "linear, no projections added": {"linear": True, "add_projections": False},
    "linear, add_threshold 0.9": {"linear": True, "add_threshold": 0.9},
    "linear, w_gen 0.4": {"linear": True, "w_gen": 0.4},
}


def _ard_D(Xn: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """init_D from the ARD length-scales of a GP on 600 rows (inputs already normalised):
    D_ii = 1 / (c·ℓ_i)², c chosen so that the mean of D equals E1's 0.5."""
    from rlwpr.gp_hyper import fit_gp_hyperparameters

    rng = np.random.default_rng(0)
    idx = rng.permutation(len(Xn))[:600]
    rms = np.sqrt((Y[idx] ** 2).mean(0))
    ell = fit_gp_hyperparameters(Xn[idx], Y[idx] / rms)["length_scales"]
    d = 1.0 / ell ** 2
    return np.diag(0.5 * d / d.mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--presentations", type=int, default=None)
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS))
    ap.add_argument("--out", default="lwpr_gap.json")
    a = ap.parse_args()
    cfg = load_config()
    base = dict(cfg["e1"]["lwpr"]["params"])
    P = a.presentations or int(cfg["e1"]["presentations"])
    ds = load_dataset(a.dataset)
    tr, te = ds.train, ds.test
    Xtr, Ytr, Xte, Yte = tr.inputs(), tr.targets(), te.inputs(), te.targets()
    Xo, Yo = other_toolbox_set(5000, 1000)
    rows = []
    for name in a.variants:
        p = {**base, **VARIANTS[name]}
        if isinstance(p.get("init_D"), str):
            std = Xtr.std(0)
            p["init_D"] = _ard_D(Xtr / std, Ytr)
        m = LWPR(18, 6, **p)
        ev = {"train": (Xtr[:500], Ytr[:500], np.zeros(500)),
              "test": (Xte[:500], Yte[:500], np.zeros(500))}
        t0 = time.perf_counter()
        _, secs = train_with_curve(m, Xtr, Ytr, np.zeros(len(Xtr)), P, P, ev, seed=0)
        test, tj = nmse(m.predict(Xte), Yte)
        oth, _ = nmse(m.predict(Xo), Yo)
        row = {"name": name, "presentations": P, "test_nmse": test, "other_nmse": oth,
               "test_per_joint": tj.tolist(), "train_s": secs, "rfs": m.num_rfs,
               "wall_s": time.perf_counter() - t0}
        rows.append(row)
        print(f"{name:35s} test {test:.4f} other {oth:.4f} RFs {sum(m.num_rfs)} "
              f"{secs:.0f} s  per joint {np.round(tj, 4)}", flush=True)
        with open(a.out, "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
