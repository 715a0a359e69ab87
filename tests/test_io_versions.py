"""Files of an earlier format version still load (or are refused with a clear message)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rlwpr
from rlwpr import io

V1 = Path(__file__).parent / "data" / "format-v1"


def _inputs() -> np.ndarray:
    return np.random.default_rng(0).uniform(-1, 1, (400, 2))


@pytest.mark.parametrize("name", ["lwpr", "rfwr"])
def test_format_1_lwpr_and_rfwr_load_with_their_predictions(name, tmp_path):
    m = rlwpr.load(V1 / f"{name}.npz")
    X = _inputs()
    want = np.load(V1 / "predictions.npz")[name]
    assert np.array_equal(m.predict(X[:50]), want)  # the 0.1.0 predictions, exactly
    assert m.params["template_projections"] is False  # 0.1.0's behaviour kept
    # it learns on, and saves in the current format
    m.fit(X, np.c_[X[:, 0], X[:, 1] ** 2], epochs=1)
    m.save(tmp_path / "again.npz")
    again = rlwpr.load(tmp_path / "again.npz")
    assert np.array_equal(again.predict(X[:50]), m.predict(X[:50]))
    assert io.FORMAT_VERSION == 2


def test_format_1_rlwpr_is_refused_with_the_reason():
    with pytest.raises(ValueError, match=r"former rule.*retrain"):
        rlwpr.load(V1 / "rlwpr.npz")


def test_format_1_with_a_wrong_layout_is_refused(tmp_path):
    z = dict(np.load(V1 / "lwpr.npz"))
    z["lay"] = z["lay"].copy()
    z["lay"][4] += 1  # the F-row stride
    np.savez(tmp_path / "bad.npz", **z)
    with pytest.raises(ValueError, match="layout"):
        rlwpr.load(tmp_path / "bad.npz")
