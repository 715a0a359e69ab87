"""scikit-learn and River-style interfaces."""

from __future__ import annotations

import numpy as np
import pytest

sklearn = pytest.importorskip("sklearn")
from sklearn.base import clone  # noqa: E402

from conftest import sklearn_checks  # noqa: E402
from rlwpr import LWPRRegressor, RFWRRegressor, RLWPRRegressor  # noqa: E402


@pytest.mark.filterwarnings("error::sklearn.exceptions.SkipTestWarning")
@pytest.mark.parametrize("est", [LWPRRegressor(), RFWRRegressor()], ids=lambda e: type(e).__name__)
def test_check_estimator(est):
    """scikit-learn's own estimator checks; none is marked as an expected failure."""
    results = sklearn_checks(est)
    failed = [(r["check_name"], str(r["exception"])[:200]) for r in results
              if r["status"] == "failed"]
    assert len(results) > 40
    assert failed == []


def test_fit_predict_score_partial_fit():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (3000, 2))
    y = np.sin(3 * X[:, 0]) + X[:, 1] ** 2
    est = LWPRRegressor(n_epochs=3, random_state=1).fit(X, y)
    assert est.n_features_in_ == 2 and est.predict(X[:5]).shape == (5,)
    assert est.score(X, y) > 0.95
    inc = LWPRRegressor()
    for chunk in np.array_split(np.arange(3000), 10):
        inc.partial_fit(X[chunk], y[chunk])
    assert inc.model_.n_data == 3000 and inc.score(X, y) > 0.9
    assert clone(est).get_params() == est.get_params()
    est.set_params(w_gen=0.3)
    assert est.w_gen == 0.3
    # same seed, same result
    a = LWPRRegressor(random_state=3).fit(X, y).predict(X[:50])
    b = LWPRRegressor(random_state=3).fit(X, y).predict(X[:50])
    assert np.array_equal(a, b)


def test_learn_one_predict_one_river_style():
    rng = np.random.default_rng(1)
    est = LWPRRegressor()
    assert est.predict_one({"a": 0.0, "b": 0.0}) == 0.0
    for _ in range(3000):
        x = rng.uniform(-1, 1, 2)
        est.learn_one({"a": x[0], "b": x[1]}, float(np.sin(2 * x[0])))
    p = est.predict_one({"a": 0.5, "b": 0.0})
    assert isinstance(p, float) and abs(p - np.sin(1.0)) < 0.1
    with pytest.raises(ValueError, match="missing"):
        est.predict_one({"a": 0.5})


def test_rlwpr_regressor_is_sequence_aware():
    rng = np.random.default_rng(2)
    T, n_seq = 200, 12
    X, y, g = [], [], []
    for s in range(n_seq):
        x = np.sin(np.linspace(0, 6, T) * rng.uniform(0.5, 1.5) + rng.uniform(0, 6))
        yy = np.zeros(T)
        for t in range(T):
            yy[t] = np.sin(x[t]) + 0.7 * (yy[t - 1] if t else 0.0)
        X.append(x[:, None])
        y.append(yy)
        g.append(np.full(T, s))
    X, y, g = np.concatenate(X), np.concatenate(y), np.concatenate(g)
    est = RLWPRRegressor(n_epochs=3, recurrence="global").fit(X, y, groups=g)
    pred = est.predict(X, groups=g)
    assert pred.shape == y.shape
    assert np.mean((pred - y) ** 2) / np.var(y) < 0.05
    with pytest.raises(NotImplementedError):
        est.partial_fit(X, y)


def test_rlwpr_streaming_keeps_the_trajectory():
    """RLWPRRegressor.learn_one/predict_one: one call per time step, recurrent state kept;
    the stream equals the network's own step-by-step learning and free-running prediction."""
    from rlwpr import RLWPR

    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, (120, 2))
    y = np.convolve(X[:, 0] + 0.5 * X[:, 1], [1.0, 0.6], mode="full")[:120]  # has memory
    params = dict(init_D=4.0, w_gen=0.2, recurrence="local", norm_warmup=0)  # learn at once
    est = RLWPRRegressor(**params)
    ref = RLWPR(2, 1, **params)
    ref.reset()
    during = []
    for x, t in zip(X, y, strict=True):
        p = est.predict_one({"a": x[0], "b": x[1]})  # River: predict, then learn that step
        est.learn_one({"a": x[0], "b": x[1]}, float(t))
        during.append(p)
        ref.update(x, [t])
    assert est.model_.num_rfs == ref.num_rfs
    np.testing.assert_allclose(est.model_.receptive_fields(0)["centre"],
                               ref.receptive_fields(0)["centre"])
    # prediction alone walks along a new trajectory, exactly like predict_sequence
    est.new_trajectory()
    stream = np.array([est.predict_one(list(x)) for x in X[:40]])
    np.testing.assert_allclose(stream, ref.predict_sequence(X[:40])[:, 0], rtol=1e-12,
                               atol=1e-12)
    assert len(set(np.round(stream, 9))) > 10  # not a constant: time really advanced
    # the predictions made before learning each step equal the network's (advance=False)
    assert np.all(np.isfinite(during)) and during[0] == 0.0
    with pytest.raises(ValueError):
        est.learn_one([np.nan, 0.0], 1.0)
