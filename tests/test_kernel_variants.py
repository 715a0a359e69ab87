"""The plain variants of the update and prediction steps (docs/architecture.md, "Where the
microseconds go", sixth round): for a network with neither recurrence nor neighbour
search, numba compiles ``_update_output`` and ``_predict_output`` with ``full=None``,
without those branches. The two variants must give the same state and predictions bit
for bit, and the kernels must pick the plain one only where it applies."""

from __future__ import annotations

import numpy as np

import rlwpr._kernels as K
from rlwpr import LWPR, RFWR, RLWPR
from rlwpr._kernels.predict import _predict_output
from rlwpr._kernels.update import _update_output
from rlwpr._layout import S_N_UPDATES


def _trained(cls, n=2, seed=0, **kw):
    m = cls(n, 1, init_D=20.0, w_gen=0.3, **kw)
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (600, n))
    Y = np.sin(3 * X[:, :1]) + X[:, 1:2] ** 2 + rng.normal(0, 0.05, (600, 1))
    for x, y in zip(X[:400], Y[:400], strict=True):
        m.update(x, y)
    return m, X[400:], Y[400:]


def _state(m):
    return [a.copy() for a in (m._F, m._G, m._S, m._prm, m._lay, m._ws)]


def _step(st, m, x, y, full):
    """One update of output 0 through _update_output, normalised as K.update does."""
    xn = x / m.norm_in
    return _update_output(*st, 0, xn, y[0] / float(m.norm_out[0]), full)


def test_plain_and_full_update_steps_agree_bit_for_bit():
    for cls in (LWPR, RFWR):
        m, X, Y = _trained(cls)
        a, b = _state(m), _state(m)
        for x, y in zip(X, Y, strict=True):
            assert _step(a, m, x, y, True) == _step(b, m, x, y, None)
        for u, v in zip(a[:3], b[:3], strict=True):  # F, G, S (the workspace is scratch)
            assert np.array_equal(u, v)
        assert a[2][0, S_N_UPDATES] > m._S[0, S_N_UPDATES]  # it learned


def test_plain_and_full_prediction_steps_agree_bit_for_bit():
    m, X, _ = _trained(LWPR)
    st = _state(m)
    active = 0
    for x in X:
        xn = x / m.norm_in
        full = _predict_output(*st, 0, xn, 0.001, False, 0, True, True)
        plain = _predict_output(*st, 0, xn, 0.001, False, 0, True, None)
        assert full[0] == plain[0] and full[2] == plain[2]
        active += full[2] > 0.0
    assert active > 0.9 * len(X)


def test_the_update_runs_the_full_step_where_the_plain_one_does_not_apply():
    """K.update of an LWPR with neighbour search, and of an RLWPR, is the full step:
    the state equals a copy stepped with full=True, and differs from one stepped with
    the plain variant (which skips the search's links and the recurrent state: the
    check can fail)."""
    for m in (LWPR(2, 1, init_D=20.0, w_gen=0.3, lookup="neighbours"),
              RLWPR(2, 1, init_D=20.0, w_gen=0.3, norm_in=[1.0, 1.0], norm_out=[1.0])):
        rng = np.random.default_rng(1)
        X = rng.uniform(-1, 1, (300, 2))
        Y = np.sin(3 * X[:, :1]) + X[:, 1:2]
        m._grow(256)  # room for every RF of the stream: the copies keep their arrays
        a, b = _state(m), _state(m)
        out = np.empty(1)
        for x, y in zip(X, Y, strict=True):
            r = K.update(m._F, m._G, m._S, m._prm, m._lay, m._ws, x, y, out)
            assert 0 <= r < m._F.shape[1]
            assert _step(a, m, x, y, True) * float(m.norm_out[0]) == out[0]
            _step(b, m, x, y, None)
        assert all(np.array_equal(u, v) for u, v in zip((m._F, m._G, m._S), a[:3], strict=True))
        assert not all(np.array_equal(u, v) for u, v in zip(a[:3], b[:3], strict=True))
