"""What RLWPR's network-level guard is worth: its verdicts beside the best possible ones.

    python benchmarks/rlwpr_guard.py [CSV] [--protocols time,split,folds] [--only NAMES]
        [--epochs 10] [--out FILE.jsonl]

CSV: a log ``rlwpr import`` reads (default: the KUKA LWR log, located as in
``benchmarks/rlwpr_protocols.py``; skips with one line when absent). For every partition
of the protocols (``rlwpr_protocols.partitions``) an RLWPR (q, q̇) is trained with the
``rlwpr train`` defaults (its row 2), and then each output's free-running mean squared error
is computed twice — with its recurrence gates as the RFs' own statistics set them
("open") and with every gate closed (the feed-forward part, an LWPR on the network's
inputs) — on three sets of trajectories:

* ``train``: the training movements, each from rest, as ``fit`` presents them;
* ``window``: the last 30 % of every training movement, from the measured torque before it
  (in-sample: these rows were trained on; ``guard_window`` 0.3);
* ``test``: the held-out rows, as ``rlwpr_protocols.py`` predicts them.

Outputs are independent (no step reads another output's state, ``docs/algorithm/rlwpr.md``;
``tests/test_benchmark_guard.py`` checks it), so a per-output choice of open or closed
composes: the test nMSE of every rule is computed from the same two runs. Rules (an output
keeps its recurrence where its free-running error with it is below ``1 − gate_margin``
times that without): every gate closed; judged on the whole training movements (the guard
with ``guard_window=0``, the rule before ``guard_window`` existed); judged on the windows alone; on
both (the guard's default); every gate open; and the **oracle**, the better of the two per
output on the test rows themselves — the bound no guard can beat. The trained network's
own verdict is checked against the rule of its ``guard_window`` (a warning if they differ).
The inputs are clipped into the training box (RLWPR's default ``outside="clip"``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Any

import numpy as np

from rlwpr import RLWPR
from rlwpr._layout import F_GATE, F_SSE_FF, F_SSE_REC
from rlwpr.experiments import e1

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rlwpr_protocols import _sequences, _windows, load_log, partitions

PROTOCOLS = ("time", "split", "folds")
RULES = ("every gate closed", "whole trajectories (guard_window 0)", "windows only",
         "both (the default)", "every gate open", "oracle (test rows)")


def _mse(model: RLWPR, seqs: list[tuple[np.ndarray, np.ndarray, Any]]) -> np.ndarray:
    """Per-output free-running mean squared error over the trajectories ``seqs``: the
    guard's own measure (``RLWPR._free_running_mse``), the network reset after."""
    e = model._free_running_mse(seqs)
    model.reset()
    return e


def train(ds: Any, tr: np.ndarray, te: np.ndarray, epochs: int, cfg: dict[str, Any]
          ) -> tuple[RLWPR, dict[str, list[tuple[np.ndarray, np.ndarray, Any]]]]:
    """An RLWPR (q, q̇) trained on the rows ``tr`` as row 2 of rlwpr_protocols (the
    ``rlwpr train`` defaults, guarded by fit's rule), and the three sets of trajectories."""
    mv = np.asarray(ds.data["movement"])
    Xall, Yall = ds.inputs("q,qd"), ds.targets()
    X, Y, g = Xall[tr], Yall[tr], mv[tr]
    params = e1.rlwpr_params(ds.subset(tr, "train"), cfg["rlwpr"], "q,qd")
    params["history_lag"] = e1.history_lag(ds.generation.get("sample_rate_hz"))
    model = RLWPR(X.shape[1], Y.shape[1], **params)
    ev = {"train": (X, Y, g), "test": (Xall[te], Yall[te], mv[te])}
    e1.train_with_curve(model, X, Y, g, epochs * len(X), epochs * len(X), ev, seed=0,
                        **e1._order_of(cfg))
    sets = {"train": [(model.with_input_history(Xs), Ys, None)
                      for Xs, Ys in e1.split_sequences(X, Y, g)],
            "window": _sequences(model, Xall, Yall, mv, _windows(tr, mv, 0.3)),
            "test": _sequences(model, Xall, Yall, mv, te)}
    return model, sets


def set_gates(model: RLWPR, keep: np.ndarray) -> None:
    """Open the recurrence gates of the outputs ``keep`` (bool per output) as their RFs'
    own statistics set them (margin ``gate_margin``), close every other output's."""
    F, gm = model._F, float(model.params["gate_margin"])
    F[:, :, F_GATE] = np.where((F[:, :, F_SSE_REC] < (1.0 - gm) * F[:, :, F_SSE_FF])
                               & keep[:, None], 1.0, 0.0)


def study(ds: Any, tr: np.ndarray, te: np.ndarray, epochs: int, cfg: dict[str, Any]
          ) -> dict[str, Any]:
    """Train (:func:`train`), then the per-output errors open and closed on each set,
    and every rule's test nMSE composed from them."""
    model, sets = train(ds, tr, te, epochs, cfg)
    fit_kept = np.array(model.recurrence_kept_)
    var = np.concatenate([s[1] for s in sets["test"]]).var(0)
    gm = float(model.params["gate_margin"])
    res: dict[str, Any] = {"rfs": list(model.num_rfs), "fit_kept": fit_kept.tolist()}
    for name, seqs in sets.items():
        for state, keep in (("open", True), ("closed", False)):
            set_gates(model, np.full(model.n_out, keep))
            res[f"{name}_{state}"] = _mse(model, seqs).tolist()
    o, c = np.array(res["test_open"]), np.array(res["test_closed"])
    whole = np.array(res["train_open"]) < (1.0 - gm) * np.array(res["train_closed"])
    win = np.array(res["window_open"]) < (1.0 - gm) * np.array(res["window_closed"])
    choices = [np.zeros_like(whole), whole, win, whole & win, np.ones_like(whole), o < c]
    res["rules"] = {r: float(np.mean(np.where(k, o, c) / var)) for r, k in
                    zip(RULES, choices, strict=True)}
    res["kept"] = {r: int(k.sum()) for r, k in zip(RULES, choices, strict=True)}
    # fit's own verdict (the network's guard_window) must be the rule that matches it
    rule = "both (the default)" if model.params["guard_window"] else RULES[1]
    res["fit_matches"] = bool(np.array_equal(fit_kept, choices[RULES.index(rule)]))
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("csv", nargs="?", default=None)
    ap.add_argument("--protocols", default="time,split,folds")
    ap.add_argument("--only", default=None, help="partition names to run, comma-separated")
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    if a.epochs < 1:
        ap.error(f"--epochs must be a positive integer, got {a.epochs}")
    bad = [p for p in a.protocols.split(",") if p not in PROTOCOLS]
    if bad:
        ap.error(f"--protocols: unknown {', '.join(map(repr, bad))} (known: "
                 f"{', '.join(PROTOCOLS)})")
    got = load_log(a.csv)
    if got is None:
        return 0
    path, ds, cfg = got
    print("| partition | " + " | ".join(RULES) + " |")
    print("|---" * (len(RULES) + 1) + "|")
    for proto in a.protocols.split(","):
        for name, tr, te in partitions(ds, proto):
            if a.only and name not in a.only.split(","):
                continue
            res = study(ds, tr, te, a.epochs, cfg)
            cells = [f"{res['rules'][r]:.4f} ({res['kept'][r]})" for r in RULES]
            print(f"| {path.stem} {name} | " + " | ".join(cells) + " |", flush=True)
            if not res["fit_matches"]:
                print(f"  warning: fit's guard kept {res['fit_kept']}, not its rule's outputs")
            if a.out:
                with open(a.out, "a") as f:
                    f.write(json.dumps({"log": str(path), "part": name, **res}) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
