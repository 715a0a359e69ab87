"""Accuracy of LWPR and RFWR against closed-form cases and the reference protocol."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import cross
from rlwpr import LWPR, RFWR


def _cross_run(cls, seed=0, n=20000, **kw):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 2))
    y = cross(X) + rng.uniform(-0.05, 0.05, n)
    m = cls(2, 1, init_D=50.0, init_alpha=250.0, w_gen=0.2, **kw)
    for i in range(n):
        m.update(X[i], y[i:i + 1])
    g = np.linspace(-1, 1, 41)
    G = np.array([[a, b] for a in g for b in g])
    mse = float(np.mean((m.predict(G)[:, 0] - cross(G)) ** 2))
    return m, mse


def test_cross_reference_protocol():
    """lwpr.md protocol: MSE <= 0.0035 with 40-90 RFs (reference C library: 0.0029, 59 RFs)."""
    m, mse = _cross_run(LWPR)
    assert mse <= 0.0035, mse
    assert 40 <= m.num_rfs[0] <= 90, m.num_rfs


def test_cross_rfwr_agrees_with_lwpr():
    """On a 2-D problem the full-regression variant reaches the same accuracy."""
    m1, mse1 = _cross_run(LWPR, n=8000)
    m2, mse2 = _cross_run(RFWR, n=8000)
    assert mse2 < 0.006 and mse1 < 0.006
    assert abs(mse1 - mse2) < 0.5 * max(mse1, mse2)
    assert abs(m1.num_rfs[0] - m2.num_rfs[0]) <= 0.25 * m1.num_rfs[0]


@pytest.mark.parametrize("cls,n", [(LWPR, 2), (RFWR, 2), (RFWR, 3)])
def test_linear_function_recovered_exactly(cls, n):
    """Full-rank local models (PLS with R = n, or RLS) recover a linear function."""
    rng = np.random.default_rng(3)
    a, b = np.array([0.7, -1.3, 0.4])[:n], 0.25
    X = rng.uniform(-1, 1, (4000, n))
    y = X @ a + b
    m = cls(n, 1, init_D=2.0)
    m.fit(X, y[:, None], epochs=2, seed=1)
    Xt = rng.uniform(-0.8, 0.8, (300, n))
    err = np.abs(m.predict(Xt)[:, 0] - (Xt @ a + b))
    # RLS is exact; incremental PLS re-estimates its directions while the slope
    # statistics still hold data seen along older directions: close, not exact
    tol = 1e-6 if cls is RFWR else 5e-3
    assert err.max() < tol
    rfs = m.receptive_fields(0)
    # single local models are less exact than their weighted mean
    assert np.allclose(rfs["slope"][rfs["trustworthy"]], a, atol=1e-6 if cls is RFWR else 0.03)
    assert np.allclose(m.jacobian(Xt[0]), a[None, :], atol=1e-6 if cls is RFWR else 0.03)


def test_linear_function_lwpr_reduced_rank():
    """In 3-D LWPR starts with 2 projections and adds the third where it pays off:
    the fit is close but, by design of incremental PLS, not exact."""
    rng = np.random.default_rng(3)
    a, b = np.array([0.7, -1.3, 0.4]), 0.25
    X = rng.uniform(-1, 1, (4000, 3))
    y = X @ a + b
    m = LWPR(3, 1, init_D=2.0).fit(X, y[:, None], epochs=5, seed=1)
    Xt = rng.uniform(-0.8, 0.8, (300, 3))
    yt = Xt @ a + b
    assert np.mean((m.predict(Xt)[:, 0] - yt) ** 2) / np.var(yt) < 1e-3
    assert m.receptive_fields(0)["n_reg"].max() == 3


@pytest.mark.parametrize("cls", [LWPR, RFWR])
def test_one_dimensional(cls):
    rng = np.random.default_rng(0)
    X = rng.uniform(-2, 2, (6000, 1))
    y = np.sin(2 * X[:, 0]) + 0.02 * rng.standard_normal(6000)
    m = cls(1, 1, init_D=10.0, w_gen=0.2)
    m.fit(X, y[:, None], epochs=3)
    Xt = np.linspace(-1.8, 1.8, 200)[:, None]
    mse = np.mean((m.predict(Xt)[:, 0] - np.sin(2 * Xt[:, 0])) ** 2)
    assert mse < 2e-3
    assert 3 <= m.num_rfs[0] <= 40


def test_outputs_are_independent_submodels():
    """A 2-output model equals two 1-output models trained on each output."""
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (3000, 2))
    Y = np.column_stack([np.sin(3 * X[:, 0]), X[:, 0] * X[:, 1]])
    kw = dict(init_D=20.0, norm_in=[1.0, 1.0], norm_out=[1.0, 1.0])
    both = LWPR(2, 2, **kw).fit(X, Y, seed=5)
    one = LWPR(2, 1, init_D=20.0, norm_in=[1.0, 1.0], norm_out=[1.0]).fit(X, Y[:, :1], seed=5)
    two = LWPR(2, 1, init_D=20.0, norm_in=[1.0, 1.0], norm_out=[1.0]).fit(X, Y[:, 1:], seed=5)
    Xt = rng.uniform(-1, 1, (100, 2))
    P = both.predict(Xt)
    assert np.array_equal(P[:, 0], one.predict(Xt)[:, 0])
    assert np.array_equal(P[:, 1], two.predict(Xt)[:, 0])
    assert both.num_rfs == [one.num_rfs[0], two.num_rfs[0]]


def test_determinism_under_seed():
    rng = np.random.default_rng(2)
    X = rng.uniform(-1, 1, (2000, 2))
    y = cross(X)[:, None]
    a = LWPR(2, 1, init_D=30.0).fit(X, y, epochs=2, seed=11)
    b = LWPR(2, 1, init_D=30.0).fit(X, y, epochs=2, seed=11)
    c = LWPR(2, 1, init_D=30.0).fit(X, y, epochs=2, seed=12)
    Xt = rng.uniform(-1, 1, (50, 2))
    assert np.array_equal(a.predict(Xt), b.predict(Xt))
    assert not np.array_equal(a.predict(Xt), c.predict(Xt))


@pytest.mark.parametrize("opts", [
    dict(kernel="bisquare"),
    dict(diag_only=False),
    dict(meta=True),
    dict(update_D=False),
])
def test_variants_learn_the_cross(opts):
    """Bisquare kernel, full distance metric, meta-learning, fixed metric all learn."""
    m, mse = _cross_run(LWPR, n=6000, **opts)
    assert mse < 0.02, (opts, mse)
    assert np.isfinite(m.receptive_fields(0)["D"]).all()


def test_full_metric_stays_positive_definite_and_changes_off_diagonal():
    rng = np.random.default_rng(4)
    X = rng.uniform(-1, 1, (6000, 2))
    y = np.exp(-20 * (X[:, 0] - X[:, 1]) ** 2)  # a diagonal ridge: rotated RFs help
    m = LWPR(2, 1, init_D=20.0, init_alpha=100.0, diag_only=False).fit(X, y[:, None], epochs=2)
    D = m.receptive_fields(0)["D"]
    assert np.all(np.linalg.eigvalsh(D) > -1e-12)
    assert np.abs(D[:, 0, 1]).max() > 1e-3


def test_pruning_rule_and_cap():
    rng = np.random.default_rng(5)
    X = rng.uniform(-1, 1, (5000, 2))
    y = cross(X)[:, None]
    free = LWPR(2, 1, init_D=50.0, w_gen=0.4).fit(X, y)
    pruned = LWPR(2, 1, init_D=50.0, w_gen=0.4, w_prune=0.45).fit(X, y)
    other = LWPR(2, 1, init_D=50.0, w_gen=0.4, w_prune=0.45, prune_rule="narrower").fit(X, y)
    assert free.n_pruned == [0]  # w_prune = 1 (default) never prunes a Gaussian RF
    assert pruned.n_pruned[0] > 0
    assert pruned.num_rfs[0] < free.num_rfs[0]
    assert pruned.params["prune_rule"] == "wider"  # the C library's rule is the default
    assert other.num_rfs != pruned.num_rfs  # the two rules are different
    capped = LWPR(2, 1, init_D=50.0, w_gen=0.2, max_rfs=12).fit(X, y)
    assert capped.num_rfs == [12]


def test_projections_are_added_where_they_pay_off():
    """In 4-D with a function of all inputs, RFs grow beyond the initial 2 projections."""
    rng = np.random.default_rng(6)
    X = rng.uniform(-1, 1, (8000, 4))
    y = X @ np.array([1.0, -1.0, 0.5, 2.0]) + np.sin(2 * X[:, 0])
    m = LWPR(4, 1, init_D=1.0).fit(X, y[:, None], epochs=2)
    assert m.receptive_fields(0)["n_reg"].max() >= 3


def test_forgetting_tracks_a_changed_function():
    """With a short memory (final_lambda), the model follows a function that changed."""
    rng = np.random.default_rng(7)
    X = rng.uniform(-1, 1, (6000, 1))
    m = LWPR(1, 1, init_D=5.0, init_lambda=0.99, final_lambda=0.995, tau_lambda=0.99)
    m.fit(X, np.sin(3 * X), shuffle=False)
    m.fit(X, np.sin(3 * X) + 1.0, shuffle=False)
    Xt = np.linspace(-0.9, 0.9, 50)[:, None]
    assert np.abs(m.predict(Xt) - (np.sin(3 * Xt) + 1.0)).mean() < 0.05


def test_template_projections_option():
    """An RF created from a template takes the template's number of projections (the C
    library, LWPR's default) or starts with 2 (template_projections=False, RLWPR's default)."""
    import copy

    from rlwpr import RLWPR
    from rlwpr import _kernels as K
    from rlwpr import _layout as L

    assert LWPR(2).params["template_projections"] is True
    assert RLWPR(2).params["template_projections"] is False
    rng = np.random.default_rng(6)
    X = rng.uniform(-1, 1, (8000, 4))
    y = X @ np.array([1.0, -1.0, 0.5, 2.0]) + np.sin(2 * X[:, 0])
    m = LWPR(4, 1, init_D=1.0).fit(X, y[:, None], epochs=2)
    rf = m.receptive_fields(0)
    k = int(np.flatnonzero(rf["trustworthy"] & (rf["n_reg"] >= 3))[0])
    for flag, want in ((1.0, int(rf["n_reg"][k])), (0.0, 2)):
        c = copy.deepcopy(m)
        c._ensure_capacity(c.num_rfs[0] + 1)
        c._prm[L.P_TMPL_NREG] = flag
        new = c.num_rfs[0]
        K._init_rf(c._F, c._G, c._S, c._lay, c._prm, 0, new, np.zeros(4), 0.0, k)
        got = c.receptive_fields(0)
        assert got["n_reg"][new] == want
        np.testing.assert_array_equal(got["D"][new], rf["D"][k])  # the metric is copied
