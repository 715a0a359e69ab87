"""SSGPR blocks of samples (``update(X, Y)``): the state of k single updates, to rounding,
against the dense recursion and the single-sample path; predictions of the model before
the block; bad input changes nothing."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import assert_same_state, state_snapshot
from rlwpr import SSGPR
from rlwpr import _ssgpr_kernels as K


def _data(n, seed=0, d=3):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, d))
    Y = np.column_stack([np.sin(X[:, 0]) + 0.1 * rng.normal(size=n), X[:, 1] * X[:, 2]])
    return X, Y


def _pair(**kw):
    p = dict(n_features=25, length_scales=[1.0, 2.0, 0.5], noise_var=0.1, seed=3, **kw)
    return SSGPR(3, 2, **p), SSGPR(3, 2, **p)


@pytest.mark.parametrize("lam", [1.0, 0.995])
@pytest.mark.parametrize("kw", [{}, {"linear": True}, {"orthogonal": True},
                                {"length_scales": np.ones((2, 3))}])
@pytest.mark.parametrize("k", [1, 2, 7, 10, 33])
def test_blocks_equal_single_updates(lam, kw, k):
    X, Y = _data(400)
    kw = {"length_scales": [1.0, 2.0, 0.5], **kw}
    one, blk = (SSGPR(3, 2, n_features=25, noise_var=0.1, seed=3, forgetting=lam, **kw)
                for _ in range(2))
    single = np.array([one.update(x, y) for x, y in zip(X, Y, strict=True)])
    before = []
    for i in range(0, len(X), k):
        before.append(blk.predict(X[i:i + k]))
        P = blk.update(X[i:i + k], Y[i:i + k])
        assert np.array_equal(P, before[-1])  # the model's answers before the block
    assert blk.n_data == one.n_data == len(X)
    assert np.array_equal(blk._st, one._st)
    assert np.array_equal(blk._B, one._B)  # the same operations
    scale = np.abs(one._Rp).max()
    assert np.abs(blk._Rp - one._Rp).max() <= 1e-13 * scale  # up to fused multiply-adds
    assert np.abs(blk._W - one._W).max() <= 1e-10 * np.abs(one._W).max()
    Q = _data(50, seed=9)[0]
    np.testing.assert_allclose(blk.predict(Q), one.predict(Q), rtol=0, atol=1e-10)
    if k == 1:  # blocks of one sample predict as the single updates did
        np.testing.assert_allclose(np.vstack(before), single, rtol=0, atol=1e-10)


def test_blocks_match_the_dense_posterior_and_mix_with_single_updates():
    X, Y = _data(300)
    m, _ = _pair()
    m.update(X[:100], Y[:100])
    for i in range(100, 150):  # single updates in between invalidate the carried R⁻ᵀB
        m.update(X[i], Y[i])
    m.update(X[150:], Y[150:])
    Z = np.empty((len(X), m.n_basis))
    z = np.empty(m.n_basis)
    for i, x in enumerate(X):
        K.features(m._Om[0], x, z)
        Z[i] = z
    A = 0.1 * np.eye(m.n_basis) + Z.T @ Z
    W = np.linalg.solve(A, Z.T @ Y)
    R = K.dense_from_packed(m._Rp[0], m.n_basis)
    assert np.abs(R.T @ R - A).max() < 1e-12 * np.abs(A).max()
    assert np.abs(m._W[0] - W).max() < 1e-9 * np.abs(W).max()


def test_bad_blocks_change_nothing():
    X, Y = _data(50)
    m, _ = _pair()
    m.update(X[:20], Y[:20])
    before = state_snapshot(m)
    bad_rows = Y[20:30].copy()
    bad_rows[3, 1] = np.nan
    for args, exc in [((X[20:30], bad_rows), ValueError),
                      ((X[20:30], Y[20:29]), ValueError),
                      ((X[20:30, :2], Y[20:30]), ValueError),
                      ((X[20:30], Y[20:30], np.zeros(2)), ValueError),
                      ((X[20:30].astype(object), Y[20:30]), TypeError)]:
        with pytest.raises(exc):
            m.update(*args)
    after = state_snapshot(m)
    after.pop("_bws", None)
    before.pop("_bws", None)
    assert_same_state(before, after)
