"""`reproduce()` as named steps; the experiments' sizes only in configs/paper.json."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest

import rlwpr
from rlwpr.experiments import reproduce as rp

EXPERIMENTS = Path(rlwpr.__file__).resolve().parent / "experiments"


def test_reproduce_runs_the_named_steps_in_order(monkeypatch, tmp_path):
    names = [n for n, _ in rp.STEPS]
    assert names == ["numba warm-up", "data set", "E1", "E2", "E3", "E4", "peers", "report"]
    seen = []

    def fake(name):
        def step(run):
            assert isinstance(run, rp.Run) and run.seed == 7 and run.cfg["seed"] == 7
            seen.append(name)
            run.results[name] = len(seen)
        return step

    monkeypatch.setattr(rp, "STEPS", tuple((n, fake(n)) for n in names))
    res = rp.reproduce(tmp_path / "out", rp.load_config(quick=True), seed=7, quiet=True)
    assert seen == names and (tmp_path / "out").is_dir()
    assert res["seed"] == 7 and res["mode"] == "quick" and res["report"] == len(names)
    # the load average before and after every step (the report's E2 states it)
    assert list(res["load_average"]) == names
    import os
    if hasattr(os, "getloadavg"):
        assert all(len(v) == 2 and all(x >= 0.0 for x in v)
                   for v in res["load_average"].values())
    # no step is longer than a screen: the pipeline reads as its steps
    for n, f in vars(rp).items():
        if n.startswith("step_"):
            assert len(inspect.getsource(f).splitlines()) < 70, n


def _numeric_get_defaults(path: Path) -> list[str]:
    """``x.get("key", <number>)`` calls: a size with a default in the code."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and node.func.attr == "get" and len(node.args) == 2 \
                and isinstance(node.args[1], ast.Constant) \
                and type(node.args[1].value) in (int, float):
            out.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    return out


@pytest.mark.parametrize("module", ["e1", "e4", "peers", "reproduce"])
def test_sizes_come_only_from_the_configuration(module):
    assert _numeric_get_defaults(EXPERIMENTS / f"{module}.py") == []


def test_quick_and_full_sizes_are_in_paper_json():
    from rlwpr.experiments import e3

    full, quick = rp.load_config(), rp.load_config(quick=True)
    # E3: both sizes are paper.json's (e3.settings, and quick.e3.settings over it)
    f = e3.E3Config(**full["e3"]["settings"])
    assert (f.repetitions, f.move_duration, f.hold) == (50, 3.0, 0.5)
    assert e3.full_config() == f
    q = e3.E3Config(**quick["e3"]["settings"])
    assert e3.quick_config() == q
    assert (q.repetitions, q.move_duration, q.hold, q.train_samples, q.train_epochs) == \
        (12, 2.0, 0.3, 3000, 8)
    # every size the peers and E4 read is there, in both modes
    for cfg in (full, quick):
        p = cfg["peers"]
        for k in ("n_features", "n_features_per_output", "n_features_iso", "n_subsample",
                  "min_noise"):
            assert k in p["ssgpr"], k
        assert {"rows", "fit_rows"} <= set(p["exact_gp"])
        assert {"n_samples", "seed"} <= set(p["other_toolbox"])
        assert {"n_samples", "n_test", "time_constant", "epochs", "example_joint", "params",
                "lwpr_params"} <= set(cfg["e4"])
    assert quick["peers"]["ssgpr"]["n_features"] < full["peers"]["ssgpr"]["n_features"]


def test_a_missing_size_is_an_error_not_a_silent_default():
    from rlwpr.experiments import peers

    cfg = dict(rp.load_config(quick=True)["peers"])
    del cfg["other_toolbox"]
    with pytest.raises(KeyError, match="other_toolbox"):
        peers.run_peers(_NoData(), cfg)


class _NoData:
    """A data set stand-in: run_peers reads the configuration before any data."""

    class _Part:
        def inputs(self):
            return np.ones((3, 18))

        def targets(self):
            return np.ones((3, 6))

    train = test = _Part()


def test_the_quick_section_overrides_a_variant_files_e3_settings(tmp_path):
    import json

    f = tmp_path / "v.json"
    f.write_text(json.dumps({"e3": {"settings": {"repetitions": 2}},
                             "quick": {"e3": {"settings": {"hold": 0.1}}}}))
    q = rp.load_config(f, quick=True)["e3"]["settings"]
    # paper.json's quick size wins over the variant's full-run one; the variant's own
    # quick section applies over paper.json's quick section
    assert q["repetitions"] == 12 and q["hold"] == 0.1 and q["move_duration"] == 2.0
    full = rp.load_config(f)["e3"]["settings"]
    assert full["repetitions"] == 2 and full["move_duration"] == 3.0
    assert rp.load_config(quick=True)["e3"]["settings"]["repetitions"] == 12  # not changed


def test_report_states_the_load_while_e2_timed():
    from rlwpr.experiments.report import _e2_load

    res = {"machine": {"cpus": 2}, "load_average": {"E2": [1.25, 3.5]}}
    said = " ".join(_e2_load(res))
    assert "1.25 when E2 started and 3.50 when it ended (2 CPUs" in said
    assert _e2_load({"machine": {"cpus": 2}}) == []  # a results file written before it
    assert _e2_load({"machine": {"cpus": 2}, "load_average": {"E2": [None, None]}}) == []
