"""LWPR(linear=True): a global RLS linear part, RFs on the residual."""

from __future__ import annotations

import numpy as np
import pytest

import rlwpr
from conftest import assert_same_state, state_snapshot
from rlwpr import LWPR, RFWR


def _linear_data(n=2000, d=4, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, d)) * [1.0, 5.0, 0.2, 2.0][:d]
    a = np.array([[1.5, -0.3, 4.0, 0.7], [-2.0, 0.1, 1.0, 0.0]]).T[:d]
    Y = X @ a + np.array([0.5, -1.0])
    return X, Y


@pytest.mark.parametrize("cls", [LWPR, RFWR])
def test_exact_on_a_linear_function(cls):
    X, Y = _linear_data()
    m = cls(4, 2, linear=True, init_D=2.0)
    m.fit(X, Y, epochs=1)
    Xt, Yt = _linear_data(200, seed=1)
    # the RLS part is the least-squares fit: exact on a linear function, and the RFs
    # learn a zero residual
    assert np.abs(m.predict(Xt) - Yt).max() < 1e-6 * np.abs(Yt).max()
    slope, icpt = m.linear_part(0)
    assert np.allclose(slope, [1.5, -0.3, 4.0, 0.7], atol=1e-6) and abs(icpt - 0.5) < 1e-6
    # far outside the data, where no RF is active, it extrapolates linearly
    far = np.array([10.0, -40.0, 3.0, 9.0])
    assert np.allclose(m.predict(far), far @ np.array([[1.5, -0.3, 4.0, 0.7],
                                                      [-2.0, 0.1, 1.0, 0.0]]).T + [0.5, -1.0],
                       rtol=1e-6)
    # the Jacobian is the slope
    assert np.allclose(m.jacobian(Xt[0])[0], [1.5, -0.3, 4.0, 0.7], atol=1e-4)


def test_rls_equals_batch_least_squares():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(500, 3)) * [1, 3, 0.1]
    Y = np.sin(X[:, :1]) + X[:, 1:2] ** 2 + rng.normal(size=(500, 1))
    m = LWPR(3, 1, linear=True, linear_P0=1e8)
    m.partial_fit(X, Y)
    A = np.column_stack([X, np.ones(len(X))])
    w = np.linalg.lstsq(A, Y, rcond=None)[0][:, 0]
    slope, icpt = m.linear_part(0)
    assert np.allclose(np.r_[slope, icpt], w, rtol=1e-5, atol=1e-6)


def test_update_path_equals_batch_path_and_returns_prediction():
    X, Y = _linear_data(300)
    Y = Y + np.sin(3 * X[:, :1])
    a = LWPR(4, 2, linear=True, init_D=3.0)
    b = LWPR(4, 2, linear=True, init_D=3.0)
    pa = np.array([a.update(x, y) for x, y in zip(X, Y, strict=True)])
    pb = b.partial_fit(X, Y)
    assert np.allclose(pa, pb, atol=1e-12)
    scratch = ("_lws", "_lp", "_lres")
    assert_same_state({k: v for k, v in state_snapshot(a).items() if k not in scratch},
                      {k: v for k, v in state_snapshot(b).items() if k not in scratch})
    out = np.zeros(2)
    assert a.predict(X[0], out=out) is out
    assert np.allclose(out, a.predict(X[:1])[0], atol=1e-12)


def test_bad_input_leaves_it_unchanged_and_save_load(tmp_path):
    X, Y = _linear_data(200)
    m = LWPR(4, 2, linear=True)
    m.partial_fit(X, Y)
    before = state_snapshot(m)
    for x, y in [([np.nan, 0, 0, 0], [0, 0]), ([0, 0, 0, 0], [0, np.inf]), ([0, 0], [0, 0])]:
        with pytest.raises(ValueError):
            m.update(x, y)
    with pytest.raises(ValueError):
        m.partial_fit(X[:3], np.array([[0, 0], [np.nan, 0], [0, 0]]))
    assert_same_state(before, state_snapshot(m))
    p = tmp_path / "lin.npz"
    m.save(p)
    r = rlwpr.load(p)
    assert r.params["linear"] is True
    assert np.array_equal(r.predict(X[:20]), m.predict(X[:20]))
    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files}
    q = tmp_path / "nolp.npz"
    np.savez(q, **{k: v for k, v in arrays.items() if k != "LP"})
    with pytest.raises(ValueError, match="LP"):
        rlwpr.load(q)
    for kw in ({"linear": 1}, {"linear_lambda": 0.0}, {"linear_P0": -1.0}):
        with pytest.raises((TypeError, ValueError)):
            LWPR(4, 2, **kw)
    with pytest.raises(TypeError):
        rlwpr.RLWPR(4, 2, linear=True)  # the recurrent network has no linear part


def test_never_worse_than_linear_where_lwpr_alone_is():
    """A function with a strong global trend and a local bump, test inputs partly
    outside the training region: plain LWPR predicts ~0 there, linear=True the trend."""
    rng = np.random.default_rng(5)
    X = rng.uniform(-1, 1, (4000, 2))
    f = lambda X: 3 * X[:, 0] - 2 * X[:, 1] + np.exp(-20 * (X ** 2).sum(1))  # noqa: E731
    Xt = rng.uniform(-1.6, 1.6, (1000, 2))
    plain = LWPR(2, 1, init_D=20.0).fit(X, f(X), epochs=3)
    lin = LWPR(2, 1, init_D=20.0, linear=True).fit(X, f(X), epochs=3)
    A = np.column_stack([X, np.ones(len(X))])
    w = np.linalg.lstsq(A, f(X), rcond=None)[0]
    mse = {k: np.mean((p - f(Xt)) ** 2) for k, p in (
        ("plain", plain.predict(Xt)[:, 0]), ("lin", lin.predict(Xt)[:, 0]),
        ("ls", np.column_stack([Xt, np.ones(len(Xt))]) @ w))}
    assert mse["lin"] < mse["ls"] < mse["plain"]


def test_background_rule_in_the_fuzzy_view():
    X, Y = _linear_data(1500, d=2)
    Y = Y + np.exp(-10 * (X[:, :1] ** 2))
    m = LWPR(2, 2, linear=True, init_D=5.0).fit(X, Y, epochs=2)
    rb = m.rules(0)
    slope, icpt = m.linear_part(0)
    assert np.allclose(rb.background_slope, slope) and rb.background_intercept == icpt
    Xt = np.random.default_rng(2).uniform(-1, 1, (200, 2)) * [1.0, 5.0]
    assert np.allclose(rb.predict(Xt), m.predict(Xt)[:, 0], atol=1e-8)
    # round trip through the plain-data form
    rb2 = type(rb).from_dict(rb.to_dict())
    assert np.allclose(rb2.predict(Xt), rb.predict(Xt))
