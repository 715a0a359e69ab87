"""``rlwpr bench``: the E2 timing table (Table II) for saved models, or trained on the fly.

``rlwpr bench --rlwpr rlwpr.npz --lwpr lwpr.npz --data puma.npz`` times RNE,
RLWPR (full scan), RLWPR-NV (neighbour search) and LWPR along test movements
of the data set; ``--semiparametric sp.npz`` adds a semiparametric model (and its
rigid-body regressor alone). Without model files, small models are trained first (E1
parameters, ``--presentations``); without ``--data`` a data set is simulated.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from .._text import with_article
from ._args import (
    MAX_PRESENTATIONS,
    MAX_SEED,
    UsageError,
    input_file,
    int_range,
    interrupted,
    seed_type,
)


def register(subparsers: Any) -> None:
    """Add the ``bench`` sub-parser."""
    p = subparsers.add_parser(
        "bench",
        help="time prediction and update (Table II): RNE vs RLWPR vs RLWPR-NV vs LWPR",
        description=(
            "Measure microseconds per prediction and per update of the 6-output models one "
            "sample at a time along test movements, beside Pinocchio's RNE, and print the "
            "table with the paper's Table II and the ratios to RNE."
        ),
    )
    p.add_argument("--rlwpr", default=None, metavar="FILE", help="saved RLWPR model (12 inputs)")
    p.add_argument("--lwpr", default=None, metavar="FILE", help="saved LWPR model (18 inputs)")
    p.add_argument("--semiparametric", default=None, metavar="FILE",
                   help="saved SemiparametricDynamics (rlwpr train --model semiparametric; "
                   "inputs q, q̇, q̈ of the data set's joints): adds its row and its "
                   "regressor's")
    p.add_argument("--data", default=None, metavar="FILE",
                   help="data set (.npz); default: simulate 10000 samples")
    p.add_argument("--presentations", type=int_range(1, MAX_PRESENTATIONS), default=20_000,
                   metavar="N", help="presentations for models trained on the fly, 1 to "
                   f"{MAX_PRESENTATIONS} (default 20000)")
    p.add_argument("--samples", type=int_range(1, 1_000_000), default=1000, metavar="N",
                   help="test samples timed (whole movements), 1 to 1000000 (default 1000)")
    p.add_argument("--rounds", type=int_range(1, 1000), default=5, metavar="R",
                   help="timing rounds, 1 to 1000 (default 5)")
    p.add_argument("--seed", type=seed_type, default=0, metavar="S",
                   help=f"random seed, 0 to {MAX_SEED} (default 0)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Time and print; returns the exit code."""
    from .. import load
    from .._progress import Progress
    from ..datasets import load_dataset, make_dataset
    from ..experiments import e1, e2
    from ..experiments.reproduce import load_config
    from ..lwpr import LWPR
    from ..recurrent import RLWPR
    from ..robots import puma560
    try:
        # every file is checked and loaded before any simulation or training
        loaded = {name: load(input_file(path, "model")) for name, path in
                  (("rlwpr", args.rlwpr), ("lwpr", args.lwpr),
                   ("semiparametric", args.semiparametric)) if path}
        ds = load_dataset(input_file(args.data, "dataset")) if args.data else None
        n = ds.n_joints if ds is not None else 6
        puma = ds is None or ds.generation.get("robot") == "puma560"
        # a PUMA set: the paper's desired-state inputs and RNE beside; an imported log:
        # its measured fields (q, q̇ for RLWPR; q, q̇, q̈ for LWPR), no RNE (no robot model)
        inputs = ({"rlwpr": "q_d,qd_d", "lwpr": "q_d,qd_d,qdd_d"} if puma else
                  {"rlwpr": "q,qd", "lwpr": "q,qd,qdd"})
        models: dict[str, Any] = {}
        for name, path, n_in, cls in (("rlwpr", args.rlwpr, 2 * n, RLWPR),
                                      ("lwpr", args.lwpr, 3 * n, LWPR)):
            if path:
                models[name] = loaded[name]
                if (type(models[name]) is not cls
                        or getattr(models[name], "n_in_raw", models[name].n_in) != n_in
                        or models[name].n_out != n):
                    got = with_article(type(models[name]).__name__)
                    raise UsageError(f"--{name} {path}: {got} with "
                                     f"{models[name].n_in} inputs and {models[name].n_out} "
                                     f"outputs; the bench needs {with_article(cls.__name__)} "
                                     f"with {n_in} inputs and {n} outputs "
                                     "(for this data set)")
        sp = loaded.get("semiparametric")
        if sp is not None and (type(sp).__name__ != "SemiparametricDynamics"
                               or sp.n != n):
            raise UsageError(f"--semiparametric {args.semiparametric}: "
                             f"{with_article(type(sp).__name__)} with "
                             f"{getattr(sp, 'n_out', '?')} outputs; "
                             f"the bench needs a SemiparametricDynamics of {n} joints (for "
                             "this data set)")
        if ds is None:  # simulated only once every model file has been checked
            ds = make_dataset(10_000, seed=args.seed, n_test=1_000)
        for name, path, cls in (("rlwpr", args.rlwpr, RLWPR), ("lwpr", args.lwpr, LWPR)):
            if path:
                continue
            spec = load_config()["e1"][name]
            tr = ds.train
            X, Y = tr.inputs(inputs[name]), tr.targets()
            m = cls(X.shape[1], Y.shape[1], **spec["params"])
            with Progress(args.presentations, f"training {cls.__name__}") as bar:
                e1.train_with_curve(m, X, Y, tr.movement, args.presentations,
                                    args.presentations, {"train": (X[:1], Y[:1], tr.movement[:1]),
                                                         "test": (X[:1], Y[:1], tr.movement[:1])},
                                    seed=args.seed, progress=bar.update)
            models[name] = m
        te = ds.test if len(ds.test) else ds.train
        sel = e1.select_movements(te.movement, args.samples, args.seed)
        res = e2.run_e2(models["rlwpr"], models["lwpr"], te.inputs(inputs["rlwpr"])[sel],
                        te.inputs(inputs["lwpr"])[sel], te.targets()[sel],
                        robot=puma560() if puma else None, rounds=args.rounds)
        if sp is not None:
            res.rows += e2.semiparametric_rows(sp, te.inputs(inputs["lwpr"])[sel],
                                               te.targets()[sel], rounds=args.rounds)
    except (ValueError, OSError, KeyError) as exc:
        print(f"rlwpr bench: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return interrupted("rlwpr bench: interrupted; nothing written")
    if args.json:
        print(json.dumps(res.to_dict(), indent=1, default=float))
    else:
        print(e2.table2_markdown(res))
    return 0
