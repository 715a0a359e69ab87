"""Benchmark scripts refuse bad arguments with one usage line (exit 2), before any work."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _module(name: str):
    sys.path.insert(0, str(BENCH))
    try:
        spec = importlib.util.spec_from_file_location(f"_bench_{name}", BENCH / f"{name}.py")
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod
    finally:
        sys.path.remove(str(BENCH))


@pytest.mark.parametrize("argv, said", [
    (["--burn-in", "-1"], "--burn-in must be a non-negative integer, got -1"),
    (["--burn-in", "x"], "argument --burn-in: invalid int value: 'x'"),
    (["--param", "gain_max"], "--param takes NAME=VALUE, got 'gain_max'"),
    (["--param", "gain_max=[0.5"], "--param gain_max: VALUE must be JSON"),
])
def test_rlwpr_protocols_refuses_bad_arguments(argv, said, capsys):
    mod = _module("rlwpr_protocols")
    with pytest.raises(SystemExit) as e:
        mod.main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert said in err and "Traceback" not in err


@pytest.mark.parametrize("argv, said", [
    (["--epochs", "0"], "--epochs must be a positive integer, got 0"),
    (["--protocols", "time,fold"], "--protocols: unknown 'fold' (known: time, split, folds)"),
])
def test_rlwpr_guard_refuses_bad_arguments(argv, said, capsys):
    mod = _module("rlwpr_guard")
    with pytest.raises(SystemExit) as e:
        mod.main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert said in err and "Traceback" not in err
