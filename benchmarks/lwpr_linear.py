"""When does ``LWPR(linear=True)`` (a global on-line linear part under the RFs) help?

    python benchmarks/lwpr_linear.py [--e1 DATASET.npz] [--kuka DIR] [--epochs 2]

Plain LWPR against ``linear=True``, E1's LWPR settings (``configs/paper.json``), on:

* ``e1``: a data set of ``rlwpr dataset`` (test = held-out movements of the same
  distribution: interpolation);
* ``kuka``: the real KUKA LWR log, trajectories 0-7 train, 8-9 test;
* ``kuka_time``: the same log, the last 30 % of every trajectory held out (a time split);
* ``synthetic``: :func:`ssgpr_defaults.synthetic_data` (held-out random-walk
  trajectories).

Besides the nMSE it prints the fraction of test rows with an input outside the training
range by more than 10 % of that input's training spread, and the nMSE on those rows
alone: where the global linear part extrapolates.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from importlib.resources import files

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rlwpr import LWPR
from ssgpr_defaults import e1_data, kuka_data, nmse, synthetic_data


def outside(Xtr: np.ndarray, Xte: np.ndarray, margin: float = 0.1) -> np.ndarray:
    lo, hi = Xtr.min(axis=0), Xtr.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    return ((Xte < lo - margin * span) | (Xte > hi + margin * span)).any(axis=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--e1", default=None, metavar="DATASET.npz")
    ap.add_argument("--kuka", default="/work/shared/realdata/kuka_lwr", metavar="DIR")
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--sets", default=None, help="comma-separated subset of e1,kuka,"
                    "kuka_time,synthetic")
    a = ap.parse_args()
    cfg = json.loads((files("rlwpr") / "configs" / "paper.json").read_text())
    params = dict(cfg["e1"]["lwpr"]["params"])
    sets = {"kuka": lambda: kuka_data(a.kuka),
            "kuka_time": lambda: kuka_data(a.kuka, "time"), "synthetic": synthetic_data}
    if a.e1:
        sets = {"e1": lambda: e1_data(a.e1), **sets}
    if a.sets:
        sets = {k: v for k, v in sets.items() if k in a.sets.split(",")}
    print("| data set | test rows outside the training box | linear | test nMSE | "
          "nMSE on the rows outside | RFs per output (mean) |")
    print("|---|---|---|---|---|---|")
    for name, get in sets.items():
        data = get()
        if data is None:
            print(f"| {name} | skipped: no data | | | | |")
            continue
        Xtr, Ytr, Xte, Yte = data
        out = outside(Xtr, Xte)
        for lin in (False, True):
            m = LWPR(Xtr.shape[1], Ytr.shape[1], **params, linear=lin)
            m.fit(Xtr, Ytr, epochs=a.epochs, seed=0)
            P = m.predict(Xte)
            v = np.where(Yte.var(axis=0) > 1e-12, Yte.var(axis=0), 1.0)  # the whole test set's
            e_out = (float((((Yte[out] - P[out]) ** 2).mean(axis=0) / v).mean())
                     if out.sum() > 10 else float("nan"))
            print(f"| {name} | {out.mean():.0%} | {lin} | {nmse(Yte, P):.4g} | {e_out:.4g} | "
                  f"{np.mean(m.num_rfs):.0f} |", flush=True)


if __name__ == "__main__":
    main()
