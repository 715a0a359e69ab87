"""`rlwpr reproduce`: the quick pipeline end to end, its determinism and the config checks."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("matplotlib")

from rlwpr.control.controller import TorqueLimitError
from rlwpr.experiments import e1
from rlwpr.experiments.reproduce import (
    CONFIG_VERSION,
    ConfigError,
    default_config,
    load_config,
)


def _parser():
    import argparse

    from rlwpr.commands import reproduce

    p = argparse.ArgumentParser(prog="rlwpr")
    reproduce.register(p.add_subparsers(dest="command"))
    return p


def _numbers(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _numbers(v)
    elif isinstance(x, list):
        for v in x:
            yield from _numbers(v)
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        yield float(x)


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    # The whole --quick pipeline, with E1 at 6,000 presentations instead of 30,000
    # (tests/data/quick_pipeline.json, deep-merged as --config does): E1's input-history
    # RLWPR made the quick run ~3x longer, and the suite must stay under 10 min on 2 cores.
    out = tmp_path_factory.mktemp("report")
    cfg = os.path.join(os.path.dirname(__file__), "data", "quick_pipeline.json")
    args = _parser().parse_args(["reproduce", "--quick", "--out", str(out), "--quiet",
                                 "--config", cfg])
    assert args.func(args) == 0
    return out


def test_quick_report_files(quick_report):
    out = quick_report
    for f in ("report.md", "results.json", "lwpr.npz", "rlwpr.npz", "dataset.npz",
              "fig3_e1_learning_curves.png", "fig4_5_e3_adaptation.png",
              "arm_reaching_tracking.png", "e1_torque_prediction.png"):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    with open(out / "fig3_e1_learning_curves.png", "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    md = (out / "report.md").read_text()
    for heading in ("## E1", "## E2", "## E3", "0.024", "0.016", "0.0461", "ratio", "## E4",
                    "series-parallel", "persistence", "## Peers",
                    "SSGPR_FEL (q, q̇, q̈; not the paper's)", "— (not in the paper)",
                    "SEMIPARAMETRIC_FEL (q, q̇, q̈; not the paper's)",
                    "repetitions from the 2nd"):
        assert heading in md
    # the E1 verdict names what RLWPR's local models see, from the results
    res = json.loads((out / "results.json").read_text())
    fin = res["e1"]["final"]
    nh = len(fin["RLWPR"]["input_history"])
    assert f"RLWPR on {fin['RLWPR']['n_in']} inputs" in md
    assert (f"{nh} one-step input differences" in md) == (nh > 0)
    assert (out / "e4_actuator_lag.png").stat().st_size > 0


def test_rules_from_the_reports_rlwpr(quick_report):
    """Rules from the report's RLWPR work and reproduce it along a test movement."""
    from rlwpr import load
    from rlwpr.datasets import load_dataset
    from rlwpr.fuzzy import tsk_predict_sequence

    m = load(os.path.join(quick_report, "rlwpr.npz"))
    te = load_dataset(os.path.join(quick_report, "dataset.npz")).test
    X = te.inputs("q_d,qd_d")[te.movement == te.movement[0]]
    Y = m.predict_sequence(X)
    for j in range(m.n_out):
        rb = m.rules(j)
        assert np.isfinite(rb.sigma).all()
        y = tsk_predict_sequence(rb, m.with_input_history(X))  # rules see Δq̇ too
        assert np.max(np.abs(y - Y[:, j])) <= 1e-9 * max(1.0, np.abs(Y[:, j]).max())


def test_quick_results_json(quick_report):
    def strict(c):  # NaN / Infinity are not JSON (JavaScript's parser rejects them)
        raise AssertionError(f"results.json contains {c}")

    res = json.loads((quick_report / "results.json").read_text(), parse_constant=strict)
    assert res["seconds"]["numba_warmup"] >= 0  # compilation timed apart from training
    assert {"e1", "e2", "e3", "dataset", "config", "seconds", "figures", "models",
            "seed", "mode"} <= set(res)
    assert res["mode"] == "quick" and res["config"]["config_version"] == CONFIG_VERSION
    for name in ("LWPR", "RLWPR"):
        f = res["e1"]["final"][name]
        assert math.isfinite(f["train_nmse"]) and math.isfinite(f["test_nmse"])
        assert f["test_nmse"] > 0 and min(f["rfs_per_output"]) > 0
        c = res["e1"]["curves"][name]
        assert len(c["presentations"]) >= 2 and c["presentations"] == sorted(c["presentations"])
        assert c["presentations"][-1] >= res["config"]["e1"]["presentations"]
    assert res["e1"]["final"]["LWPR"]["n_in"] == 18 and res["e1"]["final"]["RLWPR"]["n_in"] == 12
    names = [r["name"] for r in res["e2"]["rows"]]
    assert any(n.startswith("RLWPR-NV") for n in names) and any(n.startswith("RNE") for n in names)
    for r in res["e2"]["rows"]:
        if not r["note"].startswith("not measured"):
            assert r["predict_us"] > 0
    for run in ("RNE", "RLWPR_OFF", "RLWPR_FEL", "SSGPR_FEL",
                "SEMIPARAMETRIC_FEL"):  # the last two: e3.extra_runs
        v = res["e3"]["nmse"][run]
        assert len(v) == res["e3"]["config"]["repetitions"] and all(math.isfinite(x) for x in v)
    rows = {r["key"]: r for r in res["peers"]["rows"]}
    assert set(res["config"]["peers"]["rows"]) <= set(rows)
    assert rows["lwpr"]["us_predict_ratio"] == 1.0
    for r in rows.values():
        if "skipped" not in r:
            assert 0 < r["test_nmse"] < 10 and r["us_predict"] > 0
    nums = [x for x in _numbers({k: res[k] for k in ("e1", "e3", "dataset")})]
    assert nums and all(math.isfinite(x) for x in nums)
    from rlwpr import load

    m = load(os.path.join(quick_report, "rlwpr.npz"))
    assert m.num_rfs == res["e1"]["final"]["RLWPR"]["rfs_per_output"]


def test_e1_and_e3_are_deterministic():
    """Same seed, same numbers (a cheap E1 and a two-repetition E3 on its network)."""
    from rlwpr.datasets import make_dataset
    from rlwpr.experiments import e3

    ds = make_dataset(3000, seed=3, n_test=600)
    cfg = load_config(quick=True)["e1"] | {"presentations": 3000, "eval_every": 1500}
    a = e1.run_e1(ds, cfg, seed=5)
    b = e1.run_e1(ds, cfg, seed=5)
    for name in ("LWPR", "RLWPR"):
        assert a.curves[name].test_nmse == b.curves[name].test_nmse
        assert a.curves[name].train_nmse == b.curves[name].train_nmse
        assert a.final[name]["rfs_per_output"] == b.final[name]["rfs_per_output"]
    c = e1.run_e1(ds, cfg, seed=6)
    assert c.curves["LWPR"].test_nmse != a.curves["LWPR"].test_nmse  # the seed matters
    e3cfg = e3.quick_config(repetitions=2, hold=0.1)

    def outcome(net):
        # a network from 3,000 presentations may drive FEL past the torque limit (its
        # LWPR part extrapolates, with or without the recurrence): then the same failure
        try:
            return e3.run_e3(e3cfg, network=net, runs=("RLWPR_FEL",)).nmse["RLWPR_FEL"].tolist()
        except TorqueLimitError as exc:
            return str(exc)

    assert outcome(a.models["RLWPR"]) == outcome(b.models["RLWPR"])


def test_nmse_and_movement_selection():
    Y = np.random.default_rng(0).normal(size=(200, 3))
    assert e1.nmse(Y, Y)[0] == 0.0
    assert e1.nmse(np.zeros_like(Y) + Y.mean(0), Y)[0] == pytest.approx(1.0)
    mv = np.repeat(np.arange(10), 20)
    m = e1.select_movements(mv, 50, seed=0)
    assert m.sum() == 60  # whole movements only: 3 of 20 rows
    assert np.array_equal(m, e1.select_movements(mv, 50, seed=0))


def test_config_default_and_quick():
    full, quick = load_config(), load_config(quick=True)
    assert full["config_version"] == CONFIG_VERSION and "quick" not in full
    assert full["e1"]["presentations"] == 120_000
    assert quick["e1"]["presentations"] < full["e1"]["presentations"]
    assert quick["dataset"]["n_samples"] < full["dataset"]["n_samples"]
    assert "quick" in default_config()


def test_config_variant_and_errors(tmp_path):
    good = tmp_path / "v.json"
    good.write_text(json.dumps({"config_version": 1, "e1": {"rlwpr": {"params": {
        "init_D": 0.3, "recurrence": "global"}}}}))
    cfg = load_config(good)
    assert cfg["e3"]["extra_runs"] == ["SSGPR_FEL", "SEMIPARAMETRIC_FEL"]
    # a variant's E3 settings are merged key by key over paper.json's sizes
    e3v = tmp_path / "e3v.json"
    e3v.write_text(json.dumps({"e3": {"settings": {"repetitions": 7}}}))
    s3 = load_config(e3v)["e3"]["settings"]
    assert s3["repetitions"] == 7 and s3["move_duration"] == 3.0
    assert load_config(e3v, quick=True)["e3"]["settings"]["repetitions"] == 12
    base = load_config()["e1"]["rlwpr"]["params"]
    assert cfg["e1"]["rlwpr"]["params"] == {**base, "init_D": 0.3, "recurrence": "global"}
    assert cfg["e1"]["lwpr"] == load_config()["e1"]["lwpr"]  # untouched sections kept
    cases = {
        "typo.json": ({"e1": {"presentation": 5}}, "e1.presentation"),
        "param.json": ({"e1": {"lwpr": {"params": {"init_d": 1}}}}, "init_d"),
        "e3.json": ({"e3": {"settings": {"repetition": 3}}}, "repetition"),
        "runs.json": ({"e3": {"extra_runs": ["SSGPR_FEL", "GP_FEL"]}}, "extra_runs"),
        "runs2.json": ({"e3": {"extra_runs": "SSGPR_FEL"}}, "extra_runs"),
        "version.json": ({"config_version": 99}, "config_version"),
    }
    for fname, (content, word) in cases.items():
        p = tmp_path / fname
        p.write_text(json.dumps(content))
        with pytest.raises(ConfigError, match=word):
            load_config(p)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(bad)
    args = _parser().parse_args(["reproduce", "--config", str(tmp_path / "typo.json"),
                                 "--out", str(tmp_path / "never")])
    assert args.func(args) == 2
    assert not (tmp_path / "never").exists()


def test_e3_failure_is_reported_not_a_crash(tmp_path, monkeypatch):
    """When FEL breaks the torque limits with E1's network and with E3's own, the run
    goes on: only the nominal RNE row is reported, and the report says why."""
    from rlwpr.experiments import e3

    real = e3.run_e3

    def failing(cfg, network=None, runs=e3.RUNS, **kw):
        if tuple(runs) != ("RNE",):
            raise TorqueLimitError("torque limit exceeded at t=0.010 s on joint 1 (test)")
        return real(cfg, network=network, runs=runs, **kw)

    monkeypatch.setattr(e3, "run_e3", failing)
    small = tmp_path / "small.json"
    small.write_text(json.dumps({"quick": {  # everything small: only E3's report is tested
        "dataset": {"n_samples": 4000, "n_test": 600},
        "e1": {"presentations": 3000, "eval_every": 3000, "eval_train_samples": 300,
               "eval_test_samples": 300},
        "e2": {"rounds": 1, "eval_samples": 50},
        "e3": {"settings": {"repetitions": 2, "train_samples": 600, "train_epochs": 1}},
        "e4": {"n_samples": 1500, "n_test": 500},
        "peers": {"rows": ["ridge"], "other_toolbox": {"n_samples": 200}}}}))
    out = tmp_path / "rep"
    args = _parser().parse_args(["reproduce", "--quick", "--out", str(out), "--quiet",
                                 "--config", str(small)])
    assert args.func(args) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["e3"]["network"] == "none"
    assert "torque limit" in res["e3_failed"] and "torque limit" in res["e3_fallback"]
    assert set(res["e3"]["nmse"]) == {"RNE"}
    md = (out / "report.md").read_text()
    assert "No network run could be completed" in md and "miss of this version" in md


def test_e3_fallbacks_keep_the_runs_that_need_no_network():
    """The fallback chain of E3 (E1's network → E3's own → the runs without an RLWPR
    network → RNE alone), with a stand-in for run_e3 that fails on chosen run sets."""
    from rlwpr.experiments.reproduce import run_e3_with_fallbacks

    def fake(fail):
        calls = []

        def run_e3(cfg, network=None, runs=(), progress=None):
            calls.append((network, tuple(runs)))
            if fail(network, tuple(runs)):
                raise RuntimeError(f"failed {runs}")
            return tuple(runs)
        return run_e3, calls

    runs = ("RNE", "RLWPR_OFF", "RLWPR_FEL", "SSGPR_FEL")
    no_net = ("RNE", "SSGPR_FEL")
    said: list[str] = []
    # every RLWPR run fails: SSGPR_FEL is kept beside RNE
    f, calls = fake(lambda net, r: any(x.startswith("RLWPR") for x in r))
    res: dict = {}
    r, used = run_e3_with_fallbacks(f, None, "E1net", runs, no_net, res, said.append, print)
    assert r == ("RNE", "SSGPR_FEL") and used == "none"
    assert [c[0] for c in calls] == ["E1net", None, None]
    assert set(res) == {"e3_fallback", "e3_failed"}
    # the network-free runs fail too: RNE alone, and the report knows why
    f, calls = fake(lambda net, r: r != ("RNE",))
    res = {}
    r, used = run_e3_with_fallbacks(f, None, "E1net", runs, no_net, res, said.append, print)
    assert r == ("RNE",) and used == "none" and set(res) == {"e3_fallback", "e3_failed",
                                                              "e3_dropped"}
    # E1's network works: nothing else is tried
    f, calls = fake(lambda net, r: False)
    res = {}
    r, used = run_e3_with_fallbacks(f, None, "E1net", runs, no_net, res, said.append, print)
    assert r == runs and used == "E1" and calls == [("E1net", runs)] and res == {}
    # E3's own network rescues it
    f, calls = fake(lambda net, r: net == "E1net")
    res = {}
    r, used = run_e3_with_fallbacks(f, None, "E1net", runs, no_net, res, said.append, print)
    assert r == runs and used == "E3 trainer" and set(res) == {"e3_fallback"}
