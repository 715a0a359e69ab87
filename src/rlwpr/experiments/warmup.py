"""Numba warm-up: compile (or load from numba's cache) the learners' kernels before timing.

The first call of each kernel in a fresh installation compiles it (about a minute
in all on 2 cores); later processes load the compiled code from numba's
cache in about a second. Training times that include this are not the
learner's speed, so :func:`warm_up` runs every kernel once on a tiny model
first and returns how long that took; the callers report it apart
("numba compilation / cache load").
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["warm_up"]


def warm_up() -> float:
    """Call every learner kernel once (LWPR, RFWR and RLWPR: update, batch and single
    predictions, sequences); returns the wall time in seconds."""
    from ..lwpr import LWPR
    from ..recurrent import RLWPR

    t0 = time.perf_counter()
    rng = np.random.default_rng(0)
    X, Y = rng.uniform(-1.0, 1.0, (8, 2)), rng.uniform(-1.0, 1.0, (8, 1))
    lw = LWPR(2, 1)
    lw.partial_fit(X, Y)
    lw.update(X[0], Y[0])
    lw.predict(X)
    lw.predict(X[0])
    for lookup in ("full", "neighbours"):
        rl = RLWPR(2, 1, lookup=lookup)
        rl.learn_sequence(X, Y)
        rl.reset()
        rl.update(X[0], Y[0])
        rl.predict_one(X[1])
        rl.predict_sequence(X)
    # sample order (E1's RLWPR, rlwpr train): outputs in parallel threads with more than one
    # numba thread (K.learn_output), else the serial loop (K.learn_samples)
    from ..recurrent import SampleOrder

    SampleOrder(RLWPR(2, 2), [(X, np.hstack([Y, -Y]))], burn_in=2, seed=0).learn(8)
    # every fast-path entry point, also those the calls above did not need (each is
    # compiled on its first use: rlwpr.network._compiled), so that nothing compiles later
    from ..network import _entry_points

    _entry_points()
    return time.perf_counter() - t0
