"""fit / partial_fit of LWPR, RFWR and RLWPR with the outputs in parallel threads
(Network._learn_outputs) give the serial loop's state bit for bit."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from rlwpr import LWPR, RFWR, RLWPR, network
from rlwpr.network import Network
from test_rlwpr_recurrence import _spy, _three_output_sequences

CASES = [(LWPR, {}), (LWPR, {"lookup": "neighbours"}), (LWPR, {"meta": True}),
         (RFWR, {}), (RLWPR, {"input_history": [1]}), (RLWPR, {"recurrence": "global"})]


@pytest.mark.parametrize("cls, params", CASES, ids=lambda v: getattr(v, "__name__", str(v)))
def test_outputs_in_parallel_equal_the_serial_loop(cls, params, monkeypatch):
    """At 1 numba thread every call runs serially, at 2 every call runs its outputs in
    threads (the work threshold set to 0, so even the first call, with no RF, does):
    the arrays after each call are equal, including calls during which they grow (the
    models end with more RFs per output than their first capacity), and so are the
    predictions made while learning."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here (NUMBA_NUM_THREADS=1)")
    seqs = _three_output_sequences()
    X = np.concatenate([s[0] for s in seqs])
    Y = np.concatenate([s[1] for s in seqs])
    used = _spy(monkeypatch, Network, "_learn_outputs")
    monkeypatch.setattr(network, "OUTPUT_THREADS_MIN_WORK", 0)
    runs = {}
    before = numba.get_num_threads()
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            m = cls(3, 3, init_D=2.0, w_gen=0.2, **params)
            cap0 = m.capacity
            if cls is RLWPR:
                m.fit(seqs, epochs=2, seed=0)  # whole trajectories: partial_fit per one
                got = [m.learn_sequence(*seqs[0])]
            else:
                m.fit(X, Y, epochs=2, seed=0)
                got = [m.partial_fit(X[:500], Y[:500])]
            runs[threads] = (m, got)
    finally:
        numba.set_num_threads(before)
    half = len(used) // 2
    assert half >= 3 and used == [False] * half + [True] * half
    (a, pa), (b, pb) = runs[1], runs[2]
    assert max(a.num_rfs) > cap0, "the arrays grew during the run"
    for k in ("_F", "_G", "_S"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert all(np.array_equal(u, v) for u, v in zip(pa, pb, strict=True))
    pred = (lambda m: m.predict_sequence(X[:50])) if cls is RLWPR else (lambda m: m.predict(X[:50]))
    assert np.array_equal(pred(a), pred(b))


def test_robust_mode_and_one_output_stay_serial(monkeypatch):
    """robust=c limits each target by the model so far (one sample at a time), and one
    output has nothing to run in parallel: neither takes the threads."""
    monkeypatch.setattr(network, "OUTPUT_THREADS_MIN_WORK", 0)
    used = _spy(monkeypatch, Network, "_learn_outputs")
    X = np.random.default_rng(0).uniform(-1, 1, (200, 2))
    LWPR(2, 2, robust=3.0).fit(X, np.c_[X.sum(1), X[:, 0]])
    LWPR(2, 1).fit(X, X.sum(1))
    assert used == [False]  # the robust model never asks; the one-output one is refused
