"""The one-command reproduction of the paper: data set, E1, E2, E3, report.

:func:`load_config` reads the versioned configuration (``configs/paper.json``
by default; a variant file is deep-merged over it, so it only needs the keys
it changes; unknown keys are an error). :func:`reproduce` runs

1. the data set (:func:`rlwpr.datasets.make_dataset`, seeded);
2. E1 (:mod:`.e1`): LWPR on 18 inputs and RLWPR on 12, learning curves,
   RF counts, training time; optionally the RLWPR ablation;
3. E2 (:mod:`.e2`): Table II timings on E1's models;
4. E3 (:mod:`.e3`): adaptation under disturbances, with E1's RLWPR as the
   off-line network (``e3.use_e1_network``) or E3's own trainer;
5. the peers (:mod:`.peers`, if ``peers.enabled``): the learners a user would
   pick instead of LWPR on E1's task, beside E1's LWPR;

and writes the report folder (:mod:`.report`): ``report.md``,
``results.json``, PNG figures and the trained models (``.npz``).
Everything is seeded from ``seed``: a second run gives the same nMSE numbers
(timings differ).
"""

from __future__ import annotations

import copy
import json
import os
import platform
import sys
import time
from collections.abc import Mapping
from importlib import resources
from typing import Any

import numpy as np

__all__ = ["CONFIG_VERSION", "ConfigError", "default_config", "load_config", "model_file",
           "reproduce"]

#: The configuration format this code reads.
CONFIG_VERSION = 1


class ConfigError(ValueError):
    """A configuration file is unreadable, of the wrong version, or has unknown keys."""


def default_config() -> dict[str, Any]:
    """The shipped ``paper.json`` (full run and its ``quick`` overrides)."""
    text = resources.files("rlwpr.configs").joinpath("paper.json").read_text(encoding="utf-8")
    return json.loads(text)


# keys whose values are free-form dicts checked elsewhere (learner params, E3 fields, variants)
_OPEN = {("e1", "lwpr", "params"), ("e1", "rlwpr", "params"), ("e3", "settings"),
         ("e1", "ablation", "variants"), ("e1", "rlwpr_variants")}


def _merge(base: dict[str, Any], over: Mapping[str, Any], path: tuple[str, ...] = ()
           ) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in over.items():
        where = ".".join((*path, k))
        if path in _OPEN or (path[:1] == ("quick",) and path[1:] in _OPEN):
            out[k] = copy.deepcopy(v)
            continue
        if k not in base:
            raise ConfigError(f"unknown configuration key '{where}'; known keys here: "
                              f"{', '.join(sorted(base)) or '(none)'}")
        if isinstance(base[k], dict):
            if not isinstance(v, dict):
                raise ConfigError(f"configuration key '{where}' must be an object")
            out[k] = _merge(base[k], v, (*path, k))
        else:
            out[k] = copy.deepcopy(v)
    return out


def _check_open(cfg: Mapping[str, Any]) -> None:
    """Validate the free-form sections against the learners' and E3's parameters."""
    from ..lwpr import LWPR
    from ..recurrent import RLWPR
    from .e3 import E3Config

    e1 = cfg["e1"]
    for name, cls in (("lwpr", LWPR), ("rlwpr", RLWPR)):
        bad = set(e1[name].get("params", {})) - set(cls._DEFAULTS)
        if bad:
            raise ConfigError(f"unknown {cls.__name__} parameter(s) in e1.{name}.params: "
                              f"{', '.join(sorted(bad))}")
    for vname, over in [*e1["ablation"]["variants"].items(), *e1["rlwpr_variants"].items()]:
        bad = set(over) - set(RLWPR._DEFAULTS)
        if bad:
            raise ConfigError(f"unknown RLWPR parameter(s) in variant '{vname}': "
                              f"{', '.join(sorted(bad))}")
    fields = set(E3Config.__dataclass_fields__)
    bad = set(cfg["e3"]["settings"]) - fields
    if bad:
        raise ConfigError(f"unknown E3 setting(s) in e3.settings: {', '.join(sorted(bad))}; "
                          f"see rlwpr.experiments.e3.E3Config")


def load_config(path: str | os.PathLike[str] | None = None, quick: bool = False
                ) -> dict[str, Any]:
    """The effective configuration: paper.json, a variant file over it, then ``quick``.

    Raises:
        ConfigError: unreadable file, wrong ``config_version``, unknown keys or parameters.
    """
    cfg = default_config()
    if path is not None:
        try:
            with open(path, encoding="utf-8") as f:
                over = json.load(f)
        except (OSError, json.JSONDecodeError) as exc:
            raise ConfigError(f"cannot read configuration {path}: {exc}") from None
        if not isinstance(over, dict):
            raise ConfigError(f"configuration {path} must be a JSON object")
        if over.get("config_version", CONFIG_VERSION) != CONFIG_VERSION:
            raise ConfigError(f"configuration {path} has config_version "
                              f"{over.get('config_version')!r}; this rlwpr reads "
                              f"{CONFIG_VERSION}")
        cfg = _merge(cfg, over)
    quick_over = cfg.pop("quick", {})
    if quick:
        cfg = _merge(cfg, quick_over)
    cfg["mode"] = "quick" if quick else "full"
    _check_open(cfg)
    return cfg


def _bar_factory(enabled: bool, bars: list[Any]) -> Any:
    from .._progress import Progress

    def make(name: str, total: int, _: int = 0) -> Any:
        _close(bars)  # one bar at a time: the previous network is done
        bar = Progress(total, f"E1 {name}", enabled=enabled)
        bars.append(bar)
        return bar.update

    return make


def _close(bars: list[Any]) -> None:
    for b in bars:
        b.__exit__(None, None, None)
    bars.clear()


def reproduce(out: str | os.PathLike[str], config: Mapping[str, Any], seed: int | None = None,
              quiet: bool = False) -> dict[str, Any]:
    """Run the whole pipeline per ``config`` (from :func:`load_config`) into folder ``out``.

    Returns the results dictionary also written to ``out/results.json``.
    """
    from .. import __version__
    from .._progress import Progress
    from ..datasets import make_dataset, save_dataset
    from ..robots import puma560
    from . import e1, e2, e3, report

    cfg = copy.deepcopy(dict(config))
    if seed is not None:
        cfg["seed"] = int(seed)
    s = int(cfg["seed"])
    os.makedirs(out, exist_ok=True)
    t_all = time.perf_counter()
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    results: dict[str, Any] = {
        "rlwpr_version": __version__, "mode": cfg.get("mode", "full"), "seed": s,
        "config": cfg, "machine": {"python": sys.version.split()[0],
                                   "platform": platform.platform(),
                                   "cpus": os.cpu_count()}}
    seconds: dict[str, float] = {}

    # 1. data set
    t = time.perf_counter()
    dcfg = cfg["dataset"]
    n = int(dcfg["n_samples"])
    with Progress(n * 10, "data set (1 kHz steps)", enabled=not quiet) as bar:
        ds = make_dataset(n_samples=n, seed=s, n_test=int(dcfg["n_test"]),
                          coulomb=bool(dcfg["coulomb"]), progress=bar.update)
    save_dataset(os.path.join(out, "dataset.npz"), ds)
    seconds["dataset"] = time.perf_counter() - t
    results["dataset"] = {"n_samples": len(ds), "n_train": len(ds.train), "n_test": len(ds.test),
                          "movements": len(ds.movements), "seconds": seconds["dataset"]}
    say(f"data set: {len(ds.train)} train / {len(ds.test)} test samples, "
        f"{len(ds.movements)} movements ({seconds['dataset']:.1f} s)")

    # 2. E1
    t = time.perf_counter()
    bars: list[Any] = []
    r1 = e1.run_e1(ds, cfg["e1"], seed=s, progress=_bar_factory(not quiet, bars))
    _close(bars)
    if cfg["e1"]["ablation"]["enabled"]:
        r1.ablation = e1.ablation(ds, cfg["e1"], seed=s, progress=_bar_factory(not quiet, bars))
        _close(bars)
    seconds["e1"] = time.perf_counter() - t
    results["e1"] = r1.to_dict()
    for name, model in r1.models.items():
        model.save(os.path.join(out, model_file(name)))
    for name, f in r1.final.items():
        say(f"E1 {name}: train nMSE {f['train_nmse']:.4f}, test nMSE {f['test_nmse']:.4f}, "
            f"RFs {f['rfs_per_output']}, {f['seconds']:.1f} s")

    # 3. E2
    t = time.perf_counter()
    c2 = cfg["e2"]
    te = ds.test
    m = e1.select_movements(te.movement, int(c2["eval_samples"]), s + 2)
    X12, X18, Yte = te.inputs("q_d,qd_d")[m], te.inputs("q_d,qd_d,qdd_d")[m], te.targets()[m]
    say("E2: timing RNE, RLWPR, RLWPR-NV, LWPR ...")
    r2 = e2.run_e2(r1.models["RLWPR"], r1.models["LWPR"], X12, X18, Yte, robot=puma560(),
                   rounds=int(c2["rounds"]))
    if c2["scaling_init_Ds"]:
        tr = ds.train
        mt = e1.select_movements(tr.movement, int(c2["scaling_train_samples"]), s + 3)
        from ..recurrent import split_sequences

        seqs = split_sequences(tr.inputs("q_d,qd_d")[mt], tr.targets()[mt], tr.movement[mt])
        with Progress(len(c2["scaling_init_Ds"]), "E2 scaling (models)",
                      enabled=not quiet) as bar:
            for D in c2["scaling_init_Ds"]:
                r2.scaling += e2.scaling(seqs, X12, Yte, init_Ds=(float(D),), seed=s)
                bar.update(1)
    seconds["e2"] = time.perf_counter() - t
    results["e2"] = r2.to_dict()

    # 4. E3
    t = time.perf_counter()
    c3 = cfg["e3"]
    base3 = e3.quick_config() if cfg.get("mode") == "quick" else e3.full_config()
    settings = {k: tuple(v) if isinstance(v, list) else v for k, v in c3["settings"].items()}
    e3cfg = base3.replace(seed=s, **settings)
    net = r1.models["RLWPR"] if c3["use_e1_network"] else None
    with Progress(3 * e3cfg.repetitions, "E3 repetitions", enabled=not quiet) as bar:
        try:
            r3 = e3.run_e3(e3cfg, network=net, progress=lambda _msg: bar.update(1))
            e3_network = "E1" if net is not None else "E3 trainer"
        except Exception as exc:  # E1's network may make FEL unstable: fall back, say so
            if net is None:
                raise
            results["e3_fallback"] = f"{type(exc).__name__}: {exc}"
            say(f"E3 with E1's network failed ({exc}); using E3's own off-line trainer")
            r3 = e3.run_e3(e3cfg, network=None, progress=lambda _msg: bar.update(1))
            e3_network = "E3 trainer"
    seconds["e3"] = time.perf_counter() - t
    results["e3"] = {
        "network": e3_network,
        "config": {k: (list(v) if isinstance(v, tuple) else v)
                   for k, v in e3cfg.__dict__.items()},
        "payload_mass": r3.payload_mass.tolist(), "friction_scale": r3.friction_scale.tolist(),
        "nmse": {k: v.tolist() for k, v in r3.nmse.items()},
        "effort": {k: v.tolist() for k, v in r3.effort.items()},
        "ff_share": {k: v.tolist() for k, v in r3.ff_share.items()},
        "max_error": {k: v.tolist() for k, v in r3.max_error.items()},
        "summary": r3.summary(min(10, e3cfg.repetitions)),
        "seconds": r3.seconds, "info": r3.info, "paper": dict(e3.PAPER_NMSE)}
    say("E3 (joint-tracking nMSE, last repetition): " + ", ".join(
        f"{k} {v:.4f}" for k, v in r3.final().items()))

    # 4b. peers: the learners a user would pick instead, on E1's task (issue 13)
    pc = cfg.get("peers", {})
    if pc.get("enabled"):
        from . import peers

        t = time.perf_counter()
        pcfg = {**pc, "lwpr_params": cfg["e1"]["lwpr"].get("params", {}),
                "lwpr_presentations": cfg["e1"]["presentations"]}
        results["peers"] = peers.run_peers(ds, pcfg, lwpr=r1.models["LWPR"],
                                           lwpr_seconds=r1.final["LWPR"]["seconds"], seed=s,
                                           progress=say)
        seconds["peers"] = time.perf_counter() - t

    # 5. report
    t = time.perf_counter()
    figs = report.figures(out, r1, r3, ds)
    seconds["report"] = time.perf_counter() - t
    seconds["total"] = time.perf_counter() - t_all
    results["seconds"] = seconds
    results["figures"] = figs
    results["models"] = [model_file(k) for k in r1.models]
    with open(os.path.join(out, "results.json"), "w", encoding="utf-8") as f:
        json.dump(_jsonable(results), f, indent=1, allow_nan=True)
    report.write_markdown(os.path.join(out, "report.md"), results, r2)
    say(f"wrote {os.path.join(out, 'report.md')} ({seconds['total']:.0f} s in all)")
    return results


def model_file(name: str) -> str:
    """File name of a trained E1 network, e.g. "RLWPR (global recurrence)" →
    "rlwpr_global_recurrence.npz"."""
    slug = "".join(c if c.isalnum() else "_" for c in name.lower())
    return "_".join(t for t in slug.split("_") if t) + ".npz"


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return x
