"""``rlwpr evaluate MODEL DATASET``: nMSE of a saved model on a data set's train/test split.

LWPR (also a file of the LWPR C library) and SSGPR models are evaluated sample
by sample; RLWPR models free-running on
whole movements (``predict_sequence`` from a reset state). The inputs are
chosen from the model's input dimension — the first k of the data set's
default input fields (a PUMA set: q_d, q̇_d, q̈_d; an imported log: q, q̇, q̈),
k = inputs / joints — unless ``--inputs`` says otherwise.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ._args import input_file

_DEFAULT_INPUTS = {18: "q_d,qd_d,qdd_d", 12: "q_d,qd_d", 6: "q_d"}


def register(subparsers: Any) -> None:
    """Add the ``evaluate`` sub-parser."""
    p = subparsers.add_parser(
        "evaluate",
        help="nMSE of a saved model on a data set's train and test split",
        description=(
            "Load a model saved by 'rlwpr train' or 'rlwpr reproduce' and print its nMSE "
            "(MSE / variance of the target per joint, averaged) on the train and test split "
            "of a data set; RLWPR runs free on whole movements."
        ),
    )
    p.add_argument("model", metavar="MODEL", help="model file (.npz)")
    p.add_argument("data", metavar="DATASET", help="data set file (.npz)")
    p.add_argument("--inputs", default=None, metavar="FIELDS",
                   help="comma-separated input fields (default from the model's input size)")
    p.add_argument("--split", choices=("train", "test", "both"), default="both",
                   help="which split (default both)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def evaluate(model: Any, ds: Any, inputs: str | None = None, split: str = "both"
             ) -> dict[str, dict[str, Any]]:
    """{split: {"nmse": mean, "nmse_per_joint": [...], "samples": N}} for a model and data set."""
    from ..experiments.e1 import _evaluate

    n_in = int(getattr(model, "n_in_raw", model.n_in))  # RLWPR: before its input history
    names = inputs
    if names is None:  # the first k of the data set's default input fields, k by the model's
        own = ds.defaults["inputs"].split(",")  # size (q, q̇, q̈: LWPR 3N, RLWPR 2N)
        k, r = divmod(n_in, ds.n_joints)
        names = ",".join(own[:k]) if r == 0 and 1 <= k <= len(own) else None
    if names is None and ds.n_joints == 6:
        names = _DEFAULT_INPUTS.get(n_in)
    if names is None:
        own = ds.defaults["inputs"]
        raise ValueError(f"the model has {n_in} inputs, but the fields of this "
                         f"{ds.n_joints}-joint data set ({own}) have {ds.n_joints} columns "
                         f"each and no first few of them make {n_in}: is the model of "
                         "another arm? Else give --inputs FIELDS")
    out = {}
    for s in (("train", "test") if split == "both" else (split,)):
        part = getattr(ds, s)
        if len(part) == 0:
            continue
        X = part.inputs(names)
        if X.shape[1] != n_in:
            raise ValueError(f"inputs {names} have {X.shape[1]} columns; the model takes "
                             f"{n_in}")
        m, per = _evaluate(model, X, part.targets(), part.movement)
        out[s] = {"nmse": m, "nmse_per_joint": [float(v) for v in per], "samples": len(part)}
    return out


def run(args: argparse.Namespace) -> int:
    """Print the nMSE; returns the exit code."""
    from .. import load
    from ..datasets import load_dataset

    try:
        model = load(input_file(args.model, "model"))
        ds = load_dataset(input_file(args.data, "dataset"))
        res = evaluate(model, ds, args.inputs, args.split)
    except (ValueError, OSError, KeyError) as exc:
        print(f"rlwpr evaluate: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(res, indent=1))
        return 0
    size = (f"RFs per output {model.num_rfs}" if hasattr(model, "num_rfs") else
            f"{model.params['n_features']} random features")
    print(f"{type(model).__name__} {args.model} ({model.n_in} inputs, {size}) on {args.data}:")
    for s, d in res.items():
        per = " ".join(f"{v:.4f}" for v in d["nmse_per_joint"])
        print(f"  {s:5s} nMSE {d['nmse']:.4f} over {d['samples']} samples (per joint: {per})")
    return 0
