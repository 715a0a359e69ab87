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


@pytest.mark.parametrize("script, argv, said", [
    ("rlwpr_protocols", ["--burn-in", "-1"], "--burn-in must be a non-negative integer, got -1"),
    ("rlwpr_protocols", ["--burn-in", "x"], "argument --burn-in: invalid int value: 'x'"),
    ("rlwpr_protocols", ["--param", "gain_max"], "--param takes NAME=VALUE, got 'gain_max'"),
    ("rlwpr_protocols", ["--param", "gain_max=[0.5"], "--param gain_max: VALUE must be JSON"),
    ("rlwpr_protocols", ["--margins", "0.1,x"],
     "--margins takes numbers separated by commas, got '0.1,x'"),
    ("rlwpr_protocols", ["--margins", "-0.1"], "--margins must be positive finite numbers"),
    ("rlwpr_guard", ["--epochs", "0"], "--epochs must be a positive integer, got 0"),
    ("rlwpr_guard", ["--protocols", "time,fold"],
     "--protocols: unknown 'fold' (known: time, split, folds)"),
    ("fit_threads", ["--rounds", "0"], "--rounds must be a positive integer, got 0"),
    ("fit_threads", ["--rows", "100"], "--rows must be at least 4000"),
])
def test_benchmarks_refuse_bad_arguments(script, argv, said, capsys):
    mod = _module(script)
    with pytest.raises(SystemExit) as e:
        mod.main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert said in err and "Traceback" not in err
