"""RLWPR: sequence semantics, covariance wind-up, when recurrence helps, stability."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from rlwpr import LWPR, RLWPR
from rlwpr import _kernels as K
from rlwpr import _layout as L
from rlwpr.problems.dynamic import make_sequences, nmse, with_true_past


@pytest.fixture(scope="module")
def dyn():
    return make_sequences(60, seed=1), make_sequences(20, seed=2)


def test_predict_needs_explicit_sequence_semantics(dyn):
    train, test = dyn
    m = RLWPR(1, 1, init_D=10.0).fit(train[:5])
    X = test[0][0]
    with pytest.raises(ValueError, match="sequence=True"):
        m.predict(X)
    seq = m.predict_sequence(X)
    assert np.array_equal(m.predict(X, sequence=True), seq)
    # step by step from a reset state gives the same trajectory
    m.reset()
    steps = np.array([m.predict_one(x) for x in X])
    assert np.array_equal(steps, seq)
    # time matters: the same input gives another output at another step
    assert not np.allclose(seq[10], seq[200]) or not np.allclose(X[10], X[200])
    m.reset()
    a = m.predict_one(X[50])
    b = m.predict_one(X[50])
    assert not np.array_equal(a, b)


def test_reset_with_known_history(dyn):
    train, test = dyn
    m = RLWPR(1, 1, init_D=10.0).fit(train[:10])
    X = test[0][0]
    assert not np.array_equal(m.predict_sequence(X)[0], m.predict_sequence(X, y_prev=[3.0])[0])
    with pytest.raises(ValueError, match="y_prev"):
        m.reset(y_prev=[1.0, 2.0, 3.0])


def test_fit_presents_whole_trajectories_deterministically(dyn):
    train, test = dyn
    a = RLWPR(1, 1, init_D=10.0).fit(train[:10], epochs=2, seed=4)
    b = RLWPR(1, 1, init_D=10.0).fit(train[:10], epochs=2, seed=4)
    c = RLWPR(1, 1, init_D=10.0).fit(train[:10], epochs=2, seed=5)
    X = test[0][0]
    assert np.array_equal(a.predict_sequence(X), b.predict_sequence(X))
    assert not np.array_equal(a.predict_sequence(X), c.predict_sequence(X))
    # fit == reset + learn_sequence per trajectory in the permuted order
    d = RLWPR(1, 1, init_D=10.0)
    d._estimate_norms(np.concatenate([s[0] for s in train[:10]]),
                      np.concatenate([s[1] for s in train[:10]]))
    rng = np.random.default_rng(4)
    for _ in range(2):
        for i in rng.permutation(10):
            d.learn_sequence(*train[i])
    assert np.array_equal(a.predict_sequence(X), d.predict_sequence(X))


def test_recurrence_earns_its_keep(dyn):
    """y(n) = f(x(n)) + 0.8 y(n-1): RLWPR on x alone beats LWPR on x alone by >= 3x and
    comes within 2x of LWPR that sees the true past [x(n), y(n-1)] (one-step).

    Each network at the better of two RF widths (init_D 40 and 100, measured in
    ``benchmarks/rlwpr_ablation.py``): RLWPR's local models fit y itself, whose
    dependence on x is rougher than f's, and want narrower fields than the oracle
    (at init_D = 40 RLWPR global reaches 9.9e-5, the oracle 7.4e-6; at 100, 9.3e-6
    and 2.9e-5)."""
    train, test = dyn
    Xtr = np.concatenate([s[0] for s in train])
    Ytr = np.concatenate([s[1] for s in train])
    Yte = np.concatenate([s[1] for s in test])
    lw = LWPR(1, 1, init_D=40.0).fit(Xtr, Ytr, epochs=5)
    e_lwpr = nmse(lw.predict(np.concatenate([s[0] for s in test])), Yte)
    Xo, Yo = with_true_past(train)
    Xot, Yot = with_true_past(test)
    e_oracle = min(nmse(LWPR(2, 1, init_D=D).fit(Xo, Yo, epochs=5).predict(Xot), Yot)
                   for D in (40.0, 100.0))
    results = {}
    for name, kw in {"global": dict(recurrence="global"), "local": {}}.items():
        r = RLWPR(1, 1, init_D=100.0, **kw).fit(train, epochs=5)
        results[name] = nmse(np.concatenate([r.predict_sequence(s[0]) for s in test]), Yte)
        b = r.receptive_fields()["beta_rec"][:, 0]
        assert abs(np.mean(b) - 0.8) < 0.05  # the recurrent weight found is the system's
    assert results["global"] * 3 <= e_lwpr, (results, e_lwpr)
    assert results["global"] <= 2 * e_oracle, (results, e_oracle)
    # the paper's local recurrence helps a lot too, though it does not quite reach the oracle
    # (2.26e-5 = 3.04x the oracle since LWPR follows the C library: the unclamped 1 − h and
    # the sum_w order moved it from just under 3x; bound 3.5x)
    assert results["local"] * 3 <= e_lwpr
    assert results["local"] <= 3.5 * e_oracle, (results, e_oracle)


@njit(cache=False)
def _stuck_rls(row, lay, prm, ws, n_steps, m, rho_value):
    """Drive one RF's recurrent RLS with a recurrent input stuck in one direction."""
    orho = lay[L.L_RHO]
    op = lay[L.L_PREC]
    peak = 0.0
    for t in range(n_steps):
        for i in range(m):
            row[orho + i] = rho_value
        K._rec_rls(row, lay, prm, 1.0, 0.01 * np.sin(0.001 * t), m, ws, row, orho)
        for i in range(m):
            v = row[op + i * m + i]
            if v > peak:
                peak = v
    return peak


@pytest.mark.parametrize("order", [1, 2])
def test_covariance_windup_prevented_by_regulariser(order):
    """lambda_rec < 1 and rho stuck in one direction for 1e6 steps: P_rec stays bounded
    with the regulariser and grows by orders of magnitude without it."""
    n_steps = 1_000_000
    peaks = {}
    for alpha in (0.1, 0.0):
        m = RLWPR(1, 1, order=2, lambda_rec=0.999, alpha_reg=alpha, p0=100.0, norm_warmup=0)
        m.update([0.0], [0.0])  # creates one RF with P_rec = p0 I
        row = m._F[0, 0]
        # order 1: rho = 0 (no excitation at all); order 2: rho along (1, 1)
        value = 0.0 if order == 1 else 0.5
        peaks[alpha] = _stuck_rls(row, m._lay, m._prm, m._ws, n_steps, 2, value)
        P = row[m._lay[L.L_PREC]:m._lay[L.L_PREC] + 4].reshape(2, 2)
        assert np.all(np.isfinite(P))
        if alpha > 0:
            assert np.linalg.eigvalsh(P).min() > 0
    if order == 2:
        assert peaks[0.1] < 10 * 100.0, peaks  # bounded: never far above p0
        assert peaks[0.0] > 1e4 * 100.0, peaks  # wind-up by orders of magnitude
        assert peaks[0.0] <= 1e12  # the numerical guard p_max keeps it finite


def test_long_trajectory_run_is_stable():
    """1e5 steps of trajectory data: no NaN/inf, |beta_rec| < 1 (order 1), and the
    companion matrix of an order-2 model has spectral radius < 1."""
    seqs = make_sequences(100, length=500, seed=7)  # 5e4 steps, 2 epochs = 1e5
    for order in (1, 2):
        m = RLWPR(1, 1, order=order, init_D=20.0, meta=True).fit(seqs, epochs=2)
        st = m._state()
        assert all(np.isfinite(v).all() for v in st.values())
        b = m.receptive_fields()["beta_rec"]
        if order == 1:
            assert np.all(np.abs(b[:, 0]) < 1.0)
        else:
            for bk in b:
                comp = np.array([[bk[0], bk[1]], [1.0, 0.0]])
                assert np.abs(np.linalg.eigvals(comp)).max() < 1.0
        assert m.n_data == 100_000


@pytest.mark.parametrize("opts", [
    dict(teacher_forcing=True), dict(reg_schedule="cyclic", order=3), dict(local_model="rls"),
    dict(alpha_reg=0.0), dict(gain_max=None),
])
def test_variants_learn(dyn, opts):
    train, test = dyn
    m = RLWPR(1, 1, init_D=10.0, **opts).fit(train[:30], epochs=2)
    Yte = np.concatenate([s[1] for s in test[:5]])
    e = nmse(np.concatenate([m.predict_sequence(s[0]) for s in test[:5]]), Yte)
    assert e < 0.05, (opts, e)


def test_rlwpr_confidence_and_fields(dyn):
    train, test = dyn
    m = RLWPR(1, 1, init_D=10.0, order=2).fit(train[:10])
    y, conf = m.predict_sequence(test[0][0], return_conf=True)
    assert y.shape == conf.shape and np.all(np.isfinite(conf))
    rfs = m.receptive_fields()
    k = m.num_rfs[0]
    assert rfs["beta_rec"].shape == (k, 2) and rfs["P_rec"].shape == (k, 2, 2)
    assert rfs["rho"].shape == (k, 2)


def test_parameter_validation():
    with pytest.raises(ValueError, match="order"):
        RLWPR(2, 1, order=0)
    with pytest.raises(ValueError, match="recurrence"):
        RLWPR(2, 1, recurrence="both")
    with pytest.raises(ValueError, match="lambda_rec"):
        RLWPR(2, 1, lambda_rec=1.5)
    with pytest.raises(ValueError, match="local_model"):
        RLWPR(2, 1, local_model="svm")


def test_predict_without_advancing_time(dyn):
    """predict_one(x, advance=False) gives what the next step would give and changes nothing."""
    from conftest import assert_same_state, state_snapshot

    train, test = dyn
    m = RLWPR(1, 1, init_D=10.0).fit(train[:10])
    X = test[0][0]
    m.reset()
    for x in X[:50]:
        m.predict_one(x)
    before = state_snapshot(m)
    peek = m.predict_one(X[50], advance=False)
    assert_same_state(before, state_snapshot(m))
    assert np.array_equal(peek, m.predict_one(X[50]))
    # right after a reset too (every RF takes the reset history)
    m.reset()
    peek = m.predict_one(X[0], advance=False)
    assert np.array_equal(peek, m.predict_one(X[0]))


def test_nonneg_recurrence_option(dyn):
    train, _ = dyn
    m = RLWPR(1, 1, init_D=10.0, nonneg_recurrence=True).fit(train[:20])
    assert np.all(m.receptive_fields()["beta_rec"] >= 0.0)
    with pytest.raises(TypeError, match="nonneg_recurrence"):
        RLWPR(1, 1, nonneg_recurrence=1)
