"""Threads contract (docs/robustness.md) for SSGPR and LWPR(linear=True), and the refused
update of a linear model that changes nothing.

Each read taken while another thread updates must be the answer of one state the model
went through: the states' answers are recorded first by replaying the same updates in
one thread, and every concurrent read is looked up among them (bit for bit).
"""

from __future__ import annotations

import pickle
import threading

import numpy as np
import pytest

from rlwpr import LWPR, SSGPR
from rlwpr.io import load
from test_faults import _run_threads as _run


def _data(n, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 2))
    Y = np.column_stack([np.sin(3 * X[:, 0]) * X[:, 1], 0.5 * X[:, 0] + np.cos(2 * X[:, 1])])
    return X, Y


def _ssgpr():
    return SSGPR(2, 2, n_features=60, length_scales=0.5, noise_var=0.01, linear=True)


def _linear():
    return LWPR(2, 2, init_D=30.0, init_alpha=100.0, w_gen=0.2, linear=True)


MAKERS = {"SSGPR": _ssgpr, "LWPR linear": _linear}
P = np.random.default_rng(7).uniform(-1, 1, (8, 2))


def _trained(name, n=300):
    m = MAKERS[name]()
    X, Y = _data(n, seed=1)
    for x, y in zip(X, Y, strict=True):
        m.update(x, y)
    return m


def _writer(m, X, Y, ready, stop):
    """A thread body: once ``ready`` lets it (a Barrier or an Event), update m with every
    row of (X, Y), then set ``stop``."""
    def f():
        ready.wait(30)
        try:
            for x, y in zip(X, Y, strict=True):
                m.update(x, y)
        finally:
            stop.set()
    return f


def _state_answers(name, X, Y, start):
    """The predictions at the probes P after each of the updates (X, Y), from ``start``
    updates on (t = 0: before the first), computed in one thread: a batch prediction and
    single ones (they may differ in rounding), each (T+1, len(P), n_out)."""
    m = _trained(name, start)
    batch, single = [], []
    for t in range(len(X) + 1):
        if t:
            m.update(X[t - 1], Y[t - 1])
        batch.append(m.predict(P))
        single.append([m.predict(p) for p in P])
    return np.array(batch), np.array(single)


@pytest.mark.parametrize("name", list(MAKERS))
def test_reads_from_threads_equal_one_thread(name):
    m = _trained(name)
    Q = np.random.default_rng(2).uniform(-1, 1, (400, 2))
    ref = np.array([m.predict(q) for q in Q])
    ref_b = m.predict(Q)
    var = name == "SSGPR"
    ref_v = np.array([m.predict(q, return_var=True)[1] for q in Q]) if var else None
    bad = []

    def f():
        for k, q in enumerate(Q):
            if not np.array_equal(m.predict(q), ref[k]):
                bad.append("single")
            if var and not np.array_equal(m.predict(q, return_var=True)[1], ref_v[k]):
                bad.append("var")
            if k % 50 == 0 and not np.array_equal(m.predict(Q), ref_b):
                bad.append("batch")

    _run([f] * 4)
    assert not bad, f"{len(bad)} wrong reads: {sorted(set(bad))}"


@pytest.mark.parametrize("name", list(MAKERS))
def test_reads_during_updates_are_states_of_the_model(name):
    start, T = 300, 300
    X, Y = _data(T, seed=3)
    batch, single = _state_answers(name, X, Y, start)
    m = _trained(name, start)
    stop = threading.Event()
    ready = threading.Barrier(4)  # the writer starts once every reader runs
    seen = []

    def reader(seed):
        def f():
            r = np.random.default_rng(seed)
            ready.wait(30)
            while not stop.is_set():
                k = int(r.integers(len(P)))
                if seed % 2:
                    seen.append((k, m.predict(P[k])))
                else:
                    seen.append((None, m.predict(P)))
        return f

    _run([_writer(m, X, Y, ready, stop), reader(0), reader(1), reader(2)])
    assert seen
    wrong = 0
    for k, v in seen:
        cand = batch if k is None else single[:, k]
        wrong += not any(np.array_equal(c, v) for c in cand)
    assert wrong == 0, f"{wrong}/{len(seen)} reads match no state of the model"


@pytest.mark.parametrize("how", ["save", "pickle"])
@pytest.mark.parametrize("name", list(MAKERS))
def test_saves_and_pickles_during_updates_are_states(name, how, tmp_path):
    start, T = 300, 300
    X, Y = _data(T, seed=4)
    states, _ = _state_answers(name, X, Y, start)
    m = _trained(name, start)
    stop = threading.Event()
    ready = threading.Event()  # the writer starts once the first copy is being taken
    copies = []

    def saver():
        i = 0
        ready.set()
        while not stop.is_set() and i < (40 if how == "save" else 400):
            if how == "save":
                p = tmp_path / f"m{i}.npz"
                m.save(p)
                copies.append(p)
            else:
                copies.append(pickle.dumps(m))
            i += 1

    _run([_writer(m, X, Y, ready, stop), saver])
    assert copies
    wrong = 0
    for c in copies:
        mc = load(c) if how == "save" else pickle.loads(c)
        v = mc.predict(P)
        wrong += not any(np.array_equal(s, v) for s in states)
    assert wrong == 0, f"{wrong}/{len(copies)} copies are no state of the model"


def test_two_ssgpr_writers_give_the_serial_posterior():
    X, Y = _data(1200, seed=5)
    serial = _ssgpr()
    serial.partial_fit(X, Y)
    m = _ssgpr()

    def part(lo):
        def f():
            for i in range(lo, len(X), 2):
                m.update(X[i], Y[i])
        return f

    _run([part(0), part(1)])
    assert m.n_data == len(X)
    # the posterior of a set of samples does not depend on their order (rounding apart)
    np.testing.assert_allclose(m.predict(P), serial.predict(P), rtol=0, atol=1e-9)
    np.testing.assert_allclose(m._B, serial._B, rtol=0, atol=1e-11)


def _linear_state(m):
    return {k: getattr(m, k).copy() for k in ("_F", "_G", "_S", "_prm", "_LW", "_LP")}


@pytest.mark.parametrize("bad", [
    ("y too large", lambda x: (x, np.array([1e30, 0.0]), None), ValueError),
    ("out of the wrong shape", lambda x: (x, np.array([0.1, 0.2]), np.zeros(3)), ValueError),
    ("out of the wrong dtype", lambda x: (x, np.array([0.1, 0.2]), np.zeros(2, np.float32)),
     TypeError),
    ("x too large", lambda x: (np.array([1e30, 0.0]), np.array([0.1, 0.2]), None), ValueError),
])
def test_refused_linear_update_changes_nothing(bad):
    _, args, exc = bad
    m = _trained("LWPR linear")
    before = _linear_state(m)
    ref = m.predict(P)
    with pytest.raises(exc):
        m.update(*args(np.array([0.3, -0.2])))
    after = _linear_state(m)
    for k in before:
        assert np.array_equal(before[k], after[k]), f"{k} changed"
    assert np.array_equal(m.predict(P), ref)


def test_ssgpr_regressor_predictions_from_threads_equal_one_thread():
    from rlwpr.sklearn import SSGPRRegressor

    X, Y = _data(400, seed=6)
    est = SSGPRRegressor(n_features=60, optimize=False).fit(X, Y)
    Q = [np.random.default_rng(s).uniform(-1, 1, (n, 2)) for s, n in enumerate((1, 7, 60))]
    refs = [est.predict(q, return_std=True) for q in Q]
    bad = []

    def f():
        for _ in range(60):
            for q, (rm, rs) in zip(Q, refs, strict=True):
                mean, std = est.predict(q, return_std=True)
                if not (np.array_equal(mean, rm) and np.array_equal(std, rs)):
                    bad.append(1)

    _run([f] * 4)
    assert not bad, f"{len(bad)} wrong predictions"


@pytest.mark.parametrize("cls", ["LWPR", "RFWR", "RLWPR"])
def test_fast_path_equals_the_validating_path(cls):
    """update/predict with float64 vectors (the fast path) learn and answer exactly as
    the validating path every other input takes (lists here)."""
    import rlwpr

    X, Y = _data(600, seed=8)
    Y = Y[:, :1]
    a, b = (getattr(rlwpr, cls)(2, 1, init_D=30.0, init_alpha=100.0, w_gen=0.2)
            for _ in range(2))
    assert a._plain
    out = np.empty(1)
    for x, y in zip(X, Y, strict=True):
        ya = a.update(x, y, out=out).copy()
        yb = b.update(x.tolist(), y.tolist())
        assert np.array_equal(ya, yb)
    for k in ("_F", "_G", "_S"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    for x in P:
        if cls == "RLWPR":
            pa = a.predict_one(x, advance=False, return_conf=True)
            pb = b.predict_one(x.tolist(), advance=False, return_conf=True)
        else:
            pa, pb = a.predict(x, return_conf=True), b.predict(x.tolist(), return_conf=True)
        assert all(np.array_equal(u, v) for u, v in zip(pa, pb, strict=True))
        if cls != "RLWPR":  # the control loop's predict(x, out=): K.predict_plain's entry
            o = np.full(1, np.nan)
            assert a.predict(x, out=o) is o and np.array_equal(o, pb[0])
            assert np.array_equal(a.predict(x), pb[0])
            strided_x, strided_o = np.repeat(x, 2)[::2], np.full(2, np.nan)[::2]
            assert np.array_equal(a.predict(strided_x, out=strided_o), pb[0])
            assert np.array_equal(strided_o, pb[0])
    if cls != "RLWPR":
        from rlwpr import network

        # bound to the compiled entry points, not the first-call stubs
        assert network._plain_entry is network._compiled(3)
    c = pickle.loads(pickle.dumps(a))  # unpickled arrays: float64, another dtype object
    assert c._plain
    xp = pickle.loads(pickle.dumps(X[0]))
    assert np.array_equal(c.predict_one(xp, advance=False) if cls == "RLWPR" else c.predict(xp),
                          b.predict_one(X[0], advance=False) if cls == "RLWPR"
                          else b.predict(X[0]))
    for bad in (np.array([np.nan, 0.0]), np.array([1e30, 0.0])):
        with pytest.raises(ValueError) as ea:
            a.update(bad, Y[0])
        with pytest.raises(ValueError) as eb:
            b.update(bad.tolist(), Y[0].tolist())
        assert str(ea.value) == str(eb.value)


def test_rlwpr_box_widening_is_atomic_between_writers():
    """RLWPR widens its input box after the update, outside the writer lock; each bound
    is a read-compare-write, so the compiled widening must keep the GIL (one call atomic
    against another thread's; a released GIL lets one writer's smaller bound overwrite
    another's larger one). Checked on the kernel's options, then on the result of two
    writers: the box is the elementwise min/max of everything learned."""
    from rlwpr import RLWPR
    from rlwpr import _kernels as K

    assert K.widen_box.targetoptions.get("nogil", False) is False
    m = RLWPR(3, 1, norm_in=[1, 1, 1], norm_out=[1], gate_margin=None)
    rng = np.random.default_rng(3)
    rows = [rng.uniform(-1, 1, (400, 3)) * s for s in (1.0, 2.0)]

    def write(X):
        for x in X:
            m.update(x, np.array([x.sum()]))

    ts = [threading.Thread(target=write, args=(X,)) for X in rows]
    [t.start() for t in ts]
    [t.join() for t in ts]
    lo, hi = m.input_box
    both = np.vstack(rows)
    assert np.array_equal(lo, both.min(0)) and np.array_equal(hi, both.max(0))
