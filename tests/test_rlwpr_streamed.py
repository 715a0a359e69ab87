"""RLWPR streamed with update() and its defaults (docs/algorithm/rlwpr.md §1, §2, §6):
the warm-up that estimates the norms, the scale-free start of P_rec, the two-input
autoregressive systems, and input history (§1b)."""

from __future__ import annotations

import os
import tempfile

import numpy as np
import pytest

from rlwpr import LWPR, RLWPR
from rlwpr import io as rio
from rlwpr.fuzzy import tsk_predict_sequence
from rlwpr.problems.dynamic import ar_sequences, nmse, smooth_inputs, stream


def _free(model, seqs):
    return np.concatenate([model.predict_sequence(X) for X, _ in seqs])


def _lwpr(seqs, test, passes, **kw):
    X = np.concatenate([s[0] for s in seqs])
    Y = np.concatenate([s[1] for s in seqs])
    m = LWPR(2, 1, init_D=10.0, w_gen=0.2, **kw).fit(X, Y, epochs=passes)
    return nmse(m.predict(np.concatenate([s[0] for s in test])),
                np.concatenate([s[1] for s in test]))


def test_warmup_is_a_stream_with_the_first_samples_norms():
    """The first norm_warmup samples are held back; then the network is exactly the one
    given those samples' standard deviations as norms and streamed from the start."""
    seqs = ar_sequences("ar2", 4, length=150, seed=5)
    W = 200  # ends inside the second trajectory
    a = RLWPR(2, 1, init_D=10.0, w_gen=0.2, norm_warmup=W)
    preds = []
    for X, Y in seqs:
        a.reset()
        for i in range(len(X)):
            preds.append(a.update(X[i], Y[i]).copy())
            if len(preds) < W:
                assert a.warming_up and a.num_rfs == [0]
    assert not a.warming_up
    Xw = np.concatenate([s[0] for s in seqs])[:W]
    Yw = np.concatenate([s[1] for s in seqs])[:W]
    b = RLWPR(2, 1, init_D=10.0, w_gen=0.2, norm_warmup=0, norm_in=list(Xw.std(0)),
              norm_out=list(Yw.std(0)))
    stream(b, seqs, 1)
    np.testing.assert_array_equal(a.norm_in, b.norm_in)
    assert a.num_rfs == b.num_rfs
    np.testing.assert_allclose(_free(a, seqs[:1]), _free(b, seqs[:1]), rtol=0, atol=1e-12)
    assert np.all(np.asarray(preds[:W - 1]) == 0.0)  # the empty network while held back


def test_warmup_off_fit_and_bad_input():
    seqs = ar_sequences("ar2", 2, length=100, seed=6)
    a = stream(RLWPR(2, 1, norm_warmup=0), seqs, 1)  # norms of 1, learns at once
    np.testing.assert_array_equal(a.norm_in, [1.0, 1.0])
    assert sum(a.num_rfs) > 0
    b = RLWPR(2, 1)
    b.update(seqs[0][0][0], seqs[0][1][0])
    with pytest.raises(ValueError):
        b.update([np.nan, 0.0], [0.0])
    assert b.warming_up
    b.fit(seqs)  # fit after a streamed start: the held-back sample is learned first
    assert not b.warming_up and sum(b.num_rfs) > 0
    c = RLWPR(2, 1)
    for i in range(10):
        c.update(seqs[0][0][i], seqs[0][1][i])
    c.end_warmup()
    assert not c.warming_up and sum(c.num_rfs) > 0


def test_recurrent_prior_is_scale_free():
    """One wide fixed RF on a linear AR system: β_rec is the same with norm_out 10× off
    (P_rec starts at p0 relative to the RF's first recurrent input's power)."""
    rng = np.random.default_rng(0)
    seqs = []
    for _ in range(20):
        x = smooth_inputs(rng, 200, 2)
        y = np.zeros(200)
        for n in range(200):
            y[n] = 0.5 * x[n, 0] - 0.3 * x[n, 1] + 0.7 * (y[n - 1] if n else 0.0)
        seqs.append((x, y[:, None]))
    sd = float(np.concatenate([s[1] for s in seqs]).std())
    betas = []
    for no in (sd, 10 * sd, 0.1 * sd):
        m = RLWPR(2, 1, init_D=1e-3, update_D=False, norm_in=[0.6, 0.6], norm_out=[no],
                  norm_warmup=0, gate_margin=None)
        stream(m, seqs, 2)
        assert m.num_rfs == [1]
        betas.append(float(m.receptive_fields()["beta_rec"][0, 0]))
    assert max(betas) - min(betas) < 0.02, betas
    assert abs(betas[0] - 0.7) < 0.05, betas


def test_recurrence_is_scale_free_with_a_fixed_metric():
    """With the receptive fields fixed (update_D=False, init_D scaled with norm_in² so they
    are the same in data units), the streamed recurrence on the held-out AR system gives
    the same network whatever the norms (σ, 10σ, 0.1σ of inputs and output) and whatever
    LWPR's init_S2: the residualisation Γ takes part only once an RF is mature
    (docs/algorithm/rlwpr.md §2). Before, Γ's only bound early on was init_S2 = 1e-10 in
    normalised units: 0.1σ was 2.2× worse than σ, and init_S2 = 1e-30 learned nothing."""
    train, test = ar_sequences("ar2_heldout", 20, seed=1), ar_sequences("ar2_heldout", 6, seed=2)
    X = np.concatenate([s[0] for s in train])
    Y = np.concatenate([s[1] for s in train])
    Yte = np.concatenate([s[1] for s in test])
    res = []
    for c, s2 in ((1.0, 1e-10), (10.0, 1e-10), (0.1, 1e-10), (0.1, 1e-30)):
        r = stream(RLWPR(2, 1, init_D=10.0 * c * c, w_gen=0.2, update_D=False, init_S2=s2,
                         norm_in=list(c * X.std(0)), norm_out=list(c * Y.std(0))), train, 2)
        res.append(nmse(_free(r, test), Yte))
    assert max(res) <= 1.05 * min(res), res
    assert max(res) * 3.0 <= _lwpr(train, test, 2, update_D=False), res


@pytest.mark.parametrize("system", ["ar2", "ar2_heldout"])
def test_streamed_defaults_beat_lwpr_3x(system):
    """Streamed update() with defaults (init_D 10, w_gen 0.2 as the issue): free-running
    test nMSE at least 3× below LWPR's (fit on shuffled samples), small sizes."""
    train, test = ar_sequences(system, 20, seed=1), ar_sequences(system, 6, seed=2)
    r = stream(RLWPR(2, 1, init_D=10.0, w_gen=0.2), train, 2)
    e_r = nmse(_free(r, test), np.concatenate([s[1] for s in test]))
    e_l = _lwpr(train, test, 2)
    assert e_r * 3.0 <= e_l, (e_r, e_l)


@pytest.mark.slow
@pytest.mark.parametrize("system", ["ar2", "ar2_heldout"])
def test_streamed_defaults_full_size(system):
    """The issue's sizes: 60 trajectories of 400 samples, 3 passes; streamed and fit,
    norms None and the data's std (the same init_D: a streamed network estimates its
    norms ≈ the std, so the RFs are the same), all ≥ 3× below LWPR; streamed with
    defaults within 2× of fit (measured: 1.1× and 1.1×, docs/rlwpr-e1.md §10)."""
    train, test = ar_sequences(system, 60, seed=1), ar_sequences(system, 20, seed=2)
    Yte = np.concatenate([s[1] for s in test])
    X = np.concatenate([s[0] for s in train])
    Y = np.concatenate([s[1] for s in train])
    e_l = _lwpr(train, test, 3)
    res = [nmse(_free(stream(RLWPR(2, 1, init_D=10.0, w_gen=0.2), train, 3), test), Yte),
           nmse(_free(stream(RLWPR(2, 1, init_D=10.0, w_gen=0.2, norm_in=list(X.std(0)),
                                    norm_out=list(Y.std(0))), train, 3), test), Yte),
           nmse(_free(RLWPR(2, 1, init_D=10.0, w_gen=0.2).fit(train, epochs=3), test), Yte)]
    assert max(res) * 3.0 <= e_l, (res, e_l)
    assert max(res[0], res[2]) <= 2.0 * min(res[0], res[2]), res


def _derivative_system(n, seed):
    """y depends on the input's rate: no function of x(n) and past outputs alone fits it."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x = smooth_inputs(rng, 300, 2)
        d = np.vstack([[0.0, 0.0], np.diff(x, axis=0)])
        out.append((x, (np.sin(2 * x[:, 0]) + 20.0 * d[:, 1] * (1 + 0.5 * x[:, 0]))[:, None]))
    return out


def test_input_history_learns_a_rate_and_is_consistent():
    train, test = _derivative_system(16, 1), _derivative_system(4, 2)
    Yte = np.concatenate([s[1] for s in test])
    plain = RLWPR(2, 1, init_D=10.0, w_gen=0.2).fit(train, epochs=2)
    hist = RLWPR(2, 1, init_D=10.0, w_gen=0.2, input_history=[1]).fit(train, epochs=2)
    assert hist.n_in == 3 and hist.n_in_raw == 2 and hist.input_history == (1,)
    e_plain, e_hist = nmse(_free(plain, test), Yte), nmse(_free(hist, test), Yte)
    assert e_hist * 20 < e_plain, (e_hist, e_plain)
    X = test[0][0]
    P = hist.predict_sequence(X)
    # stepping with predict_one / update gives the same as the sequence
    hist.reset()
    one = np.array([hist.predict_one(x).copy() for x in X])
    np.testing.assert_allclose(one, P, rtol=0, atol=1e-12)
    # the network's inputs: x and its differences; the rules reproduce the network
    Xa = hist.with_input_history(X)
    np.testing.assert_allclose(Xa[1:, 2], np.diff(X[:, 1]))
    assert Xa[0, 2] == 0.0
    rules = hist.rules()
    np.testing.assert_allclose(np.asarray(tsk_predict_sequence(rules, Xa)).reshape(P.shape),
                               P, rtol=0, atol=1e-9)
    # save / load
    with tempfile.TemporaryDirectory() as d:
        f = os.path.join(d, "h.npz")
        hist.save(f)
        back = rio.load(f)
    assert back.input_history == (1,) and back.n_in_raw == 2
    np.testing.assert_array_equal(back.predict_sequence(X), P)


def test_input_history_bad_input_changes_nothing():
    m = RLWPR(2, 1, input_history=[0], norm_warmup=0)
    with pytest.raises(ValueError, match="input_history"):
        RLWPR(2, 1, input_history=[2])
    with pytest.raises(ValueError):
        RLWPR(2, 1, input_history=[0, 0])
    m.update([0.1, 0.2], [0.3])
    prev = m._xprev.copy()
    S = m._S.copy()
    for bad in ([0.1, 0.2, 0.3], [np.nan, 0.0]):
        with pytest.raises(ValueError):
            m.update(bad, [0.0])
        with pytest.raises(ValueError):
            m.predict_one(bad)
    with pytest.raises(ValueError):
        m.update([0.1, 0.2], [np.inf])
    np.testing.assert_array_equal(m._xprev, prev)
    np.testing.assert_array_equal(m._S, S)


def test_input_history_network_with_many_rfs_round_trips():
    """The loader's trial predictions take the caller's inputs (n_in_raw), not n_in."""
    train = _derivative_system(4, 3)
    m = RLWPR(2, 1, init_D=10.0, w_gen=0.2, input_history=[0, 1]).fit(train)
    assert m.num_rfs[0] > 4
    with tempfile.TemporaryDirectory() as d:
        f = os.path.join(d, "m.npz")
        m.save(f)
        back = rio.load(f)
    np.testing.assert_array_equal(back.predict_sequence(train[0][0]),
                                  m.predict_sequence(train[0][0]))
