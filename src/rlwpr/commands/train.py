"""``rlwpr train``: train LWPR or RLWPR on a data set file and save the model.

Example: ``rlwpr dataset --out puma.npz && rlwpr train puma.npz --model rlwpr
--out rlwpr.npz``. Inputs, parameters and the number of presentations come
from the E1 section of the configuration (``paper.json``, or ``--config``);
``--presentations`` and ``--param NAME=VALUE`` override them.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

from ._args import (
    MAX_PRESENTATIONS,
    MAX_SEED,
    UsageError,
    input_file,
    int_range,
    interrupted,
    output_file,
    seed_type,
)

#: Training presentations on an imported log, in epochs of its training split.
EPOCHS_IMPORTED = 10


def register(subparsers: Any) -> None:
    """Add the ``train`` sub-parser."""
    p = subparsers.add_parser(
        "train",
        help="train LWPR or RLWPR on a data set (.npz) and save the model",
        description=(
            "Train on the training split of a data set written by 'rlwpr dataset' or "
            "'rlwpr import', with the E1 hyper-parameters of the configuration. On a "
            "simulated PUMA set: LWPR, RFWR or SSGPR on the desired (q, q̇, q̈), RLWPR on "
            "(q, q̇), target the gravity-free feed-forward torque tau_ff; on an imported "
            "robot log: the set's inputs (q, q̇, q̈; --inputs picks fields), target the "
            "measured torque, 10 shuffled epochs. --model semiparametric: the URDF's "
            "rigid-body model identified on-line plus a residual learner. Prints the "
            "train/test nMSE and saves the model (.npz, read with rlwpr.load)."
        ),
    )
    p.add_argument("data", metavar="DATASET",
                   help="data set file (.npz) from 'rlwpr dataset' or 'rlwpr import'")
    p.add_argument("--model", choices=("lwpr", "rfwr", "rlwpr", "ssgpr", "semiparametric"),
                   default="rlwpr",
                   help="which learner (default rlwpr; rfwr takes LWPR's E1 parameters; "
                        "ssgpr is configured as the peers' table: 450 orthogonal features + "
                        "linear, ARD length-scales fitted on the training split starting "
                        "from the inputs' std, then one shuffled pass; semiparametric: see --urdf)")
    p.add_argument("--out", required=True, metavar="FILE", help="output model file (.npz)")
    p.add_argument("--config", default=None, metavar="FILE",
                   help="configuration JSON deep-merged over paper.json")
    p.add_argument("--presentations", type=int_range(1, MAX_PRESENTATIONS), default=None,
                   metavar="N", help="training presentations, 1 to "
                   f"{MAX_PRESENTATIONS} (default: the config's e1.presentations; an RLWPR "
                   "presented whole movements may present up to one movement more)")
    p.add_argument("--inputs", default=None, metavar="FIELDS",
                   help="comma-separated input fields (default: the config's)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="override a learner parameter (VALUE parsed as JSON), repeatable")
    p.add_argument("--seed", type=seed_type, default=0, metavar="S",
                   help=f"random seed, 0 to {MAX_SEED} (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.add_argument("--urdf", default=None, metavar="FILE",
                   help="--model semiparametric: the robot's URDF")
    p.add_argument("--joints", default=None, metavar="NAME,NAME,...",
                   help="--model semiparametric: the URDF joints to model (others locked)")
    p.add_argument("--residual", default="lwpr",
                   choices=("lwpr", "rfwr", "rlwpr", "ssgpr", "none"),
                   help="--model semiparametric: the residual learner (default lwpr)")
    p.set_defaults(func=run)


def _params(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for it in items:
        name, sep, value = it.partition("=")
        if not sep or not name:
            raise ValueError(f"--param needs NAME=VALUE, got {it!r}")
        try:
            out[name] = json.loads(value)
        except json.JSONDecodeError:
            out[name] = value
    return out


def run(args: argparse.Namespace) -> int:
    """Train and save; returns the exit code."""
    from .._progress import Progress
    from ..datasets import load_dataset
    from ..experiments import e1
    from ..experiments.reproduce import ConfigError, load_config
    from ..lwpr import LWPR, RFWR
    from ..recurrent import RLWPR
    from ..ssgpr import SSGPR

    if args.model == "semiparametric":
        from . import train_semiparametric

        try:
            sp_params = _params(args.param)
        except ValueError as exc:
            print(f"rlwpr train: error: {exc}", file=sys.stderr)
            return 2
        return train_semiparametric.run(args, sp_params)
    if args.urdf or args.joints:
        print("rlwpr train: error: --urdf and --joints are for --model semiparametric",
              file=sys.stderr)
        return 2
    existed = os.path.exists(args.out)
    try:
        output_file(args.out, suffix=".npz", what="the model")
        input_file(args.data, "dataset")
        full = load_config(args.config)
        cfg = full["e1"]
        cls = {"lwpr": LWPR, "rfwr": RFWR, "rlwpr": RLWPR, "ssgpr": SSGPR}[args.model]
        spec = cfg["rlwpr" if cls is RLWPR else "lwpr"]
        if cls is SSGPR:
            gp = full["peers"]["ssgpr"]
            params = {"n_features": int(gp["n_features"]), "linear": bool(gp["linear"]),
                      "orthogonal": bool(gp["orthogonal"]), "seed": int(args.seed),
                      **_params(args.param)}
        else:
            params = {**spec.get("params", {}), **_params(args.param)}
        names = set(cls._PARAMETERS) if cls is not SSGPR else set(SSGPR(1, 1).params)
        unknown = set(params) - names
        if unknown:
            raise ValueError(f"unknown {cls.__name__} parameter(s): {', '.join(sorted(unknown))}")
        ds = load_dataset(args.data)
        imported = ds.generation.get("source") == "robot log"
        # a simulated PUMA set: the config's inputs (the desired state); an imported
        # log: the data set's own defaults (measured q, q̇, q̈ → τ)
        inputs = (e1.default_inputs(ds, "rlwpr" if cls is RLWPR else "lwpr", cfg)
                  if args.inputs is None else args.inputs)
        if not inputs.strip() or "" in [f.strip() for f in inputs.split(",")]:
            raise UsageError(f"--inputs {inputs!r}: empty field name; give comma-separated "
                             "fields, e.g. q,qd,qdd")
        try:
            fields = ds.field_names(inputs)
        except ValueError as exc:
            raise UsageError(f"--inputs: {exc}") from None
        target = ds.defaults["target"]
        if target in fields:
            raise UsageError(f"--inputs: {target} is the learning target; it cannot be an "
                             "input")
        cls(ds.n_joints * len(fields), ds.n_joints, **params)  # parameter values checked
        tr, te = ds.train, ds.test
        X, Y = tr.inputs(inputs), tr.targets()
        rate = ds.generation.get("sample_rate_hz")
        rate = float(rate) if isinstance(rate, (int, float)) and rate > 0 else None
        if cls is RLWPR:
            if "input_history" not in params:  # the config's fields → columns
                params.update({k: v for k, v in e1.rlwpr_params(tr, spec, inputs).items()
                               if k == "input_history"})
            if params.get("input_history") and "history_lag" not in params:
                params["history_lag"] = e1.history_lag(rate)  # from the sample rate
        model = cls(X.shape[1], Y.shape[1], **params)
    except (UsageError, ConfigError, ValueError, TypeError, OSError, KeyError) as exc:
        print(f"rlwpr train: error: {exc}", file=sys.stderr)
        return 2
    # an imported log: 10 shuffled epochs of its training split (the protocol);
    # a PUMA set: the config's presentations
    P = int(args.presentations or (EPOCHS_IMPORTED * len(X) if imported else
                                   cfg["presentations"]))
    if not 1 <= P <= MAX_PRESENTATIONS:
        print(f"rlwpr train: error: presentations {P} out of range [1, {MAX_PRESENTATIONS}]",
              file=sys.stderr)
        return 2
    evals = {"train": (X, Y, tr.movement),
             "test": (te.inputs(inputs), te.targets(), te.movement) if len(te) else
             (X, Y, tr.movement)}
    from ..experiments.warmup import warm_up

    t0 = time.perf_counter()
    if cls is SSGPR:
        return _train_ssgpr(args, model, X, Y, tr, te, inputs, full["peers"]["ssgpr"], t0,
                            "length_scales" in _params(args.param))
    try:
        compile_s = warm_up()
        with Progress(P, f"training {cls.__name__}", enabled=not args.quiet) as bar:
            curve, secs = e1.train_with_curve(model, X, Y, tr.movement, P, P, evals,
                                              seed=args.seed, progress=bar.update,
                                              **(e1._order_of(cfg) if cls is RLWPR else {}))
        model.save(args.out)
    except KeyboardInterrupt:
        left = f"{args.out} unchanged" if existed else f"{args.out} not created"
        return interrupted(f"rlwpr train: interrupted; no model written ({left})")
    except OSError as exc:  # a full disk, a file size limit, the folder removed meanwhile
        left = f"{args.out} unchanged" if existed else f"{args.out} not created"
        print(f"rlwpr train: error: {exc.strerror or exc}; no model written ({left})",
              file=sys.stderr)
        return 1
    if not args.quiet:
        test = f"{curve.test_nmse[-1]:.4f}" if len(te) else "— (no test split)"
        done = curve.presentations[-1]
        hist = ""
        if cls is RLWPR and model.input_history:  # what the input history is (rlwpr.md §1b)
            at = f" at {rate:.4g} Hz" if rate is not None else ""
            hist = (f"; input history on {len(model.input_history)} inputs, history_lag "
                    f"{model.history_lag}{at}")
        print(f"{cls.__name__} on {inputs} ({X.shape[1]} inputs{hist}): {done} presentations in "
              f"{secs:.1f} s; train nMSE {curve.train_nmse[-1]:.4f}, test nMSE {test}; "
              f"RFs per output {model.num_rfs}; wrote {args.out} "
              f"({time.perf_counter() - t0:.1f} s in all, of which {compile_s:.1f} s numba "
              "compilation or cache load)")
    return 0


def _train_ssgpr(args: argparse.Namespace, model: Any, X: Any, Y: Any, tr: Any, te: Any,
                 inputs: str, gp: dict[str, Any], t0: float, ell_given: bool) -> int:
    """SSGPR as in the peers' table (:func:`rlwpr.experiments.peers.fit_ssgpr`); a
    posterior counts each sample once, so ``--presentations`` does not apply."""
    import numpy as np

    from ..experiments.e1 import _evaluate
    from ..experiments.peers import fit_ssgpr

    try:
        model, secs = fit_ssgpr(X, Y, gp, seed=args.seed, params=model.params,
                                ell_from_std=not ell_given)
        tr_nmse = _evaluate(model, X, Y, tr.movement)[0]
        te_nmse = _evaluate(model, te.inputs(inputs), te.targets(), te.movement)[0] if len(
            te) else None
        model.save(args.out)
    except KeyboardInterrupt:
        return interrupted(f"rlwpr train: interrupted; no model written ({args.out} unchanged)")
    except (ValueError, np.linalg.LinAlgError) as exc:
        print(f"rlwpr train: error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        test = f"{te_nmse:.4f}" if te_nmse is not None else "— (no test split)"
        print(f"SSGPR on {inputs} ({X.shape[1]} inputs, {model.n_basis} basis functions): "
              f"hyper-parameters {model.hyperparameter_fit['seconds']:.1f} s, one pass of "
              f"{len(X)} updates in {secs:.1f} s; train nMSE {tr_nmse:.4f}, test nMSE {test}; "
              f"wrote {args.out} ({time.perf_counter() - t0:.1f} s in all)")
    return 0
