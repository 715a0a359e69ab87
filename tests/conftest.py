"""Shared fixtures and helpers for the test suite."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest


def pytest_collection_modifyitems(config, items):
    """Tests marked `slow` run only with RLWPR_SLOW=1 (they exist and must pass when run)."""
    if os.environ.get("RLWPR_SLOW") == "1":
        return
    skip = pytest.mark.skip(reason="slow: set RLWPR_SLOW=1 to run")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def needs_sigint() -> None:
    """Skip a test that Ctrl-C's a child process when this process ignores SIGINT: a job
    a non-interactive shell started with ``&`` does, and its children inherit it, so the
    child would never see the signal (the test would time out or see exit 0)."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        pytest.skip("SIGINT is ignored here (a shell's background job), and so in a child: "
                    "run the suite in the foreground")


#: scikit-learn checks that skip themselves for a reason outside this library (an optional
#: package or an environment variable of the array-API tests), matched in their reason.
_SKLEARN_SKIPS_OK = ("SCIPY_ARRAY_API is not set", "pandas is not installed")


def sklearn_checks(est) -> list[dict]:
    """scikit-learn's ``check_estimator(est, on_fail=None)`` results, with the checks it
    skips (each a SkipTestWarning at the end of the run) asserted to be only the known,
    environment-caused ones and their warnings kept out of the run's summary."""
    import warnings

    from sklearn.exceptions import SkipTestWarning
    from sklearn.utils.estimator_checks import check_estimator

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SkipTestWarning)
        results = check_estimator(est, on_fail=None)
    odd = [(r["check_name"], str(r["exception"])[:200]) for r in results
           if r["status"] == "skipped" and not any(k in str(r["exception"])
                                                   for k in _SKLEARN_SKIPS_OK)]
    assert odd == [], f"checks skipped for another reason: {odd}"
    return results


def cross(X: np.ndarray) -> np.ndarray:
    """The 2-D cross function of the LWPR demo."""
    return np.maximum.reduce([
        np.exp(-10.0 * X[:, 0] ** 2),
        np.exp(-50.0 * X[:, 1] ** 2),
        1.25 * np.exp(-5.0 * (X[:, 0] ** 2 + X[:, 1] ** 2)),
    ])


def state_snapshot(model) -> dict[str, np.ndarray]:
    """Every state array of a model (full capacity, not trimmed), copied."""
    return {k: v.copy() for k, v in vars(model).items() if isinstance(v, np.ndarray)
            and k not in ("_ws", "_out", "_conf")}


def assert_same_state(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].shape == b[k].shape, k
        assert np.array_equal(a[k], b[k]), f"state array {k} changed"
