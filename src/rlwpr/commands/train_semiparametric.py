"""``rlwpr train --model semiparametric --urdf FILE``: the rigid-body model of a URDF plus a
residual learner (:class:`rlwpr.SemiparametricDynamics`), on any data set.

Inputs are three fields (q, q̇, q̈): the data set's defaults (a simulated PUMA set: the
desired state; an imported log: the measured state) unless ``--inputs`` names others; the
target is the data set's default. A target named ``tau_ff`` (the gravity-free torque of
the simulated sets) gets the gravity-free regressor. Training: shuffled epochs of
``update`` over the training split (``--residual rlwpr``, recurrent: the movements in a
shuffled order, each in time order from a reset state); ``--presentations`` in samples,
default 10 epochs of an imported log or the configuration's E1 presentations.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import Any

from ._args import MAX_PRESENTATIONS, UsageError, input_file, interrupted, output_file

#: Default training of an imported log, in epochs of its training split.
EPOCHS_IMPORTED = 10


#: SemiparametricDynamics parameters with an option of their own (not --param).
_OPTIONS = {"robot": "--urdf", "joints": "--joints", "residual": "--residual"}


def _check_param_names(params: dict[str, Any], cls: type) -> None:
    """Refuse --param names the model does not take (listing those it takes), and those
    given by an option of their own."""
    import inspect

    own = [k for k in params if k in _OPTIONS]
    if own:
        raise UsageError(f"--param {own[0]}: give it as {_OPTIONS[own[0]]}")
    known = [k for k in inspect.signature(cls.__init__).parameters
             if k not in ("self", *_OPTIONS)]
    unknown = [k for k in params if k not in known]
    if unknown:
        raise UsageError(f"unknown SemiparametricDynamics parameter(s): {', '.join(unknown)} "
                         f"(known: {', '.join(known)})")


def run(args: argparse.Namespace, params: dict[str, Any]) -> int:
    """Train and save the semiparametric model; returns the exit code."""
    from ..datasets import load_dataset
    from ..experiments.e1 import _evaluate
    from ..experiments.reproduce import ConfigError, load_config
    from ..semiparametric import SemiparametricDynamics

    try:
        output_file(args.out, suffix=".npz", what="the model")
        input_file(args.data, "dataset")
        if not args.urdf:
            raise UsageError("--model semiparametric needs --urdf FILE (the robot's URDF)")
        urdf = args.urdf
        if not os.path.isfile(urdf):
            raise UsageError(f"--urdf {urdf}: no such file")
        joints = None if not args.joints else [j.strip() for j in args.joints.split(",")]
        _check_param_names(params, SemiparametricDynamics)
        ds = load_dataset(args.data)
        imported = ds.generation.get("source") == "robot log"
        inputs = args.inputs or ds.defaults["inputs"]
        try:
            fields = ds.field_names(inputs)
        except ValueError as exc:
            raise UsageError(f"--inputs: {exc}") from None
        if len(fields) != 3:
            raise UsageError(f"--inputs: the semiparametric model takes three fields "
                             f"(q, q̇, q̈), got {fields}")
        target = ds.defaults["target"]
        params = {"gravity": target != "tau_ff", **params}
        model = SemiparametricDynamics(urdf, joints=joints, residual=args.residual, **params)
        if model.n != ds.n_joints:
            names = [model.robot.pin_model.names[i] for i in range(1, model.n + 1)]
            raise UsageError(f"the URDF model has {model.n} joints ({', '.join(names)}), the "
                             f"data set {ds.n_joints}: choose them with --joints")
        tr, te = ds.train, ds.test
        X, Y = tr.inputs(inputs), tr.targets()
        cfg = load_config(args.config)["e1"]
    except (UsageError, ConfigError, ValueError, TypeError, OSError, KeyError) as exc:
        print(f"rlwpr train: error: {exc}", file=sys.stderr)
        return 2
    P = int(args.presentations or (EPOCHS_IMPORTED * len(X) if imported
                                   else cfg["presentations"]))
    if not 1 <= P <= MAX_PRESENTATIONS:
        print(f"rlwpr train: error: presentations {P} out of range [1, {MAX_PRESENTATIONS}]",
              file=sys.stderr)
        return 2
    epochs = max(1, math.ceil(P / len(X)))
    t0 = time.perf_counter()
    try:
        model.fit(X, Y, epochs=epochs, shuffle=True, seed=args.seed, groups=tr.movement)
        secs = time.perf_counter() - t0
        model.save(args.out)
    except (ValueError, OSError) as exc:  # the data refused by the model, an unwritable file
        print(f"rlwpr train: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return interrupted(f"rlwpr train: interrupted; no model written ({args.out} unchanged)")
    if not args.quiet:
        train = _evaluate(model, X, Y, tr.movement)[0]
        test = (f"{_evaluate(model, te.inputs(inputs), te.targets(), te.movement)[0]:.4f}"
                if len(te) else "— (no test split)")
        print(f"SemiparametricDynamics ({model.n_params} parameters, residual "
              f"{model.params['residual']}) on {inputs}: {epochs} epoch(s) of {len(X)} "
              f"samples in {secs:.1f} s; train nMSE {train:.4f}, test nMSE {test}; wrote "
              f"{args.out}")
    return 0
