"""RLWPR's input history at a lag L (``history_lag``, docs/algorithm/rlwpr.md §1b): the
network inputs x_i(n) − x_i(n−L), batch against streamed, across resets and sequences,
saved and loaded, pickled, validated; and ``rlwpr train`` choosing L from a log's rate."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from rlwpr import RLWPR, load
from rlwpr import _layout as L
from rlwpr.commands.rules import default_names
from rlwpr.experiments import e1


def _traj(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n)
    X = np.column_stack([np.sin(2 * np.pi * (t + rng.uniform())),
                         np.cos(3 * t + rng.uniform()) + 0.01 * rng.standard_normal(n)])
    Y = (X[:, :1] ** 2 + 0.5 * np.gradient(X[:, 1:], t, axis=0) / 10)
    return X, Y


def _reference(X: np.ndarray, taps: list[int], lag: int) -> np.ndarray:
    """x_i(n) − x_i(n − lag), x_i(k) = x_i(0) for k < 0: a loop over samples."""
    D = np.zeros((len(X), len(taps)))
    for n in range(len(X)):
        for k, i in enumerate(taps):
            D[n, k] = X[n, i] - X[max(n - lag, 0), i]
    return np.hstack([X, D])


def _same_learning(a: RLWPR, b: RLWPR) -> None:
    """The same RFs learned to the bit (every RF field but F_LAST, the step counter at
    which each RF's recurrent state last advanced, counted from another origin by
    learn_sequence than by update), and so the same predictions."""
    Fa, Fb = a._state()["F"], b._state()["F"]
    assert Fa.shape == Fb.shape and Fa.shape[1] > 1
    keep = np.arange(Fa.shape[2]) != L.F_LAST
    np.testing.assert_array_equal(Fa[..., keep], Fb[..., keep])
    np.testing.assert_array_equal(a._state()["G"], b._state()["G"])


def _model(lag: int | None = None, **kw) -> RLWPR:
    p = dict(input_history=[1], init_D=5.0, w_gen=0.3, norm_in=[1.0, 1.0, 0.1],
             norm_out=[1.0], norm_warmup=0, **kw)
    if lag is not None:
        p["history_lag"] = lag
    return RLWPR(2, 1, **p)


@pytest.mark.parametrize("lag", [1, 3, 7, 40])
def test_with_input_history_is_the_lagged_difference(lag):
    X, _ = _traj(30, 0)
    m = RLWPR(2, 1, input_history=[0, 1], history_lag=lag)
    np.testing.assert_array_equal(m.with_input_history(X), _reference(X, [0, 1], lag))
    assert m.history_lag == lag and m.params["history_lag"] == lag


def test_lag_one_is_the_one_step_difference_bit_for_bit():
    """history_lag=1 (the default) gives what the one-step rule gave: np.diff, 0 first."""
    X, Y = _traj(50, 1)
    old = np.hstack([X, np.vstack([np.zeros((1, 1)), np.diff(X[:, 1:], axis=0)])])
    assert np.array_equal(RLWPR(2, 1, input_history=[1]).with_input_history(X), old)
    a, b = _model(), _model(1)
    assert a.history_lag == 1
    a.learn_sequence(X, Y)
    for x, y in zip(X, Y, strict=True):
        b.update(x, y)
    _same_learning(a, b)


@pytest.mark.parametrize("lag", [1, 4, 25])
def test_streamed_equals_batch_across_resets(lag):
    """update() step by step with reset() between trajectories learns exactly what
    learn_sequence learns from with_input_history's rows; predict_one after a reset
    equals predict_sequence."""
    (X1, Y1), (X2, Y2) = _traj(60, 2), _traj(45, 3)
    a, b = _model(lag), _model(lag)
    for X, Y in ((X1, Y1), (X2, Y2)):
        a.learn_sequence(X, Y)
        b.reset()
        for x, y in zip(X, Y, strict=True):
            b.update(x, y)
    _same_learning(a, b)
    P = a.predict_sequence(X2)
    b.reset()
    np.testing.assert_array_equal(np.vstack([b.predict_one(x) for x in X2]), P)
    # the box of the learned network inputs holds the lagged differences
    Xn = np.vstack([a.with_input_history(X1), a.with_input_history(X2)])
    np.testing.assert_array_equal(a.input_box[0], Xn.min(0))
    np.testing.assert_array_equal(a.input_box[1], Xn.max(0))


@pytest.mark.parametrize("lag", [1, 5, 80])
def test_predict_sequence_leaves_the_stream_at_its_end(lag):
    """After predict_sequence(X1), predict_one continues as if X1 had been streamed: the
    ring of the last L inputs (also when X1 is shorter than L)."""
    X1, Y1 = _traj(50, 4)
    X2, _ = _traj(30, 5)
    m = _model(lag, gate_margin=None)
    m.learn_sequence(X1, Y1)
    whole = m.predict_sequence(np.vstack([X1, X2]))
    m.predict_sequence(X1)
    np.testing.assert_array_equal(np.vstack([m.predict_one(x) for x in X2]), whole[50:])
    # and advance=False looks without moving the ring
    m.predict_sequence(X1)
    ahead = m.predict_one(X2[0], advance=False)
    np.testing.assert_array_equal(m.predict_one(X2[0]), ahead)


def test_fit_over_sequences_sees_the_lag():
    """fit() in trajectory order is learn_sequence per trajectory: the lag reaches it, and a
    different lag learns differently."""
    seqs = [_traj(40, s) for s in (6, 7, 8)]
    fits = {}
    for lag in (1, 6):
        f = _model(lag, gate_margin=None).fit(seqs, shuffle=False)
        g = _model(lag, gate_margin=None)
        for X, Y in seqs:
            g.learn_sequence(X, Y)
        np.testing.assert_array_equal(f._state()["F"], g._state()["F"])
        fits[lag] = f.predict_sequence(seqs[0][0])
    assert not np.array_equal(fits[1], fits[6])


def test_save_load_round_trip_and_an_old_file(tmp_path):
    seqs = [_traj(40, s) for s in (9, 10)]
    m = _model(6).fit(seqs)
    m.save(tmp_path / "m.npz")
    back = load(tmp_path / "m.npz")
    assert back.history_lag == 6
    np.testing.assert_array_equal(back.predict_sequence(seqs[0][0]),
                                  m.predict_sequence(seqs[0][0]))

    def rewrite(src, dst, edit):
        """A copy of the model file src with its header's parameters edited."""
        with np.load(src) as z:
            arrays = {k: z[k] for k in z.files}
        header = json.loads(str(arrays["header"]))
        edit(header["params"])
        arrays["header"] = np.array(json.dumps(header))
        np.savez_compressed(dst, **arrays)

    one = _model(1).fit(seqs)
    one.save(tmp_path / "one.npz")
    rewrite(tmp_path / "one.npz", tmp_path / "old.npz", lambda p: p.pop("history_lag"))
    old = load(tmp_path / "old.npz")  # written before history_lag: the one-step history
    assert old.history_lag == 1
    np.testing.assert_array_equal(old.predict_sequence(seqs[1][0]),
                                  one.predict_sequence(seqs[1][0]))
    for bad in (0, -2, 2.5, True, "3", 10**9):
        rewrite(tmp_path / "m.npz", tmp_path / "bad.npz",
                lambda p, bad=bad: p.__setitem__("history_lag", bad))
        with pytest.raises(ValueError, match="history_lag"):
            load(tmp_path / "bad.npz")


@pytest.mark.parametrize("bad", [0, -1, 2.0, True, np.bool_(True), "2", None, 10**6])
def test_bad_lag_is_refused(bad):
    with pytest.raises((ValueError, TypeError), match="history_lag"):
        RLWPR(2, 1, input_history=[1], history_lag=bad)


def test_pickle_keeps_the_ring_and_an_old_pickle_is_lag_one():
    X, Y = _traj(40, 11)
    m = _model(5)
    m.learn_sequence(X, Y)
    m.reset()
    for x in X[:12]:
        m.predict_one(x)
    c = pickle.loads(pickle.dumps(m))
    assert c.history_lag == 5
    np.testing.assert_array_equal(np.vstack([c.predict_one(x) for x in X[12:]]),
                                  np.vstack([m.predict_one(x) for x in X[12:]]))
    # a pickle of the one-step version: no _lag / _xpos, _xprev the one previous input
    one = _model(1)
    one.learn_sequence(X, Y)
    one.reset()
    one.predict_one(X[0])
    st = one.__getstate__()
    for k in ("_lag", "_xpos"):
        del st[k]
    st["_xprev"] = st["_xprev"][0].copy()
    del st["_params"]["history_lag"]
    old = RLWPR.__new__(RLWPR)
    old.__setstate__(st)
    assert old.history_lag == 1 and old.params["history_lag"] == 1
    np.testing.assert_array_equal(np.vstack([old.predict_one(x) for x in X[1:]]),
                                  np.vstack([one.predict_one(x) for x in X[1:]]))


def test_rules_labels_say_the_lag():
    lag1 = RLWPR(14, 7, input_history=list(range(7, 14)))
    names, units, _, _ = default_names(lag1)
    assert names[14] == "Δqd1" and units[14] == "rad/s per sample"
    lag10 = RLWPR(14, 7, input_history=list(range(7, 14)), history_lag=10)
    names, units, _, _ = default_names(lag10)
    assert names[14] == "Δ10qd1" and units[14] == "rad/s per 10 samples"
    assert len(names) == lag10.n_in


def test_the_rate_rule():
    """max(1, round(span · rate)); the measured default span gives 1 at every rate."""
    for rate in (None, 50.0, 100.0, 103.0, 1000.0, 8000.0):
        assert e1.history_lag(rate) == 1
    assert e1.history_lag(1000.0, span_s=0.01) == 10
    assert e1.history_lag(103.0, span_s=0.01) == 1
    assert e1.history_lag(100.0, span_s=0.025) == 2  # round half to even
    assert e1.history_lag(1000.0, span_s=1e-4) == 1
    assert e1.history_lag(None, span_s=0.01) == 1


@pytest.mark.parametrize("span", [None, 0.01])
def test_rlwpr_train_sets_the_lag_from_the_logs_rate(tmp_path, capsys, monkeypatch, span):
    """On an imported 1 kHz log ``rlwpr train --model rlwpr --inputs q,qd`` chooses
    history_lag from the sample rate (e1.history_lag: 1 with the measured span, 10 with
    a 10 ms one), says so and stores it; ``--param history_lag=N`` overrides it; a bad
    N is one line on stderr, exit 2."""
    if span is not None:
        monkeypatch.setattr(e1, "HISTORY_SPAN_S", span)
    pytest.importorskip("pinocchio")
    pytest.importorskip("scipy")
    from rlwpr.cli import main
    from rlwpr.data import load_dataset
    from rlwpr.data.synthetic import synthetic_log, write_csv

    write_csv(tmp_path / "arm.csv", synthetic_log(0.4, 1000.0, seed=3, n_trajectories=3))
    data = tmp_path / "arm.npz"
    assert main(["import", str(tmp_path / "arm.csv"), "--out", str(data), "--test", "0.3",
                 "--quiet"]) == 0
    rate = load_dataset(data).generation["sample_rate_hz"]
    assert abs(rate - 1000.0) < 5.0
    want = e1.history_lag(rate)
    assert want == (1 if span is None else 10)
    capsys.readouterr()
    assert main(["train", str(data), "--model", "rlwpr", "--inputs", "q,qd",
                 "--presentations", "300", "--out", str(tmp_path / "m.npz")]) == 0
    line = capsys.readouterr().out
    assert f"history_lag {want} at {rate:.4g} Hz" in line, line
    m = load(tmp_path / "m.npz")
    assert m.history_lag == want and m.input_history == tuple(range(7, 14))
    assert main(["train", str(data), "--model", "rlwpr", "--inputs", "q,qd", "--quiet",
                 "--presentations", "300", "--param", "history_lag=7",
                 "--out", str(tmp_path / "m7.npz")]) == 0
    assert load(tmp_path / "m7.npz").history_lag == 7
    capsys.readouterr()
    assert main(["train", str(data), "--model", "rlwpr", "--inputs", "q,qd", "--quiet",
                 "--param", "history_lag=0", "--out", str(tmp_path / "bad.npz")]) == 2
    err = capsys.readouterr().err
    assert "history_lag" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "bad.npz").exists()
