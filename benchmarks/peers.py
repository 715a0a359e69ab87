"""The peers table of issue 13: rlwpr's learners beside the ones a user would pick instead.

Usage::

    python benchmarks/peers.py [--dataset FILE] [--quick] [--rows ridge,ssgpr_ard,...]
                               [--out results.json] [--seed S]

Without ``--dataset`` the E1 data set of ``configs/paper.json`` is generated
(seeded, ~30 s). The rows and their settings are the ``peers`` section of the
configuration (``--quick``: its quick overrides). Prints the Markdown table
(the same as the ``rlwpr reproduce`` report section) and writes every number,
incrementally row by row, to ``--out``. Needs scikit-learn, river and the
Robotics Toolbox (the test extras).
"""

from __future__ import annotations

import argparse
import json
import time

from rlwpr.experiments import peers
from rlwpr.experiments.reproduce import load_config


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", default=None)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--rows", default=None, help="comma-separated rows (default: the config's)")
    ap.add_argument("--out", default="peers.json")
    ap.add_argument("--seed", type=int, default=None,
                    help="seed of the learners (features, subsamples, orders); default the "
                         "configuration's (the data set is given or generated apart)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=JSON",
                    help="override a peers setting, e.g. exact_gp='{\"fit_rows\": 500}'")
    a = ap.parse_args()
    cfg = load_config(quick=a.quick)
    pc = dict(cfg["peers"])
    if a.rows:
        pc["rows"] = a.rows.split(",")
    for kv in a.set:
        k, v = kv.split("=", 1)
        v = json.loads(v)  # a setting's object is merged over the config's (sizes from there)
        pc[k] = {**pc[k], **v} if isinstance(pc.get(k), dict) and isinstance(v, dict) else v
    pc["lwpr_params"] = cfg["e1"]["lwpr"].get("params", {})
    pc["lwpr_presentations"] = cfg["e1"]["presentations"]
    from rlwpr.datasets import load_dataset, make_dataset

    if a.dataset:
        ds = load_dataset(a.dataset)
    else:
        dc = cfg["dataset"]
        ds = make_dataset(n_samples=int(dc["n_samples"]), seed=int(cfg["seed"]),
                          n_test=int(dc["n_test"]), coulomb=bool(dc["coulomb"]))
    done: list[dict] = []

    def save(row: dict) -> None:
        done.append(row)
        with open(a.out, "w", encoding="utf-8") as f:
            json.dump({"rows": done, "partial": True}, f, indent=1)

    t0 = time.perf_counter()
    seed = int(cfg["seed"]) if a.seed is None else a.seed
    res = peers.run_peers(ds, pc, seed=seed, progress=print, on_row=save)
    res["seconds"] = time.perf_counter() - t0
    with open(a.out, "w", encoding="utf-8") as f:
        json.dump(res, f, indent=1)
    print("\n".join(peers.markdown({"peers": res})))


if __name__ == "__main__":
    main()
