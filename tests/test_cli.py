"""The train, evaluate, bench and reproduce subcommands: help, round trip, errors."""

from __future__ import annotations

import argparse
import importlib
import json

import numpy as np
import pytest

MINE = ("train", "evaluate", "bench", "reproduce")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rlwpr")
    sub = p.add_subparsers(dest="command")
    for name in MINE:
        importlib.import_module(f"rlwpr.commands.{name}").register(sub)
    return p


def _run(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    return int(args.func(args))


@pytest.mark.parametrize("name", MINE)
def test_help(name, capsys):
    with pytest.raises(SystemExit) as exc:
        _parser().parse_args([name, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert f"rlwpr {name}" in out and "--" in out and len(out) > 300


@pytest.fixture(scope="module")
def data_file(tmp_path_factory):
    pytest.importorskip("pinocchio")
    from rlwpr.datasets import make_dataset, save_dataset

    path = tmp_path_factory.mktemp("cli") / "puma.npz"
    save_dataset(path, make_dataset(3000, seed=0, n_test=500))
    return path


def test_train_evaluate_bench(data_file, tmp_path, capsys):
    from rlwpr import load

    rl, lw = tmp_path / "rl.npz", tmp_path / "lw.npz"
    assert _run(["train", str(data_file), "--model", "rlwpr", "--out", str(rl),
                 "--presentations", "2500", "--param", "recurrence=\"global\"",
                 "--quiet"]) == 0
    assert _run(["train", str(data_file), "--model", "lwpr", "--out", str(lw),
                 "--presentations", "2500"]) == 0
    out = capsys.readouterr().out
    assert "LWPR on q_d,qd_d,qdd_d (18 inputs): 2500 presentations" in out
    m = load(rl)
    # E1's RLWPR: (q, q̇) and the differences of q̇ (e1.rlwpr.input_history)
    assert m.n_in_raw == 12 and m.input_history == tuple(range(6, 12)) and m.n_in == 18
    assert m.params["recurrence"] == "global"
    assert load(lw).n_in == 18
    assert _run(["evaluate", str(lw), str(data_file), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res) == {"train", "test"} and res["test"]["samples"] == 500
    assert 0 < res["train"]["nmse"] < res["test"]["nmse"] < 10
    assert len(res["test"]["nmse_per_joint"]) == 6
    assert _run(["evaluate", str(rl), str(data_file), "--split", "test"]) == 0
    assert "test  nMSE" in capsys.readouterr().out
    assert _run(["bench", "--rlwpr", str(rl), "--lwpr", str(lw), "--data", str(data_file),
                 "--samples", "100", "--rounds", "1", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    names = [r["name"] for r in rows]
    assert "RLWPR (full scan)" in names and "RLWPR-NV (neighbour search)" in names
    assert all(np.isfinite(r["predict_us"]) and r["predict_us"] > 0 for r in rows
               if not r["note"].startswith("not measured"))


def test_errors(data_file, tmp_path, capsys):
    assert _run(["train", str(data_file), "--out", str(tmp_path / "x.npz"),
                 "--param", "no_such=1"]) == 2
    assert "no_such" in capsys.readouterr().err
    assert _run(["train", str(tmp_path / "missing.npz"), "--out", str(tmp_path / "x.npz")]) == 2
    assert not (tmp_path / "x.npz").exists()
    assert _run(["evaluate", str(tmp_path / "missing.npz"), str(data_file)]) == 2
    assert "rlwpr evaluate: error" in capsys.readouterr().err


def test_missing_optional_dependency_is_one_clear_message(monkeypatch, capsys):
    """A subcommand whose third-party dependency is missing exits 2 with the extra to install."""
    import rlwpr.cli
    import rlwpr.commands.demo as demo

    def needs_something(args):
        raise ModuleNotFoundError("No module named 'pinocchio'", name="pinocchio")

    monkeypatch.setattr(demo, "run", needs_something)
    assert rlwpr.cli.main(["demo"]) == 2
    err = capsys.readouterr().err
    assert "rlwpr demo needs 'pinocchio'" in err and "rlwpr[all]" in err

    def our_bug(args):
        raise ModuleNotFoundError("No module named 'rlwpr.nothing'", name="rlwpr.nothing")

    monkeypatch.setattr(demo, "run", our_bug)
    with pytest.raises(ModuleNotFoundError):  # a missing module of ours is a bug, not an extra
        rlwpr.cli.main(["demo"])
