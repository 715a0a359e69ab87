"""One E1 row at the configuration's size, without the rest of ``rlwpr reproduce``.

    python benchmarks/e1_row.py [--quick] [--lwpr-inputs q_d,qd_d,dqd_d]
                                [--param NAME=JSON ...] [--save MODEL.npz]

Builds E1's data set (``configs/paper.json`` ``dataset``, seed 0; ``--quick``: the
quick section), then trains one network exactly as :func:`rlwpr.experiments.e1.run_e1`
does — RLWPR with ``e1.rlwpr`` (input history, sample order, the guard before every
curve point), or LWPR with ``e1.lwpr``'s parameters on the given inputs — and prints
its learning curve, the test nMSE on every test movement (RLWPR free-running and
series-parallel), the guard's verdict, and the checks of E1's target: every curve
point finite and no test prediction beyond twice the training range. The full RLWPR
row takes ~25 min on an idle core (120,000 presentations, ~1,100 RFs per output).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from rlwpr import LWPR, RLWPR
from rlwpr.datasets import make_dataset
from rlwpr.experiments import e1
from rlwpr.experiments.reproduce import load_config
from rlwpr.recurrent import split_sequences


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--lwpr-inputs", default=None, help="train LWPR on these E1 inputs instead")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=JSON")
    ap.add_argument("--save", default=None, metavar="MODEL.npz")
    a = ap.parse_args(argv)
    cfg = load_config(quick=a.quick)
    dc, c = cfg["dataset"], cfg["e1"]
    t0 = time.perf_counter()
    ds = make_dataset(n_samples=int(dc["n_samples"]), seed=0, n_test=int(dc["n_test"]),
                      coulomb=bool(dc["coulomb"]))
    over = {k: json.loads(v) for k, _, v in (p.partition("=") for p in a.param)}
    if a.lwpr_inputs:
        cls, inputs, params = LWPR, a.lwpr_inputs, {**c["lwpr"]["params"], **over}
    else:
        cls, inputs = RLWPR, c["rlwpr"]["inputs"]
        params = {**e1.rlwpr_params(ds.train, c["rlwpr"]), **over}
    d = e1.training_data(ds, inputs, c, 0)
    model = cls(d["X"].shape[1], d["Y"].shape[1], **params)
    P, every = int(c["presentations"]), int(c["eval_every"])
    order = e1._order_of(c) if cls is RLWPR else {}
    print(f"{cls.__name__} on {inputs}, {params}; data set {time.perf_counter() - t0:.0f} s",
          flush=True)
    curve, secs = e1.train_with_curve(model, d["X"], d["Y"], d["groups"], P, every,
                                      d["evals"], seed=0, **order)
    f = e1.final_numbers(model, curve, secs, d)
    print("curve (presentations, train, test):")
    for row in zip(curve.presentations, curve.train_nmse, curve.test_nmse, strict=True):
        print(f"  {row[0]:>7d}  {row[1]:.4f}  {row[2]:.4f}")
    print(f"test nMSE (every test movement): {f['test_nmse_full']:.4f}; per joint "
          f"{np.round(f['test_nmse_per_joint'], 4).tolist()}; RFs {f['rfs_per_output']}; "
          f"{secs:.0f} s of training")
    finite = bool(np.isfinite(curve.train_nmse).all() and np.isfinite(curve.test_nmse).all())
    print(f"every curve point finite: {finite}")
    if cls is RLWPR:
        te = ds.test
        seqs = split_sequences(e1.inputs_of(te, inputs), te.targets(), te.movement)
        Pr = np.concatenate([model.predict_sequence(Xs) for Xs, _ in seqs])
        S = np.concatenate([model.predict_sequence(Xs, history=Ys) for Xs, Ys in seqs])
        model.reset()
        print(f"range check: {e1._range_check(Pr, ds.train.targets())}")
        print(f"series-parallel test nMSE: {e1.nmse(S, te.targets())[0]:.4f}; recurrence "
              f"kept per output: {f.get('recurrence_kept')}")
    if a.save:
        model.save(a.save)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
