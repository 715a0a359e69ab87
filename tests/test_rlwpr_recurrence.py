"""RLWPR's recurrent term (issue 12): no cancellation, series-parallel prediction,
rules from any network, the actuator lag of the plant."""

from __future__ import annotations

import numpy as np
import pytest

from rlwpr import LWPR, RLWPR
from rlwpr import _layout as L
from rlwpr.fuzzy import tsk_predict_sequence
from rlwpr.problems.dynamic import make_sequences, nmse
from rlwpr.recurrent import SampleOrder


@pytest.fixture(scope="module")
def ar():
    train, test = make_sequences(30, seed=1), make_sequences(8, seed=2)
    return RLWPR(1, 1, init_D=40.0).fit(train, epochs=3), test


def _static_sequences(n_seq, seed):
    """y = f(x) with no dynamics at all: the past output carries no information
    beyond x, so the recurrent term must not be used."""
    rng = np.random.default_rng(seed)
    t = np.arange(200) * 0.02
    out = []
    for _ in range(n_seq):
        f, ph = rng.uniform(0.2, 1.0, 3), rng.uniform(0, 2 * np.pi, 3)
        x = np.sin(2 * np.pi * f[:, None] * t + ph[:, None]).sum(0)[:, None] / 2
        out.append((x, np.sin(2 * x) + 0.05 * rng.standard_normal(x.shape)))
    return out


def test_recurrent_weight_is_the_systems_and_no_slope_cancels(ar):
    """y(n) = f(x) + 0.8 y(n−1): β_rec ≈ 0.8 and the collapsed slopes stay of the size of
    f's own (|f'| ≤ 2 + |x| here, ×norm ratio), not hundreds as with the old rule."""
    model, test = ar
    rf = model.receptive_fields()
    on = rf["rec_gate"] & rf["trustworthy"]
    assert on.mean() > 0.8
    assert abs(np.median(rf["beta_rec"][on, 0]) - 0.8) < 0.05
    assert np.abs(rf["slope"][rf["trustworthy"]]).max() < 20.0
    Yte = np.concatenate([s[1] for s in test])
    P = np.concatenate([model.predict_sequence(s[0]) for s in test])
    assert nmse(P, Yte) < 1e-3


def test_no_dynamics_means_no_recurrence():
    """The network is never worse than its own feed-forward part: on a static
    problem the gate closes (or β_rec ≈ 0) and RLWPR predicts as its LWPR part."""
    train, test = _static_sequences(30, 3), _static_sequences(8, 4)
    r = RLWPR(1, 1, init_D=20.0).fit(train, epochs=3)
    Yte = np.concatenate([s[1] for s in test])
    e_rec = nmse(np.concatenate([r.predict_sequence(s[0]) for s in test]), Yte)
    r._F[:, :, L.F_GATE] = 0.0  # the feed-forward part alone
    e_ff = nmse(np.concatenate([r.predict_sequence(s[0]) for s in test]), Yte)
    assert e_rec <= 1.05 * e_ff, (e_rec, e_ff)
    lw = LWPR(1, 1, init_D=20.0).fit(np.concatenate([s[0] for s in train]),
                                    np.concatenate([s[1] for s in train]), epochs=3)
    e_lw = nmse(lw.predict(np.concatenate([s[0] for s in test])), Yte)
    assert e_rec <= 1.5 * e_lw, (e_rec, e_lw)


def test_series_parallel_prediction(ar):
    model, test = ar
    X, Y = test[0]
    sp = model.predict_sequence(X, history=Y, y_prev=0.0)
    model.reset()
    prev = np.zeros(1)
    for i in range(len(X)):
        p = model.predict_one(X[i], history=prev)
        assert p[0] == pytest.approx(sp[i, 0], abs=1e-12)
        prev = Y[i]
    # one-step ahead with the true past is better than free-running on this system
    fr = model.predict_sequence(X)
    assert nmse(sp, Y) < nmse(fr, Y)
    # bad history: refused, state unchanged
    S0 = model._S.copy()
    with pytest.raises(ValueError, match="history"):
        model.predict_one(X[0], history=[np.nan])
    with pytest.raises(ValueError, match="history"):
        model.predict_one(X[0], history=np.zeros(3))
    with pytest.raises(ValueError, match="lengths"):
        model.predict_sequence(X, history=Y[:-1])
    with pytest.raises(ValueError):
        model.predict_one(np.array([np.inf]), history=np.zeros(1))
    assert np.array_equal(model._S, S0)


@pytest.mark.parametrize("recurrence", ["local", "global"])
def test_rules_from_a_network_with_a_zero_width(recurrence):
    """An RF whose metric has d = 0 on an input (it ignores that input) gave
    'sigma contains NaN or inf'; now a flat membership, and the TSK evaluator
    still equals the network along sequences."""
    train = make_sequences(20, seed=5)
    X2 = [(np.hstack([x, np.cos(3 * x)]), y) for x, y in train]
    r = RLWPR(2, 1, init_D=20.0, recurrence=recurrence).fit(X2, epochs=2)
    k = int(np.flatnonzero(r.receptive_fields()["trustworthy"])[0])
    n = r.n_in
    r._F[0, k, int(r._lay[L.L_DD]) + 1 * n + 1] = 0.0  # d_22 of RF k
    r._F[0, k, int(r._lay[L.L_MM]) + 1 * n + 1] = 0.0
    r._G[0, k, n + 1] = 0.0
    rb = r.rules()
    assert np.isfinite(rb.sigma).all() and rb.sigma[0, 1] > 1e6
    assert np.any(rb.beta_rec != 0)
    for x, _ in X2[:3]:
        y_net = r.predict_sequence(x)[:, 0]
        y_tsk = tsk_predict_sequence(rb, x)
        assert np.max(np.abs(y_tsk - y_net)) <= 1e-12 * max(1.0, np.abs(y_net).max())
    from rlwpr.fuzzy.linguistic import rule_table, rule_texts

    assert len(rule_texts(rb)) == rb.n_rules and len(rule_table(rb)) == rb.n_rules


def test_sample_order_feed_forward_part_is_the_shuffled_lwpr():
    """presentation="samples": the feed-forward part (all gates closed) is exactly an
    LWPR fed the same samples in the same shuffled order, the recurrence learns from
    free-running histories and is used where it helps (AR: β_rec ≈ 0.8)."""
    train, test = make_sequences(20, seed=1), make_sequences(5, seed=2)
    r = RLWPR(1, 1, init_D=40.0).fit(train, epochs=2, presentation="samples", burn_in=10)
    X = np.concatenate([s[0] for s in train])
    Y = np.concatenate([s[1] for s in train])
    lw = LWPR(1, 1, init_D=40.0, template_projections=False).fit(X, Y, epochs=2)
    assert r.num_rfs == lw.num_rfs
    Xte = np.concatenate([s[0] for s in test])
    Yte = np.concatenate([s[1] for s in test])
    F0 = r._F.copy()
    r._F[:, :, L.F_GATE] = 0.0
    ff = np.concatenate([r.predict_sequence(s[0]) for s in test])
    r._F[:] = F0
    # (the network predicts at the inputs clipped into the box of its training inputs,
    # outside="clip": the LWPR at the same inputs)
    np.testing.assert_array_equal(r.input_box[0], X.min(0))
    np.testing.assert_array_equal(r.input_box[1], X.max(0))
    assert np.max(np.abs(ff - lw.predict(np.clip(Xte, *r.input_box)))) <= 1e-10
    rf = r.receptive_fields()
    on = rf["rec_gate"] & rf["trustworthy"]
    assert on.mean() > 0.6
    assert abs(np.median(rf["beta_rec"][on, 0]) - 0.8) < 0.05
    P = np.concatenate([r.predict_sequence(s[0]) for s in test])
    assert nmse(P, Yte) < 0.05 * nmse(ff, Yte)


def test_sample_order_burn_in_is_the_free_running_history():
    """Each update of SampleOrder sees the current network's own free-running output:
    with a burn-in covering the whole trajectory, the outputs stored for the rows
    before the last update are what predict_sequence of the network before that update
    gives."""
    train = make_sequences(3, seed=7)
    r = RLWPR(1, 1, init_D=40.0).fit(train, epochs=1)
    so = SampleOrder(r, train, burn_in=10_000, seed=3)
    so.learn(so.n_samples - 1)  # everything but the last sample of the epoch
    k = int(so._order[-1])
    s0 = int(so.start[k])
    ref = r.predict_sequence(so.X[s0:k + 1])
    so.learn(1)
    assert np.max(np.abs(so.own[s0:k] - ref[:-1])) <= 1e-12
    with pytest.raises(ValueError, match="burn_in"):
        SampleOrder(r, train, burn_in=-1)
    with pytest.raises(ValueError, match="presentation"):
        RLWPR(1, 1).fit(train, presentation="rows")


def test_sample_order_static_problem_keeps_the_gate_closed():
    """No dynamics: with the default gate margin RLWPR trained in sample order is its
    feed-forward part (never worse than it)."""
    train, test = _static_sequences(30, 3), _static_sequences(8, 4)
    r = RLWPR(1, 1, init_D=20.0).fit(train, epochs=3, presentation="samples")
    Yte = np.concatenate([s[1] for s in test])
    e_rec = nmse(np.concatenate([r.predict_sequence(s[0]) for s in test]), Yte)
    r._F[:, :, L.F_GATE] = 0.0
    e_ff = nmse(np.concatenate([r.predict_sequence(s[0]) for s in test]), Yte)
    assert e_rec <= 1.01 * e_ff, (e_rec, e_ff)


def test_guard_recurrence_closes_an_output_whose_recurrence_does_not_help(ar):
    """The network-level guard keeps the recurrence where it lowers the free-running
    error (the AR system itself) and closes every gate of the output where it does not
    (the same x, but a target without dynamics), leaving exactly the feed-forward part."""
    model, test = ar
    F0 = model._F.copy()
    assert model.guard_recurrence(test) == [True]
    assert np.array_equal(model._F[:, :, L.F_GATE], F0[:, :, L.F_GATE])
    static = [(x, y - 0.8 * np.vstack([np.zeros((1, 1)), y[:-1]])) for x, y in test]
    try:
        assert model.guard_recurrence(static) == [False]
        assert model.recurrence_kept_ == [False]
        assert not model._F[0, :, L.F_GATE].any()
        # re-applied on the AR trajectories (each from its true previous output): the RF
        # gates come back from their own statistics and the recurrence is kept again
        assert model.guard_recurrence([(x, y, y[0]) for x, y in test]) == [True]
        assert np.array_equal(model._F[:, :, L.F_GATE], F0[:, :, L.F_GATE])
        with pytest.raises(ValueError, match="y_prev"):
            model.guard_recurrence([(test[0][0], test[0][1], [np.nan])])
        with pytest.raises(ValueError, match="lengths"):
            model.guard_recurrence([(test[0][0], test[0][1][:-1])])
    finally:
        model._F[:] = F0
    S0 = model._S.copy()
    with pytest.raises(ValueError, match="no sequences"):
        model.guard_recurrence([])
    with pytest.raises(ValueError, match="NaN"):
        model.guard_recurrence([(np.full((5, 1), np.nan), np.zeros((5, 1)))])
    assert np.array_equal(model._F, F0) and np.array_equal(model._S, S0)


def test_guard_also_judges_the_last_window_from_the_measured_outputs(ar):
    """guard_window (default 0.3): an output keeps its recurrence only if it also helps
    on the last part of every trajectory, started from the measured output before it.
    Trajectories whose last 10 % have no dynamics: judged whole the recurrence still
    passes (it helps on the 90 %), judged on the windows too it is closed; the window
    verdict is the one computed here with predict_sequence(y_prev=...)."""
    model, test = ar
    F0, p0 = model._F.copy(), dict(model._params)
    seqs = []
    for x, y in test:
        a = round(0.9 * len(y))
        z = y.copy()
        z[a:] -= 0.8 * y[a - 1:-1]  # the AR system's f(x) alone: no memory
        seqs.append((x, z))
    try:
        model._params["guard_window"] = 0.0
        assert model.guard_recurrence(seqs) == [True]
        assert model.guard_recurrence(test) == [True]
        for gw in (0.3, 0.1):
            model._params["guard_window"] = gw
            errs = {}
            for state in ("open", "closed"):
                model.guard_recurrence(test)  # every RF gate from its own statistics
                if state == "closed":
                    model._F[:, :, L.F_GATE] = 0.0
                P, Y = [], []
                for x, z in seqs:
                    a = round((1 - gw) * len(z))
                    P.append(model.predict_sequence(x[a:], y_prev=z[a - 1]))
                    Y.append(z[a:])
                errs[state] = float(np.mean((np.concatenate(P) - np.concatenate(Y)) ** 2))
            assert not errs["open"] < 0.8 * errs["closed"], errs
            assert model.guard_recurrence(seqs) == [False]
            assert not model._F[0, :, L.F_GATE].any()
            assert model.guard_recurrence(test) == [True]  # the AR system itself: kept
    finally:
        model._F[:] = F0
        model._params.clear()
        model._params.update(p0)


def test_files_and_pickles_from_before_guard_window_load_with_its_default(ar, tmp_path):
    """A model file or pickle written before guard_window existed (its parameters without
    it) loads with the default, and predicts as the model it was written from."""
    import json
    import pickle

    from rlwpr import load

    model, test = ar
    model.save(tmp_path / "m.npz")
    with np.load(tmp_path / "m.npz") as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(str(arrays["header"]))
    del header["params"]["guard_window"]
    arrays["header"] = np.array(json.dumps(header))
    np.savez_compressed(tmp_path / "old.npz", **arrays)
    st = pickle.loads(pickle.dumps(model)).__getstate__()
    del st["_params"]["guard_window"]
    from_pickle = RLWPR.__new__(RLWPR)
    from_pickle.__setstate__(st)
    want = model.predict_sequence(test[0][0])
    for old in (load(tmp_path / "old.npz"), from_pickle):
        assert old.params["guard_window"] == 0.3
        np.testing.assert_array_equal(old.predict_sequence(test[0][0]), want)
        assert old.guard_recurrence(test) == [True]


def test_actuator_lag_of_the_plant():
    """A constant command step: the delivered torque is 1 − exp(−t/T) of the step."""
    from rlwpr.robots import puma560
    from rlwpr.sim import Plant, simulate

    robot = puma560()
    T = 0.03
    plant = Plant(robot, gravity=False, viscous=False, actuator_time_constant=T)
    with pytest.raises(ValueError, match="actuator_time_constant"):
        Plant(robot, actuator_time_constant=0.0)
    step = np.array([2.0, 1.0, 0.5, 0.1, 0.1, 0.1])

    def ctrl(t, state, desired):
        return step if t >= 0.0095 else np.zeros(6)

    def traj(t):
        t = np.atleast_1d(t)
        z = np.zeros((len(t), 6))
        return z, z, z

    rec = simulate(plant, ctrl, traj, duration=0.2, q0=robot.qn, t0=0.0, record_every=1)
    k0 = int(np.flatnonzero(rec.tau_cmd[:, 0] > 0)[0])
    k = np.arange(k0, len(rec.t))
    expect = 1.0 - np.exp(-(k - k0 + 1) * 1e-3 / T)
    assert np.allclose(rec.tau[k] / step, expect[:, None], atol=1e-12)
    assert np.allclose(rec.tau[:k0], 0.0)
    # without a lag the delivered torque is the command
    rec0 = simulate(Plant(robot, gravity=False, viscous=False), ctrl, traj, duration=0.05,
                    q0=robot.qn, t0=0.0, record_every=1)
    assert np.array_equal(rec0.tau, rec0.tau_cmd)


def _spy(monkeypatch, cls, name):
    """Record the return value of every call of method ``name`` of ``cls``."""
    used = []
    real = getattr(cls, name)

    def spy(self, *args):
        done = real(self, *args)
        used.append(done)
        return done

    monkeypatch.setattr(cls, name, spy)
    return used


def _three_output_sequences(n_seq: int = 5, length: int = 240):
    rng = np.random.default_rng(4)
    seqs = []
    for k in range(n_seq):
        t = np.linspace(0.0, 4.0, length)
        X = np.stack([np.sin(t * (1 + 0.3 * k)), np.cos(0.7 * t * (1 + 0.1 * k)),
                      np.sin(0.5 * t + k)], 1)
        Y = np.stack([X[:, 0] * X[:, 1], np.sin(X[:, 2]) + 0.1 * X[:, 0], X[:, 1] ** 2], 1)
        seqs.append((X, Y + 0.01 * rng.normal(size=Y.shape)))
    return seqs


@pytest.mark.parametrize("params", [{}, {"lookup": "neighbours"}, {"recurrence": "global"},
                                    {"order": 2, "input_history": []}])
def test_sample_order_outputs_in_parallel_equal_the_serial_loop(params, monkeypatch):
    """With more than one numba thread the outputs of an RLWPR learn in parallel threads
    (K.learn_output); the state after every call is the serial loop's bit for bit
    (RFs, metrics, recurrence, the stored own outputs), including calls during which the
    arrays grow (16 RF slots at the start)."""
    import numba

    from rlwpr import network

    seqs = _three_output_sequences()
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here (NUMBA_NUM_THREADS=1)")

    used = _spy(monkeypatch, SampleOrder, "_learn_outputs")
    monkeypatch.setattr(network, "OUTPUT_THREADS_MIN_WORK", 0)  # even the first call (no RF)
    models = {}
    before = numba.get_num_threads()
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            m = RLWPR(3, 3, **{"init_D": 2.0, "w_gen": 0.2, "input_history": [1], **params})
            so = SampleOrder(m, seqs, burn_in=10, seed=0)
            for n in (700, 1300, 1500):  # calls that end inside an epoch and across one
                so.learn(n)
            models[threads] = (m, so)
    finally:
        numba.set_num_threads(before)
    half = len(used) // 2  # the same calls at 1 thread, then at 2: parallel at 2 only
    assert half >= 3 and used == [False] * half + [True] * half
    (a, sa), (b, sb) = models[1], models[2]
    assert max(a.num_rfs) > 16, "the arrays grew during the run"
    for k in ("_F", "_G", "_S"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert np.array_equal(sa.own, sb.own)
    assert np.array_equal(a.predict_sequence(seqs[0][0]), b.predict_sequence(seqs[0][0]))


_FORK_AFTER_PARALLEL = """
import os, sys, time
import numpy as np, numba
from rlwpr import RLWPR
from rlwpr.recurrent import SampleOrder
sys.path.insert(0, {tests!r})
from test_rlwpr_recurrence import _three_output_sequences
seqs = _three_output_sequences()
def train(threads):
    numba.set_num_threads(threads)
    m = RLWPR(3, 3, init_D=2.0, w_gen=0.2, input_history=[1])
    SampleOrder(m, seqs, burn_in=10, seed=0).learn(400)
    return m
ref = train(1)
train(2)  # the parallel path in the parent first
pid = os.fork()
if pid == 0:
    os._exit(0 if np.array_equal(train(2)._F, ref._F) else 3)
t0 = time.time()
while time.time() - t0 < 60:
    p, st = os.waitpid(pid, os.WNOHANG)
    if p:
        print(os.waitstatus_to_exitcode(st)); break
    time.sleep(0.01)
else:
    os.kill(pid, 9); os.waitpid(pid, 0); print("timeout")
"""


def test_sample_order_in_parallel_then_fork_the_child_learns():
    """The parallel sample order uses Python threads, not a numba thread pool: with
    numba's OpenMP layer a fork() after any parallel kernel aborts the child ("fork()
    called from a process already using GNU OpenMP"). A fresh process trains with two
    threads, forks, and the child trains again, to the serial loop's state."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import numba

    if numba.config.NUMBA_NUM_THREADS < 2 or not hasattr(os, "fork"):
        pytest.skip("needs two numba threads and os.fork")
    code = _FORK_AFTER_PARALLEL.format(tests=str(Path(__file__).parent))
    import rlwpr

    env = {**os.environ, "PYTHONPATH": str(Path(rlwpr.__file__).parents[1])}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip().splitlines()[-1] == "0", (r.stdout, r.stderr[-2000:])


@pytest.mark.parametrize("params", [{}, {"lookup": "neighbours"}, {"recurrence": "global"}])
def test_predict_sequence_outputs_in_parallel_equal_one_thread(params, monkeypatch):
    """A free-running trajectory (predict_sequence: advance, no confidence) of enough work
    predicts its outputs in parallel threads with more than one numba thread: the
    predictions and the state after it are the one-thread ones bit for bit; with the
    confidence asked, or at one thread, the serial kernel runs."""
    import copy

    import numba

    from rlwpr import network
    from rlwpr.network import Network

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here (NUMBA_NUM_THREADS=1)")
    seqs = _three_output_sequences()
    m = RLWPR(3, 3, **{"init_D": 2.0, "w_gen": 0.2, "input_history": [1], **params})
    SampleOrder(m, seqs, burn_in=10, seed=0).learn(1500)
    used = _spy(monkeypatch, Network, "_advance_outputs")
    monkeypatch.setattr(network, "OUTPUT_THREADS_MIN_WORK", 0)  # this small network too
    before = numba.get_num_threads()
    got = {}
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            c = copy.deepcopy(m)
            got[threads] = (c.predict_sequence(seqs[0][0]),
                            c.predict_sequence(seqs[1][0], y_prev=seqs[1][1][0]),
                            c.predict_sequence(seqs[2][0], return_conf=True), c)
    finally:
        numba.set_num_threads(before)
    assert used == [False, False, True, True]  # the confidence call does not ask
    (a1, a2, a3, ma), (b1, b2, b3, mb) = got[1], got[2]
    assert np.array_equal(a1, b1) and np.array_equal(a2, b2)
    assert all(np.array_equal(u, v) for u, v in zip(a3, b3, strict=True))
    for k in ("_F", "_G", "_S"):
        assert np.array_equal(getattr(ma, k), getattr(mb, k)), k
