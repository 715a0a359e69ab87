"""The one-command reproduction of the paper: data set, E1, E2, E3, report.

:func:`load_config` reads the versioned configuration (``configs/paper.json``
by default; a variant file is deep-merged over it, so it only needs the keys
it changes; unknown keys are an error); every size of a full and of a quick run is
there (``quick`` is deep-merged over the rest by ``--quick``). :func:`reproduce` runs
the :data:`STEPS`, one function each (``step_*``, passing a :class:`Run` on):

1. the data set (:func:`rlwpr.datasets.make_dataset`, seeded);
2. E1 (:mod:`.e1`): LWPR on 18 inputs and RLWPR on 12, learning curves,
   RF counts, training time; optionally the RLWPR ablation;
3. E2 (:mod:`.e2`): Table II timings on E1's models;
4. E3 (:mod:`.e3`): adaptation under disturbances, with E1's RLWPR as the
   off-line network (``e3.use_e1_network``) or E3's own trainer;
5. E4 (:mod:`.e4`, not in the paper): the PUMA 560 with actuator lag, the
   delivered torque learned free-running — a task where output feedback belongs;
6. the peers (:mod:`.peers`, if ``peers.enabled``): the learners a user would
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
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from .._files import write_text

__all__ = ["CONFIG_VERSION", "STEPS", "ConfigError", "Run", "default_config", "load_config",
           "model_file", "reproduce", "start", "step_dataset", "step_e1", "step_e2", "step_e3",
           "step_e4", "step_peers", "step_report", "step_warmup"]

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
         ("e1", "ablation", "variants"), ("e1", "rlwpr_variants"), ("e1", "extra_lwpr"),
         ("e4", "params"), ("e4", "lwpr_params")}


# keys whose value replaces the default wholesale (so that {} can switch them off)
_REPLACE = {("e1", "extra_lwpr")}


def _merge(base: dict[str, Any], over: Mapping[str, Any], path: tuple[str, ...] = ()
           ) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in over.items():
        where = ".".join((*path, k))
        key = (*path, k)
        if key in _REPLACE or (key[:1] == ("quick",) and key[1:] in _REPLACE):
            if not isinstance(v, dict):
                raise ConfigError(f"configuration key '{where}' must be an object")
            out[k] = copy.deepcopy(v)
            continue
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
    """Validate the whole configuration before any work: sizes, the learners' parameters
    (by building each network of E1, its variants and the ablation), input fields and the
    E3 settings, so that a bad value fails at once rather than after minutes of work."""
    from ..datasets import FIELDS
    from ..lwpr import LWPR
    from ..recurrent import RLWPR
    from .e3 import EXTRA_RUNS, E3Config

    def count(where: str, v: Any, lo: int, hi: int = 10**9) -> None:
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ConfigError(f"{where} must be an integer in [{lo}, {hi}], got {v!r}")

    count("seed", cfg["seed"], 0, 2**32 - 1)
    d = cfg["dataset"]
    count("dataset.n_samples", d["n_samples"], 100, 10_000_000)
    count("dataset.n_test", d["n_test"], 0, d["n_samples"] - 100)
    e1 = cfg["e1"]
    for k in ("presentations", "eval_every", "eval_train_samples", "eval_test_samples"):
        count(f"e1.{k}", e1[k], 1, 100_000_000)
    count("e1.ablation.presentations", e1["ablation"]["presentations"], 1, 100_000_000)
    c2 = cfg["e2"]
    count("e2.rounds", c2["rounds"], 1, 1000)
    count("e2.eval_samples", c2["eval_samples"], 1, 10_000_000)
    count("e2.scaling_train_samples", c2["scaling_train_samples"], 0, 10_000_000)

    def build(where: str, cls: type, inputs: Any, params: Mapping[str, Any]) -> None:
        fields = [f.strip() for f in str(inputs).split(",")]
        bad_f = [f for f in fields if f not in FIELDS or FIELDS[f][2] != "joint"]
        if not isinstance(inputs, str) or bad_f:
            raise ConfigError(f"e1.{'lwpr' if cls is LWPR else 'rlwpr'}.inputs: unknown data "
                              f"set field(s) {bad_f or inputs!r}; "
                              f"known: {', '.join(k for k in FIELDS if FIELDS[k][2] == 'joint')}")
        bad = set(params) - set(cls._PARAMETERS)
        if bad:
            raise ConfigError(f"unknown {cls.__name__} parameter(s) in {where}: "
                              f"{', '.join(sorted(bad))}")
        try:
            cls(6 * len(fields), 6, **params)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"invalid {cls.__name__} parameter in {where}: {exc}") from None

    build("e1.lwpr.params", LWPR, e1["lwpr"]["inputs"], e1["lwpr"].get("params", {}))
    base = e1["rlwpr"].get("params", {})
    build("e1.rlwpr.params", RLWPR, e1["rlwpr"]["inputs"], base)
    for section in ("rlwpr_variants", "ablation"):
        variants = e1[section] if section == "rlwpr_variants" else e1[section]["variants"]
        for vname, over in variants.items():
            if not isinstance(over, dict):
                raise ConfigError(f"variant '{vname}' must be an object of RLWPR parameters")
            build(f"variant '{vname}'", RLWPR, e1["rlwpr"]["inputs"], {**base, **over})
    fields = E3Config.__dataclass_fields__
    settings = cfg["e3"]["settings"]
    bad = set(settings) - set(fields)
    if bad:
        raise ConfigError(f"unknown E3 setting(s) in e3.settings: {', '.join(sorted(bad))}; "
                          f"see rlwpr.experiments.e3.E3Config")
    ref = E3Config()
    for k, v in settings.items():
        default = getattr(ref, k)
        ok = (isinstance(v, bool) if isinstance(default, bool) else
              isinstance(v, int) and not isinstance(v, bool) if isinstance(default, int) else
              isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
              if isinstance(default, float) else
              isinstance(v, str) if isinstance(default, str) else
              v is None or (isinstance(v, list) and all(
                  isinstance(t, (int, float)) and not isinstance(t, bool) and np.isfinite(t)
                  for t in v) and (default is None or len(v) == len(default))))
        if not ok:
            raise ConfigError(f"e3.settings.{k} must be like the default {default!r}, got {v!r}")
    if "repetitions" in settings:
        count("e3.settings.repetitions", settings["repetitions"], 1, 10_000)
    extra = cfg["e3"]["extra_runs"]
    if not isinstance(extra, list) or not set(extra) <= set(EXTRA_RUNS):
        raise ConfigError(f"e3.extra_runs must be a list of {list(EXTRA_RUNS)}, got {extra!r}")


def load_config(path: str | os.PathLike[str] | None = None, quick: bool = False
                ) -> dict[str, Any]:
    """The effective configuration: paper.json, a variant file over it, then ``quick``.

    Raises:
        ConfigError: unreadable file, wrong ``config_version``, unknown keys or parameters.
    """
    cfg = default_config()
    if path is not None:
        if not os.path.isfile(path):
            raise ConfigError(f"{os.fspath(path)}: no such file")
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
        # the quick section (paper.json's, with a variant file's own quick section merged
        # over it) overrides every key of the full run, E3's sizes included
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


@dataclass
class Run:
    """What one :func:`reproduce` run carries from step to step: the folder, the
    configuration and seed, the results written to ``results.json`` (``seconds``: the
    wall time of each step), and each step's outcome for the later ones."""

    out: str
    cfg: dict[str, Any]
    seed: int
    quiet: bool
    say: Callable[..., None]
    results: dict[str, Any]
    seconds: dict[str, float] = field(default_factory=dict)
    t_all: float = 0.0
    ds: Any = None  #: the data set (step_dataset)
    r1: Any = None  #: E1Result (step_e1)
    r2: Any = None  #: E2Result (step_e2)
    r3: Any = None  #: E3Result (step_e3)
    e4_figure: str | None = None  #: E4's figure file (step_e4; None when E4 is off)


def start(out: str | os.PathLike[str], config: Mapping[str, Any], seed: int | None = None,
          quiet: bool = False) -> Run:
    """A run of ``config`` into folder ``out`` (created), before any step."""
    from .. import __version__

    cfg = copy.deepcopy(dict(config))
    if seed is not None:
        cfg["seed"] = int(seed)
    s = int(cfg["seed"])
    os.makedirs(out, exist_ok=True)
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    results: dict[str, Any] = {
        "rlwpr_version": __version__, "mode": cfg.get("mode", "full"), "seed": s,
        "config": cfg, "machine": {"python": sys.version.split()[0],
                                   "platform": platform.platform(),
                                   "cpus": os.cpu_count()}}
    return Run(os.fspath(out), cfg, s, quiet, say, results, t_all=time.perf_counter())


def step_warmup(run: Run) -> None:
    """numba: compile the kernels (or load them from numba's cache) before anything is
    timed, so that E1's training times are the learners' and not the compiler's."""
    from .warmup import warm_up

    seconds, say = run.seconds, run.say
    seconds["numba_warmup"] = warm_up()
    say(f"numba kernels compiled or loaded from the cache ({seconds['numba_warmup']:.1f} s, "
        "not part of any timing below)")


def step_dataset(run: Run) -> None:
    """The PUMA 560 data set (seeded), saved as ``dataset.npz``."""
    from .._progress import Progress
    from ..datasets import make_dataset, save_dataset

    cfg, s, say, out, seconds = run.cfg, run.seed, run.say, run.out, run.seconds
    t = time.perf_counter()
    dcfg = cfg["dataset"]
    n = int(dcfg["n_samples"])
    with Progress(n * 10, "data set (1 kHz steps)", enabled=not run.quiet) as bar:
        ds = make_dataset(n_samples=n, seed=s, n_test=int(dcfg["n_test"]),
                          coulomb=bool(dcfg["coulomb"]), progress=bar.update)
    save_dataset(os.path.join(out, "dataset.npz"), ds)
    seconds["dataset"] = time.perf_counter() - t
    run.results["dataset"] = {"n_samples": len(ds), "n_train": len(ds.train),
                              "n_test": len(ds.test), "movements": len(ds.movements),
                              "seconds": seconds["dataset"]}
    say(f"data set: {len(ds.train)} train / {len(ds.test)} test samples, "
        f"{len(ds.movements)} movements ({seconds['dataset']:.1f} s)")
    run.ds = ds


def step_e1(run: Run) -> None:
    """E1: LWPR and RLWPR (and the configured variants) with learning curves, the
    ablation if enabled; the trained networks saved as ``<name>.npz``."""
    from . import e1

    cfg, s, say, out, ds = run.cfg, run.seed, run.say, run.out, run.ds
    t = time.perf_counter()
    bars: list[Any] = []
    r1 = e1.run_e1(ds, cfg["e1"], seed=s, progress=_bar_factory(not run.quiet, bars))
    _close(bars)
    if cfg["e1"]["ablation"]["enabled"]:
        r1.ablation = e1.ablation(ds, cfg["e1"], seed=s,
                                  progress=_bar_factory(not run.quiet, bars))
        _close(bars)
    run.seconds["e1"] = time.perf_counter() - t
    run.results["e1"] = r1.to_dict()
    for name, model in r1.models.items():
        model.save(os.path.join(out, model_file(name)))
    for name, f in r1.final.items():
        say(f"E1 {name}: train nMSE {f['train_nmse']:.4f}, test nMSE {f['test_nmse']:.4f}, "
            f"RFs {f['rfs_per_output']}, {f['seconds']:.1f} s")
    run.r1 = r1


def step_e2(run: Run) -> None:
    """E2: Table II timings (RNE, RLWPR, RLWPR-NV, LWPR) on E1's networks; the scaling
    with the RF count if ``e2.scaling_init_Ds`` is not empty."""
    from .._progress import Progress
    from ..robots import puma560
    from . import e1, e2

    cfg, s, say, ds, r1 = run.cfg, run.seed, run.say, run.ds, run.r1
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
                      enabled=not run.quiet) as bar:
            for D in c2["scaling_init_Ds"]:
                r2.scaling += e2.scaling(seqs, X12, Yte, init_Ds=(float(D),), seed=s)
                bar.update(1)
    run.seconds["e2"] = time.perf_counter() - t
    run.results["e2"] = r2.to_dict()
    run.r2 = r2


def run_e3_with_fallbacks(run_e3: Callable[..., Any], cfg: Any, net: Any,
                          runs: tuple[str, ...], no_network: tuple[str, ...],
                          results: dict[str, Any], say: Callable[[str], None],
                          progress: Callable[[str], None], bar: Any = None) -> tuple[Any, str]:
    """E3's runs with E1's network ``net``; if they fail, with E3's own off-line network;
    if that fails too, those of ``runs`` that need no RLWPR network (``no_network``: RNE
    and the extra runs, e.g. SSGPR_FEL), and last RNE alone. Every fallback is said and
    recorded in ``results`` (``e3_fallback``, ``e3_failed``, ``e3_dropped``). Returns
    (result, network used: "E1", "E3 trainer" or "none")."""

    def restart() -> None:
        if bar is not None:
            bar.count = 0

    try:
        return run_e3(cfg, network=net, runs=runs, progress=progress), (
            "E1" if net is not None else "E3 trainer")
    except Exception as exc:  # E1's network may make FEL unstable: fall back, say so
        if net is None:
            raise
        results["e3_fallback"] = f"{type(exc).__name__}: {exc}"
        say(f"E3 with E1's network failed ({exc}); using E3's own off-line trainer")
    restart()
    try:
        return run_e3(cfg, network=None, runs=runs, progress=progress), "E3 trainer"
    except Exception as exc2:  # a miss to report, not a crash of the whole run
        results["e3_failed"] = f"{type(exc2).__name__}: {exc2}"
    own = tuple(r for r in runs if r in no_network)
    if own != ("RNE",):
        say(f"E3 with E3's own network failed too ({results['e3_failed']}); only the runs "
            f"without an RLWPR network are reported ({', '.join(own)})")
        restart()
        try:
            return run_e3(cfg, network=None, runs=own, progress=progress), "none"
        except Exception as exc3:
            results["e3_dropped"] = f"{type(exc3).__name__}: {exc3}"
            say(f"those failed too ({exc3}); only the nominal RNE run is reported")
    else:
        say(f"E3 with E3's own network failed too ({results['e3_failed']}); only the "
            "nominal RNE run is reported")
    restart()
    return run_e3(cfg, network=None, runs=("RNE",), progress=progress), "none"


def step_e3(run: Run) -> None:
    """E3: adaptation under disturbances by feedback error learning, with E1's RLWPR as
    the off-line network (``e3.use_e1_network``; E3's own trainer if that fails, said in
    ``e3_fallback``). The sizes are ``e3.settings`` of the configuration over
    :class:`.e3.E3Config`'s defaults (``quick.e3.settings`` in paper.json for --quick)."""
    from .._progress import Progress
    from . import e3

    cfg, s, say, r1, results = run.cfg, run.seed, run.say, run.r1, run.results
    t = time.perf_counter()
    c3 = cfg["e3"]
    settings = {k: tuple(v) if isinstance(v, list) else v for k, v in c3["settings"].items()}
    e3cfg = e3.E3Config(**{**settings, "seed": s})
    net = r1.models["RLWPR"] if c3["use_e1_network"] else None
    runs3 = (*e3.RUNS, *c3["extra_runs"])
    def rep_done(msg: str) -> None:  # one line per run and repetition (and other news)
        if " rep " in msg:
            bar.update(1)

    with Progress(len(runs3) * e3cfg.repetitions,
                  f"E3 ({len(runs3)} runs × {e3cfg.repetitions} repetitions)",
                  enabled=not run.quiet) as bar:
        r3, e3_network = run_e3_with_fallbacks(e3.run_e3, e3cfg, net, runs3,
                                               ("RNE", *e3.EXTRA_RUNS), results, say,
                                               rep_done, bar)
    run.seconds["e3"] = time.perf_counter() - t
    results["e3"] = {"network": e3_network, **r3.to_dict()}
    say("E3 (joint-tracking nMSE, last repetition): " + ", ".join(
        f"{k} {v:.4f}" for k, v in r3.final().items()))
    run.r3 = r3


def step_e4(run: Run) -> None:
    """E4 (:mod:`.e4`, not in the paper): actuator dynamics, where output feedback is the
    right tool, if ``e4.enabled``; its figure's file name in ``run.e4_figure``."""
    from . import e4

    cfg, s, say, out, seconds = run.cfg, run.seed, run.say, run.out, run.seconds
    c4 = cfg.get("e4", {})
    if not c4.get("enabled", False):
        return
    t = time.perf_counter()
    say("E4: PUMA 560 with actuator lag, learning the delivered torque ...")
    r4 = e4.run_e4(c4, seed=s)
    seconds["e4"] = time.perf_counter() - t
    run.results["e4"] = r4.to_dict()
    fig = e4.plot_e4(r4, os.path.join(out, e4.FIGURE))
    tg = r4.config["targets"]
    say(f"E4: RLWPR nMSE {tg['rlwpr']:.3e}, {tg['gain_over_feedforward']:.1f}x better than the "
        f"best feed-forward learner, {tg['ratio_to_series_parallel']:.2f}x the series-parallel "
        f"one ({seconds['e4']:.0f} s)")
    run.e4_figure = os.path.basename(fig)


def step_peers(run: Run) -> None:
    """The peers (:mod:`.peers`, if ``peers.enabled``): the learners a user would pick
    instead of LWPR, on E1's task, beside E1's LWPR."""
    cfg, s, say, ds, r1 = run.cfg, run.seed, run.say, run.ds, run.r1
    pc = cfg.get("peers", {})
    if pc.get("enabled"):
        from . import peers

        t = time.perf_counter()
        pcfg = {**pc, "lwpr_params": cfg["e1"]["lwpr"].get("params", {}),
                "lwpr_presentations": cfg["e1"]["presentations"]}
        run.results["peers"] = peers.run_peers(ds, pcfg, lwpr=r1.models["LWPR"],
                                               lwpr_seconds=r1.final["LWPR"]["seconds"],
                                               seed=s, progress=say)
        run.seconds["peers"] = time.perf_counter() - t


def step_report(run: Run) -> None:
    """The figures, ``results.json`` (NaN and infinity written as null, listed under
    ``non_finite``) and ``report.md``."""
    from . import report

    out, say, seconds, results = run.out, run.say, run.seconds, run.results
    t = time.perf_counter()
    figs = report.figures(out, run.r1, run.r3, run.ds)
    if run.e4_figure is not None:
        figs["e4"] = run.e4_figure
    seconds["report"] = time.perf_counter() - t
    seconds["total"] = time.perf_counter() - run.t_all
    results["seconds"] = seconds
    results["figures"] = figs
    results["models"] = [model_file(k) for k in run.r1.models]
    non_finite: dict[str, str] = {}
    clean = _jsonable(results, non_finite)
    if non_finite:
        clean["non_finite"] = {
            "why": "JSON has no NaN or infinity: these values are written as null. NaN: not "
                   "measured (e.g. an optional peer that is not installed; see the row's "
                   "note) or undefined; inf: a prediction that diverged.",
            "values": non_finite}
    write_text(os.path.join(out, "results.json"), json.dumps(clean, indent=1, allow_nan=False))
    report.write_markdown(os.path.join(out, "report.md"), results, run.r2)
    say(f"wrote {os.path.join(out, 'report.md')} ({seconds['total']:.0f} s in all)")


#: The steps of :func:`reproduce`, in order (each reads what the earlier ones left in
#: the :class:`Run`).
STEPS: tuple[tuple[str, Callable[[Run], None]], ...] = (
    ("numba warm-up", step_warmup), ("data set", step_dataset), ("E1", step_e1),
    ("E2", step_e2), ("E3", step_e3), ("E4", step_e4), ("peers", step_peers),
    ("report", step_report))


def reproduce(out: str | os.PathLike[str], config: Mapping[str, Any], seed: int | None = None,
              quiet: bool = False) -> dict[str, Any]:
    """Run the whole pipeline per ``config`` (from :func:`load_config`) into folder ``out``:
    the :data:`STEPS` in order.

    Returns the results dictionary also written to ``out/results.json``.
    """
    run = start(out, config, seed=seed, quiet=quiet)
    load = run.results.setdefault("load_average", {})
    for name, step in STEPS:
        load[name] = [_load_average()]
        step(run)
        load[name].append(_load_average())
    return run.results


def _load_average() -> float | None:
    """The machine's 1-minute load average (None where the system has none, e.g.
    Windows): recorded before and after every step, so that the report can say how
    busy the cores were while it timed (``results["load_average"]``)."""
    try:
        return float(os.getloadavg()[0])
    except (AttributeError, OSError):
        return None


def model_file(name: str) -> str:
    """File name of a trained E1 network, e.g. "RLWPR (global recurrence)" →
    "rlwpr_global_recurrence.npz"."""
    slug = "".join(c if c.isalnum() else "_" for c in name.lower())
    return "_".join(t for t in slug.split("_") if t) + ".npz"


def _jsonable(x: Any, non_finite: dict[str, str] | None = None, where: str = "") -> Any:
    """Plain JSON data; NaN and ±inf become None, recorded in ``non_finite`` (path → value)."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v, non_finite, f"{where}.{k}" if where else str(k))
                for k, v in x.items()}
    if isinstance(x, np.ndarray):
        x = x.tolist()
    if isinstance(x, (list, tuple)):
        return [_jsonable(v, non_finite, f"{where}[{i}]") for i, v in enumerate(x)]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not np.isfinite(x):
        if non_finite is not None:
            non_finite[where] = repr(x)
        return None
    return x
