"""Compiled loop of RLWPR's sample-order training (``RLWPR.fit(presentation="samples")``).

One presentation = one training sample n of a trajectory, the samples of all
trajectories in a random order (as LWPR sees them). Before the update at n the
network runs free over the ``burn_in`` samples n−B … n−1 of n's trajectory,
starting from its own stored outputs before n−B (at rest at the trajectory's
start), so that the recurrent input of the update is the *current* network's
own free-running output, not a stale one. Why and what it measures:
``docs/rlwpr-e1.md`` §4 and ``docs/algorithm/rlwpr.md`` §1.

Only the kernels' public steps are called (``reset_recurrence``, ``predict_one``
with ``advance``, ``update``), so the learning rule is exactly that of a
sequence; only the order of presentation differs.
"""

from __future__ import annotations

from ._config import _JIT, jit
from .predict import predict_one
from .recurrence import reset_recurrence
from .update import update


# in the kernel package: the steps it calls are compiled into it, so its cache must be
# keyed on their source too (._cache)
@jit(**_JIT)
def learn_samples(F, G, S, prm, lay, ws, X, Y, order, start, own, norm_out, burn_in,
                  cutoff, pos, hist, conf, cap):
    """Present rows ``order[pos:]`` of (X, Y) until done or a sub-model reaches the
    capacity ``cap`` (the caller then grows it and calls again); returns the next
    position in ``order``.

    X (N, n), Y (N, n_out): validated training rows, trajectories one after the
    other in time order; start[k]: the first row of row k's trajectory;
    own (N, n_out): the network's latest own output at every row (user units),
    read for the burn-in's start and written by every burn-in step and update;
    norm_out (n_out,); hist (n_out, m) and conf (n_out,): scratch.
    """
    m = hist.shape[1]
    nout = hist.shape[0]
    i = pos
    N = order.shape[0]
    while i < N:
        k = order[i]
        s0 = start[k]
        b = k - burn_in
        if b < s0:
            b = s0
        for j in range(nout):
            for r in range(m):
                t = b - 1 - r
                hist[j, r] = own[t, j] / norm_out[j] if t >= s0 else 0.0
        reset_recurrence(S, lay, hist)
        for t in range(b, k):
            predict_one(F, G, S, prm, lay, ws, X[t], cutoff, True, 0, own[t], conf)
        r = update(F, G, S, prm, lay, ws, X[k], Y[k], own[k])
        i += 1
        if r >= cap:
            break
    return i
