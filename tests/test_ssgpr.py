"""SSGPR: the rank-one Cholesky update against batch solves, the GP it approximates,
forgetting, hyper-parameters, persistence, bad input, the scikit-learn wrapper."""

from __future__ import annotations

import numpy as np
import pytest

import rlwpr
from conftest import assert_same_state, state_snapshot
from rlwpr import SSGPR
from rlwpr import _ssgpr_kernels as K


def _Z(m: SSGPR, X: np.ndarray, g: int = 0) -> np.ndarray:
    z = np.zeros(m.n_basis)
    out = np.empty((len(X), m.n_basis))
    for i, x in enumerate(X):
        K.features(m._Om[g], x, z)
        out[i] = z
    return out


def _data(n: int, seed: int = 0, d: int = 3):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, d))
    Y = np.column_stack([np.sin(X[:, 0]) + 0.1 * rng.normal(size=n), X[:, 1] * X[:, 2]])
    return X, Y


def _dense_reference(m: SSGPR, X, Y, lam: float, ratio: float):
    """The recursion of the docstring in dense matrices: A ← λA + zzᵀ (+ prior refill)."""
    Z = _Z(m, X)
    n = m.n_basis
    A, b, kp = ratio * np.eye(n), np.zeros((n, Y.shape[1])), 0
    for t in range(len(X)):
        A = lam * A + np.outer(Z[t], Z[t])
        b = lam * b + np.outer(Z[t], Y[t])
        if lam < 1:
            A[kp, kp] += (1 - lam) * ratio * n
            kp = (kp + 1) % n
    return A, b


@pytest.mark.parametrize("lam", [1.0, 0.995])
def test_update_equals_dense_recursion(lam):
    X, Y = _data(400)
    m = SSGPR(3, 2, n_features=15, length_scales=[1.0, 2.0, 0.5], noise_var=0.1,
              forgetting=lam, seed=3)
    P = m.partial_fit(X, Y)
    A, b = _dense_reference(m, X, Y, lam, 0.1)
    W = np.linalg.solve(A, b)
    R = K.dense_from_packed(m._Rp[0], m.n_basis)
    assert np.abs(R.T @ R - A).max() < 1e-12 * np.abs(A).max()
    assert np.abs(m._W[0] - W).max() < 1e-10 * np.abs(W).max()
    # the returned predictions are those *before* each sample was learned
    assert np.array_equal(P[0], np.zeros(2))
    m2 = SSGPR(3, 2, n_features=15, length_scales=[1.0, 2.0, 0.5], noise_var=0.1,
               forgetting=lam, seed=3)
    m2.partial_fit(X[:-1], Y[:-1])
    assert np.allclose(P[-1], m2.predict(X[-1]), rtol=0, atol=1e-12)


def test_predictive_mean_and_variance_closed_form():
    X, Y = _data(300, seed=1)
    m = SSGPR(3, 2, n_features=10, length_scales=1.5, signal_var=2.0, noise_var=0.2)
    m.partial_fit(X, Y)
    Xt = np.random.default_rng(2).normal(size=(7, 3))
    mean, var = m.predict(Xt, return_var=True)
    A, b = _dense_reference(m, X, Y, 1.0, 0.1)
    Zt = _Z(m, Xt)
    assert np.allclose(mean, Zt @ np.linalg.solve(A, b), atol=1e-11)
    v = 0.2 * (1 + np.einsum("ij,ji->i", Zt, np.linalg.solve(A, Zt.T)))
    assert np.allclose(var, np.column_stack([v, v]), rtol=1e-10)
    # one sample, with and without out=
    out = np.zeros(2)
    r = m.predict(Xt[0], out=out)
    assert r is out and np.allclose(out, mean[0], atol=1e-14)
    _mu1, v1 = m.predict(Xt[0], return_var=True)
    assert np.allclose(v1, var[0])


def test_approximates_the_exact_gp():
    """Many features: the posterior mean of an exact GP with the same kernel
    (scikit-learn's GaussianProcessRegressor, fixed hyper-parameters)."""
    gp_mod = pytest.importorskip("sklearn.gaussian_process")
    kern = pytest.importorskip("sklearn.gaussian_process.kernels")
    rng = np.random.default_rng(4)
    X = rng.uniform(-2, 2, (200, 2))
    y = np.sin(2 * X[:, 0]) * np.cos(X[:, 1])
    ell, sf2, sn2 = np.array([0.7, 1.1]), 1.3, 0.01
    gp = gp_mod.GaussianProcessRegressor(
        kern.ConstantKernel(sf2, "fixed") * kern.RBF(ell, "fixed"), alpha=sn2,
        optimizer=None).fit(X, y)
    Xt = rng.uniform(-2, 2, (100, 2))
    mu_gp, sd_gp = gp.predict(Xt, return_std=True)
    rms = {}
    for D in (50, 800):
        m = SSGPR(2, 1, n_features=D, length_scales=ell, signal_var=sf2, noise_var=sn2, seed=0)
        m.partial_fit(X, y)
        mu, var = m.predict(Xt, return_var=True)
        rms[D] = np.sqrt(np.mean((mu[:, 0] - mu_gp) ** 2)) / np.std(mu_gp)
    # the kernel's Monte-Carlo error falls as D^-1/2 (×4 from 50 to 800 features)
    assert rms[800] < 0.05 and rms[800] < rms[50] / 2
    # predictive std of y (sklearn: of f; add the noise)
    assert np.allclose(np.sqrt(var[:, 0]), np.sqrt(sd_gp ** 2 + sn2), rtol=0.25)


def _long_run(n_updates: int, lam: float = 1.0, linear: bool = False):
    rng = np.random.default_rng(7)
    m = SSGPR(4, 2, n_features=16, length_scales=[0.8, 1.0, 1.5, 3.0], noise_var=1e-3,
              forgetting=lam, seed=1, linear=linear)
    n = m.n_basis
    A, b = 1e-3 * np.eye(n), np.zeros((n, 2))
    chunk = 50_000
    for _ in range(max(1, n_updates // chunk)):
        c = min(chunk, n_updates)
        X = rng.uniform(-2, 2, (c, 4))
        Y = np.column_stack([np.sin(X[:, 0] * X[:, 1]), X[:, 2] - X[:, 3] ** 2])
        Y += 0.05 * rng.normal(size=Y.shape)
        m.partial_fit(X, Y)
        Z = _Z(m, X)
        A += Z.T @ Z
        b += Z.T @ Y
    return m, A, b


def _assert_matches_batch(m, A, b):
    assert np.isfinite(m._Rp).all() and np.isfinite(m._W).all()
    W = np.linalg.solve(A, b)
    kappa = np.linalg.cond(A)
    n, N = m.n_basis, m.n_data
    eps = np.finfo(float).eps
    # tolerance: every Givens sweep is backward stable (error ~eps·‖A_t‖ at step t, with
    # ‖A_t‖ ∝ t); these independent rounding errors add up like a random walk,
    # sqrt(Σ t²) ∝ N^1.5, against ‖A_N‖ ∝ N: a relative error of order sqrt(N)·eps (the
    # chunked reference sum has the same order). Measured: ~350 eps at N = 1e6, bound
    # 4·sqrt(N)·eps = 4000 eps. The weights then agree with the batch solve up to
    # κ(A) times that relative perturbation of A (the conditioning bound of the solve).
    rel = 4 * np.sqrt(N) * eps
    R = K.dense_from_packed(m._Rp[0], n)
    assert np.abs(R.T @ R - A).max() <= rel * np.abs(A).max()
    assert np.abs(m._W[0] - W).max() <= kappa * rel * np.abs(W).max()
    m.refresh_weights()
    assert np.abs(m._W[0] - W).max() <= kappa * rel * np.abs(W).max()


@pytest.mark.parametrize("linear", [False, True])
def test_long_run_matches_batch_solve_short(linear):
    m, A, b = _long_run(100_000, linear=linear)
    assert m.n_data == 100_000
    _assert_matches_batch(m, A, b)


@pytest.mark.slow
@pytest.mark.parametrize("linear", [False, True])
def test_long_run_matches_batch_solve_1e6(linear):
    m, A, b = _long_run(1_000_000, linear=linear)
    assert m.n_data == 1_000_000
    _assert_matches_batch(m, A, b)


def test_forgetting_tracks_a_change_and_keeps_the_prior():
    rng = np.random.default_rng(5)
    X = rng.uniform(-2, 2, (20_000, 1))
    f1, f2 = np.sin(2 * X[:, 0]), np.cos(2 * X[:, 0]) + 1.0
    Xt = np.linspace(-2, 2, 200)[:, None]
    errs = {}
    for lam in (1.0, 0.999):
        m = SSGPR(1, 1, n_features=30, length_scales=0.5, noise_var=0.01, forgetting=lam)
        m.partial_fit(X[:10_000], f1[:10_000])
        m.partial_fit(X[10_000:], f2[10_000:])
        errs[lam] = np.sqrt(np.mean((m.predict(Xt)[:, 0] - (np.cos(2 * Xt[:, 0]) + 1)) ** 2))
        # the factor's diagonal (√ of A's pivots) never falls below the prior's order
        n = m.n_basis
        diag = m._Rp[0][[k * n - k * (k - 1) // 2 for k in range(n)]]
        assert diag.min() > 0.1 * np.sqrt(0.01)
    assert errs[0.999] < 0.05 < errs[1.0]


def test_seeded_features():
    a = SSGPR(3, 2, n_features=8, seed=5)
    b = SSGPR(3, 2, n_features=8, seed=5)
    c = SSGPR(3, 2, n_features=8, seed=6)
    assert np.array_equal(a._Om, b._Om) and not np.array_equal(a._Om, c._Om)
    per = SSGPR(3, 2, n_features=8, length_scales=np.ones((2, 3)))
    assert per.n_groups == 2 and per._W.shape == (2, 16, 1)


def test_per_output_groups_equal_separate_models():
    X, Y = _data(300, seed=9)
    ell = np.array([[1.0, 2.0, 0.5], [0.3, 1.0, 1.0]])
    m = SSGPR(3, 2, n_features=12, length_scales=ell, noise_var=[0.1, 0.2],
              signal_var=[1.0, 3.0])
    m.partial_fit(X, Y)
    Xt = X[:20] + 0.1
    mean, var = m.predict(Xt, return_var=True)
    for j in range(2):
        s = SSGPR(3, 1, n_features=12, length_scales=ell[j], noise_var=[0.1, 0.2][j],
                  signal_var=[1.0, 3.0][j])
        s._Om[0] = m._Om[j]
        s.partial_fit(X, Y[:, j])
        mj, vj = s.predict(Xt, return_var=True)
        assert np.allclose(mean[:, j], mj[:, 0], atol=1e-12)
        assert np.allclose(var[:, j], vj[:, 0], rtol=1e-12)


def test_bad_input_leaves_model_unchanged():
    m = SSGPR(3, 2, n_features=8)
    m.partial_fit(*_data(20))
    before = state_snapshot(m)
    for x, y in [([np.nan, 0, 0], [0, 0]), ([0, 0, 0], [np.inf, 0]), ([0, 0], [0, 0]),
                 ([0, 0, 0], [0, 0, 0])]:
        with pytest.raises(ValueError):
            m.update(x, y)
    with pytest.raises(TypeError):
        m.update(["a", "b", "c"], [0, 0])
    with pytest.raises(ValueError, match="row 1"):
        m.partial_fit([[0, 0, 0], [0, np.nan, 0]], [[0, 0], [0, 0]])
    with pytest.raises(ValueError, match="empty"):
        m.partial_fit(np.zeros((0, 3)), np.zeros((0, 2)))
    with pytest.raises(ValueError, match="different numbers"):
        m.partial_fit(np.zeros((3, 3)), np.zeros((2, 2)))
    with pytest.raises(ValueError):
        m.predict([np.nan, 0, 0])
    with pytest.raises(ValueError):
        m.predict(np.zeros((2, 4)))
    with pytest.raises(TypeError):
        m.update([0, 0, 0], [0, 0], out=np.zeros(2, dtype=np.float32))
    assert_same_state(before, state_snapshot(m))
    for kw, match in [({"n_features": 0}, "n_features"), ({"forgetting": 0.0}, "forgetting"),
                      ({"forgetting": 1.5}, "forgetting"), ({"length_scales": -1.0}, "positive"),
                      ({"length_scales": np.ones(4)}, "length_scales"),
                      ({"noise_var": [0.1, 0.2]}, "ratio"), ({"seed": -1}, "seed"),
                      ({"signal_var": np.nan}, "finite")]:
        with pytest.raises(ValueError, match=match):
            SSGPR(3, 2, **kw)
    with pytest.raises(TypeError, match="unknown"):
        SSGPR(3, 2, n_feature=3)


def test_save_load_roundtrip_and_corrupt_files(tmp_path):
    X, Y = _data(200)
    m = SSGPR(3, 2, n_features=10, length_scales=[1, 2, 3], noise_var=0.05, forgetting=0.999)
    m.partial_fit(X, Y)
    p = tmp_path / "gp.npz"
    rlwpr.save(m, p)
    r = rlwpr.load(p)
    assert isinstance(r, SSGPR) and r.n_data == 200 and r.params == m.params
    Xt = X[:10] + 0.3
    assert np.array_equal(r.predict(Xt), m.predict(Xt))
    # both continue identically
    assert np.array_equal(r.partial_fit(Xt, Y[:10]), m.partial_fit(Xt, Y[:10]))
    assert_same_state(state_snapshot(r), state_snapshot(m))
    # corrupt: a NaN in the factor, a non-positive diagonal, wrong shapes, junk
    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files}
    for key, bad in [("Rp", lambda a: np.where(np.arange(a.size).reshape(a.shape) == 0,
                                               np.nan, a)),
                     ("Rp", lambda a: -a), ("W", lambda a: a[:, :-1]),
                     ("st", lambda a: a + 0.5)]:
        q = tmp_path / f"bad_{key}.npz"
        np.savez(q, **{**arrays, key: bad(arrays[key])})
        with pytest.raises(ValueError):
            rlwpr.load(q)
    q = tmp_path / "junk.npz"
    q.write_bytes(b"not a zip")
    with pytest.raises(ValueError):
        rlwpr.load(q)


def test_fit_hyperparameters_finds_the_relevant_inputs():
    pytest.importorskip("scipy")
    rng = np.random.default_rng(11)
    X = rng.uniform(-2, 2, (400, 3))
    Y = np.column_stack([np.sin(1.5 * X[:, 0]), np.cos(X[:, 0]) * 0.5]) \
        + 0.05 * rng.normal(size=(400, 2))
    m = SSGPR(3, 2, n_features=50).fit_hyperparameters(X, Y, n_subsample=300)
    ell = m.length_scales[0]
    assert ell[0] < 2.0 and ell[1] > 5 * ell[0] and ell[2] > 5 * ell[0]  # x1, x2 irrelevant
    nv = np.asarray(m.params["noise_var"])
    assert np.all((nv > 0.05 ** 2 / 4) & (nv < 0.05 ** 2 * 4))  # the true noise, ±4×
    assert m.hyperparameter_fit["seconds"] > 0 and m.n_data == 0
    # gradient of the marginal likelihood against finite differences
    from scipy.optimize import approx_fprime

    from rlwpr.gp_hyper import gp_nll

    th = np.array([0.1, 0.5, -0.3, 0.2, -3.0])
    g = gp_nll(th, X[:80], Y[:80])[1]
    fd = approx_fprime(th, lambda t: gp_nll(t, X[:80], Y[:80])[0], 1e-6)
    assert np.allclose(g, fd, rtol=1e-4, atol=1e-3)


@pytest.mark.filterwarnings("error::sklearn.exceptions.SkipTestWarning")
def test_sklearn_wrapper_check_estimator_and_river_api():
    pytest.importorskip("sklearn")
    from conftest import sklearn_checks
    from rlwpr import SSGPRRegressor

    results = sklearn_checks(SSGPRRegressor(n_features=30, n_subsample=100))
    failed = [(r["check_name"], str(r["exception"])[:200]) for r in results
              if r["status"] == "failed"]
    assert len(results) > 40
    assert failed == []
    rng = np.random.default_rng(1)
    est = SSGPRRegressor(n_features=50)
    assert est.predict_one({"a": 0.0}) == 0.0
    X = rng.uniform(-1, 1, (400, 1))
    est.partial_fit(X[:100], np.sin(3 * X[:100, 0]))  # the first batch fits the kernel
    for x in X[100:]:
        est.learn_one({"a": x[0]}, float(np.sin(3 * x[0])))
    p = est.predict_one({"a": 0.5})
    assert isinstance(p, float) and abs(p - np.sin(1.5)) < 0.05
    _mean, std = est.predict([[0.5]], return_std=True)
    assert std.shape == (1,) and 0 < std[0] < 0.2


def test_usable_as_the_fel_feedforward():
    """The FEL module drives SSGPR through predict(x, cutoff) and update(x, target)."""
    pytest.importorskip("pinocchio")
    from rlwpr.control.fel import FELFeedForward

    gp = SSGPR(18, 6, n_features=20, noise_var=0.1)
    ff = FELFeedForward(gp, "q_d,qd_d,qdd_d", period=0.01, gain=0.5)
    ff.reset()
    q = np.full(6, 0.1)
    desired = (q, 2 * q, 3 * q)
    assert np.array_equal(ff(0.0, desired), np.zeros(6))
    pd = np.arange(6.0)
    for k in range(1, 200):
        ff.learn(0.01 * k, pd)
        y = ff(0.01 * k, desired)
    # the pseudo-target ŷ + 0.5·τ_PD integrates a constant τ_PD: the output grows toward it
    assert ff.n_updates == 199 and gp.n_data == 199
    assert np.all(np.diff(y) > 0) and y[-1] > 10


def test_regressor_failing_fit_leaves_the_estimator_as_it_was():
    """A fit that fails (here: a y with NaN) keeps the previous model
    and its target scaling."""
    pytest.importorskip("sklearn")
    from rlwpr import SSGPRRegressor

    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (60, 2))
    y = np.sin(2 * X[:, 0])
    est = SSGPRRegressor(n_features=20, optimize=False).fit(X, y)
    before = (est.model_, est.y_mean_.copy(), est.y_scale_.copy(), est.predict(X[:5]))
    bad = y.copy()
    bad[10] = np.nan
    with pytest.raises(ValueError):
        est.fit(X, bad)
    assert est.model_ is before[0]
    assert np.array_equal(est.y_mean_, before[1]) and np.array_equal(est.y_scale_, before[2])
    assert np.array_equal(est.predict(X[:5]), before[3])


def test_linear_features_match_closed_form_and_extrapolate_a_linear_function():
    """linear=True: z = D^-½[cos Ωx; sin Ωx; x; 1]; the posterior is the dense batch
    solve of those features, and a linear target is predicted far outside the data
    (where random features alone revert to the prior mean 0)."""
    rng = np.random.default_rng(4)
    X = rng.uniform(-1, 1, (600, 3))
    Y = np.column_stack([3 * X[:, 0] - 2 * X[:, 1] + 1, np.sin(2 * X[:, 2])])
    m = SSGPR(3, 2, n_features=12, length_scales=0.7, noise_var=1e-4, linear=True, seed=1)
    assert m.n_basis == 2 * 12 + 3 + 1
    Z = _Z(m, X)
    A = X @ m._Om[0].T
    ref = np.hstack([np.cos(A), np.sin(A), X, np.ones((600, 1))]) / np.sqrt(12)
    assert np.allclose(Z, ref, rtol=0, atol=1e-14)
    m.partial_fit(X, Y)
    A_, b = _dense_reference(m, X, Y, 1.0, 1e-4)
    assert np.abs(m._W[0] - np.linalg.solve(A_, b)).max() < 1e-8 * np.abs(m._W[0]).max()
    far = np.array([[4.0, -3.0, 0.5], [-5.0, 2.0, 0.0]])
    y_far = 3 * far[:, 0] - 2 * far[:, 1] + 1
    err_lin = np.abs(m.predict(far)[:, 0] - y_far).max()
    plain = SSGPR(3, 2, n_features=12, length_scales=0.7, noise_var=1e-4, seed=1)
    plain.partial_fit(X, Y)
    err_plain = np.abs(plain.predict(far)[:, 0] - y_far).max()
    assert err_lin < 0.05 * np.abs(y_far).max() and err_plain > 10 * err_lin
    with pytest.raises(ValueError, match="linear"):
        SSGPR(3, 2, linear=1)


def test_linear_model_save_load_and_forgetting_stay_consistent(tmp_path):
    X, Y = _data(300, seed=5)
    m = SSGPR(3, 2, n_features=8, noise_var=0.05, linear=True, forgetting=0.99)
    m.partial_fit(X, Y)
    A, b = _dense_reference(m, X, Y, 0.99, 0.05)
    R = K.dense_from_packed(m._Rp[0], m.n_basis)
    assert np.abs(R.T @ R - A).max() < 1e-12 * np.abs(A).max()
    assert np.abs(m._W[0] - np.linalg.solve(A, b)).max() < 1e-9 * np.abs(m._W[0]).max()
    rlwpr.save(m, tmp_path / "lin.npz")
    r = rlwpr.load(tmp_path / "lin.npz")
    assert r.params["linear"] is True and r.n_basis == m.n_basis
    assert np.array_equal(r.predict(X[:5]), m.predict(X[:5]))


def _trajectories(n_moves: int, seed: int):
    """Smooth 2-D paths (one 'movement' = 100 rows) and a noise-free target."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, 100)[:, None]
    X = np.vstack([a + (b - a) * (3 * t ** 2 - 2 * t ** 3)
                   for a, b in zip(rng.uniform(-2, 2, (n_moves, 2)),
                                   rng.uniform(-2, 2, (n_moves, 2)), strict=True)])
    return X, (np.sin(1.5 * X[:, 0]) * np.cos(X[:, 1]) + 0.5 * X[:, 1])[:, None]


def test_holdout_selection_fixes_the_over_fit_of_the_gp_noise():
    """Noise-free data: the GP evidence gives σ_n²/σ_f² ≈ the floor; a model of few
    random features with that ratio fits the training paths and errs between them.
    holdout= chooses (ℓ factor, ratio) on held-out paths: the chosen pair is the
    table's minimum, its table entry equals an independent dense solve, and the
    on-line model it gives is better on new paths than the GP's raw values."""
    pytest.importorskip("scipy")
    X, Y = _trajectories(40, seed=2)
    Xn, Yn = _trajectories(20, seed=3)
    sel = SSGPR(2, 1, n_features=40, linear=True, seed=0)
    sel.fit_hyperparameters(X, Y, holdout=0.25, block=100, n_subsample=150, max_iter=60,
                            min_noise=1e-10, seed=0)
    g = sel.hyperparameter_fit["groups"][0]
    best = min(g["holdout_nmse"], key=lambda t: t[2])
    assert (g["scale"], g["ratio"]) == (best[0], best[1])
    sf2 = sel.params["signal_var"][0]
    assert g["gp_ratio"] < 1e-6  # the evidence of noise-free data: ≈ the floor
    raw = SSGPR(2, 1, n_features=40, linear=True, seed=0, signal_var=sf2,
                length_scales=sel.length_scales[0] / g["scale"], noise_var=g["gp_ratio"] * sf2)
    assert np.isclose(sel.params["noise_var"][0], g["ratio"] * sel.params["signal_var"][0])
    # independent check of the chosen entry: the same blocks, np.linalg.solve
    from rlwpr.ssgpr import _holdout_blocks

    tr, va = _holdout_blocks(len(X), 100, 10000, 0.25, np.random.default_rng(1))
    Z = _Z(sel, X)
    W = np.linalg.solve(Z[tr].T @ Z[tr] + g["ratio"] * np.eye(sel.n_basis), Z[tr].T @ Y[tr])
    assert np.isclose(((Z[va] @ W - Y[va]) ** 2).mean() / Y[va].var(), best[2], rtol=1e-6)
    errs = []
    for m in (raw, sel):
        m.partial_fit(X, Y)
        errs.append(((m.predict(Xn) - Yn) ** 2).mean() / Yn.var())
    assert errs[1] < 0.7 * errs[0], errs
    before = state_snapshot(sel)
    for bad, match in [({"holdout": 1.0}, "holdout"), ({"holdout": True}, "holdout"),
                       ({"holdout": 0.2, "block": 0}, "block"),
                       ({"holdout": 0.2, "block": 3000}, "two blocks"),
                       ({"blas_threads": 0}, "blas_threads")]:
        with pytest.raises(ValueError, match=match):
            sel.fit_hyperparameters(X, Y, **bad)
    assert_same_state(before, state_snapshot(sel))


def test_sklearn_wrapper_linear_and_holdout():
    pytest.importorskip("sklearn")
    from rlwpr import SSGPRRegressor

    X, Y = _trajectories(8, seed=4)
    est = SSGPRRegressor(n_features=20, linear=True, holdout=0.25, n_subsample=100).fit(X, Y)
    assert est.model_.n_basis == 2 * 20 + 2 + 1
    assert "scale" in est.model_.hyperparameter_fit["groups"][0]
    with pytest.raises(ValueError, match="two blocks"):
        SSGPRRegressor(n_features=20, holdout=0.25).fit(X[:500], Y[:500])


def test_orthogonal_features_are_orthogonal_and_estimate_the_kernel_better():
    ell = np.array([0.5, 1.0, 2.0, 1.5])
    m = SSGPR(4, 1, n_features=10, length_scales=ell, orthogonal=True, seed=3)
    E = m._Om[0] * ell  # back to the unit-length-scale space
    for k0 in (0, 4):  # blocks of n_in rows: mutually orthogonal, χ(4) norms
        B = E[k0:k0 + 4]
        G = B @ B.T
        assert np.abs(G - np.diag(np.diag(G))).max() < 1e-12
    assert E.shape == (10, 4) and np.all(np.linalg.norm(E, axis=1) > 0)
    big = SSGPR(4, 1, n_features=4000, orthogonal=True, seed=0)._Om[0]
    assert abs(big.var() - 1.0) < 0.05 and abs(big.mean()) < 0.02  # rows still N(0, I)
    rng = np.random.default_rng(0)
    X = rng.normal(size=(40, 4)) * 0.7
    K_true = np.exp(-0.5 * ((X[:, None] - X[None]) ** 2).sum(-1))
    err = {}
    for orth in (False, True):
        e = []
        for sd in range(20):
            g = SSGPR(4, 1, n_features=8, orthogonal=orth, seed=sd)
            Z = _Z(g, X)
            e.append(((Z @ Z.T - K_true) ** 2).mean())
        err[orth] = np.mean(e)
    assert err[True] < 0.8 * err[False], err
    with pytest.raises(ValueError, match="orthogonal"):
        SSGPR(3, 2, orthogonal="yes")
