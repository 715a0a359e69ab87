"""Rough edges a new user hit: parameter checks, strict JSON, progress bars, numba warm-up."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from rlwpr import LWPR, RLWPR


@pytest.mark.parametrize("cls", [LWPR, RLWPR])
def test_fit_rejects_boolean_epochs(cls):
    m = cls(1, 1)
    X, Y = np.linspace(-1, 1, 20)[:, None], np.linspace(-1, 1, 20)[:, None]
    data = (X, Y) if cls is LWPR else ([(X, Y)],)
    for bad in (True, False, 0, 1.5):
        with pytest.raises(ValueError, match="epochs"):
            m.fit(*data, epochs=bad)
    assert m.num_rfs == [0]  # left as it was


def test_gain_max_must_be_below_one():
    for bad in (1.0, 5.0, 0.0, -1.0):
        with pytest.raises(ValueError, match="gain_max"):
            RLWPR(2, 1, gain_max=bad)
    assert RLWPR(2, 1, gain_max=0.99).params["gain_max"] == 0.99
    assert RLWPR(2, 1, gain_max=None).params["gain_max"] is None


def test_results_json_has_no_nan_and_says_why():
    from rlwpr.experiments.reproduce import _jsonable

    seen: dict[str, str] = {}
    clean = _jsonable({"e2": {"rows": [{"predict_us": float("nan"), "note": "not measured"}]},
                       "curve": np.array([1.0, np.inf]), "n": np.int64(3)}, seen)
    text = json.dumps(clean, allow_nan=False)  # would raise on NaN

    def refuse(c):
        raise AssertionError(c)

    back = json.loads(text, parse_constant=refuse)
    assert back["e2"]["rows"][0]["predict_us"] is None and back["curve"] == [1.0, None]
    assert back["n"] == 3
    assert seen == {"e2.rows[0].predict_us": "nan", "curve[1]": "inf"}


def test_progress_never_passes_its_total(monkeypatch):
    from rlwpr import _progress

    buf = io.StringIO()
    monkeypatch.setattr(_progress.sys, "stderr", buf)
    with _progress.Progress(100, "x", min_interval=0.0) as bar:
        bar.update(60)
        bar.update(47)  # e.g. RLWPR's last whole movement overshoots
    text = buf.getvalue()
    assert "100/100" in text and "107" not in text and "nan" not in text
    buf.truncate(0)
    with _progress.Progress(5, "y", min_interval=0.0) as bar:
        pass
    assert "eta      ?" in buf.getvalue()


def test_lwpr_training_reports_progress_often():
    from rlwpr.experiments import e1

    rng = np.random.default_rng(0)
    X, Y = rng.uniform(-1, 1, (5000, 2)), rng.uniform(-1, 1, (5000, 1))
    calls: list[int] = []
    ev = {"train": (X[:10], Y[:10], np.zeros(10)), "test": (X[:10], Y[:10], np.zeros(10))}
    e1.train_with_curve(LWPR(2, 1), X, Y, np.zeros(5000), 4000, 4000, ev, progress=calls.append)
    assert sum(calls) == 4000 and max(calls) <= e1._CHUNK and len(calls) >= 4


def test_warm_up_compiles_before_timing():
    from rlwpr.experiments.warmup import warm_up

    first = warm_up()
    second = warm_up()
    assert math.isfinite(first) and 0 <= second < 5.0  # everything is compiled now
