"""Every command on an imported 7-joint log: train (lwpr, rfwr, rlwpr, ssgpr), evaluate
(the same --json shape as on the PUMA sets), rules, bench, and a sweep's rows."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("scipy")

from rlwpr import load
from rlwpr.cli import main
from rlwpr.data import load_dataset
from rlwpr.data.synthetic import synthetic_log, write_csv


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("imported")
    log = synthetic_log(3.0, 250.0, seed=5, n_trajectories=3, stale=0.02, jitter=0.2)
    write_csv(d / "arm.csv", log)
    assert main(["import", str(d / "arm.csv"), "--out", str(d / "arm.npz"), "--test", "0.3",
                 "--quiet"]) == 0
    return d


@pytest.mark.parametrize("learner", ["lwpr", "rfwr", "rlwpr", "ssgpr"])
def test_train_and_evaluate_every_learner(data, learner, capsys):
    ds = load_dataset(data / "arm.npz")
    assert ds.n_joints == 7 and ds.generation["split"]["test_trajectories"] == [2]
    out = data / f"{learner}.npz"
    inputs = "q,qd" if learner == "rlwpr" else "q,qd,qdd"
    assert main(["train", str(data / "arm.npz"), "--model", learner, "--inputs", inputs,
                 "--presentations", "1500", "--out", str(out), "--quiet"]) == 0
    model = load(out)
    n_raw = getattr(model, "n_in_raw", model.n_in)  # RLWPR: before its input history
    assert (n_raw, model.n_out) == (7 * len(inputs.split(",")), 7)
    capsys.readouterr()
    assert main(["evaluate", str(out), str(data / "arm.npz"), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res) == {"train", "test"}
    for split, n in (("train", len(ds.train)), ("test", len(ds.test))):
        assert set(res[split]) == {"nmse", "nmse_per_joint", "samples"}
        assert res[split]["samples"] == n and len(res[split]["nmse_per_joint"]) == 7
        assert np.isfinite(res[split]["nmse"])
    # the model learned something: its training nMSE is well below a constant's (1)
    assert res["train"]["nmse"] < 0.5, res


def test_default_inputs_of_an_imported_set(data, capsys):
    out = data / "default.npz"
    assert main(["train", str(data / "arm.npz"), "--model", "lwpr", "--presentations", "500",
                 "--out", str(out)]) == 0
    assert "LWPR on q,qd,qdd (21 inputs)" in capsys.readouterr().out
    assert main(["train", str(data / "arm.npz"), "--model", "lwpr", "--inputs", "q_d",
                 "--out", str(out)]) == 2
    assert "unknown joint-space field 'q_d'" in capsys.readouterr().err


def test_rules_and_bench_on_seven_joints(data, capsys):
    model = data / "lwpr7.npz"
    assert main(["train", str(data / "arm.npz"), "--model", "lwpr", "--presentations", "800",
                 "--out", str(model), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["rules", str(model), "--top", "1", "--output", "6"]) == 0
    out = capsys.readouterr().out
    assert "output 6 (tau7)" in out and "qdd7 is near" in out
    from rlwpr import SSGPR

    gp = data / "gp_for_rules.npz"
    SSGPR(21, 7, n_features=10).save(gp)
    assert main(["rules", str(gp)]) == 2  # no rules: one clear line
    assert "has no fuzzy rules" in capsys.readouterr().err
    assert main(["bench", "--data", str(data / "arm.npz"), "--lwpr", str(model),
                 "--presentations", "300", "--samples", "50", "--rounds", "1", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    names = [r["name"] for r in rows]
    assert "LWPR, 21 inputs (full scan)" in names and not any("RNE" in n for n in names)


def test_sweep_rows_on_an_imported_set(data):
    from rlwpr.sweep import build_tasks, parse_grid, train_row

    ds = load_dataset(data / "arm.npz")
    grid = parse_grid({"learner": "lwpr", "params": {"init_D": [0.5, 1.0]}, "seeds": [0],
                       "presentations": 400, "eval_train_samples": 200,
                       "eval_test_samples": 200})
    tasks = build_tasks(grid, ds)
    assert len(tasks) == 2 and {t.inputs for t in tasks} == {"q,qd,qdd"}
    row = train_row(ds, tasks[0])
    assert len(row["test_nmse_per_joint"]) == 7 and np.isfinite(row["test_nmse_full"])


def test_evaluate_a_model_of_another_arm_says_so(data, tmp_path, capsys):
    """An 18-input LWPR (the PUMA's q, q̇, q̈) on this 7-joint set: one line that names the
    data set's joints and fields, exit 2, nothing on stdout."""
    from rlwpr import LWPR

    model = LWPR(18, 7)
    model.save(tmp_path / "puma_like.npz")
    capsys.readouterr()
    assert main(["evaluate", str(tmp_path / "puma_like.npz"), str(data / "arm.npz")]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    err = cap.err.strip()
    assert len(err.splitlines()) == 1, err
    assert "18 inputs" in err and "7-joint" in err and "q,qd,qdd" in err and "--inputs" in err
