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

from .._layout import S_NUM_RFS
from ._config import _HOT, _JIT, as_layout, jit
from .params import _normalise_x
from .predict import predict_one, predict_rows_output
from .recurrence import _reset_output, reset_recurrence
from .update import _update_output, update


@jit(**_HOT)
def _burn_in_history(own, norm_out, start, k, burn_in, j, out):
    """The first row b of sample k's burn-in (``burn_in`` rows before k, not before its
    trajectory's first row), returned, and output j's m outputs before b into ``out``
    (its stored own outputs, normalised; 0 before the trajectory's start)."""
    s0 = start[k]
    b = k - burn_in
    if b < s0:
        b = s0
    for r in range(out.shape[0]):
        t = b - 1 - r
        out[r] = own[t, j] / norm_out[j] if t >= s0 else 0.0
    return b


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
    nout = hist.shape[0]
    i = pos
    N = order.shape[0]
    while i < N:
        k = order[i]
        b = k
        for j in range(nout):
            b = _burn_in_history(own, norm_out, start, k, burn_in, j, hist[j])
        reset_recurrence(S, lay, hist)
        for t in range(b, k):
            predict_one(F, G, S, prm, lay, ws, X[t], cutoff, True, 0, own[t], conf)
        r = update(F, G, S, prm, lay, ws, X[k], Y[k], own[k])
        i += 1
        if r >= cap:
            break
    return i


@jit(**_JIT)
def learn_output(F, G, S, prm, lay, ws, X, Y, order, start, own, norm_out, burn_in,
                 cutoff, i, hist, cap, j):
    """:func:`learn_samples` for output j alone, from position i of ``order``; returns the
    next position (stopping early when j's RF count reaches ``cap``).

    Every step of an RLWPR presentation acts on one output at a time and reads no other
    output's state: the burn-in's reset and predictions (``reset_recurrence``,
    ``predict_one`` with ``advance``) and the update (``update``) are loops over the
    outputs of the per-output steps called here (``_reset_output``,
    ``predict_rows_output``, ``_update_output``), the recurrent input is output j's own
    history, and the rows were validated by the caller (so ``update``'s checks, done for
    all outputs first, pass). Output j thus goes through exactly the arithmetic of
    :func:`learn_samples`, whatever the other outputs do meanwhile, so threads may run
    different outputs at once
    (``recurrent.SampleOrder``; the GIL is released). ``ws``: a workspace of this
    output's own; ``hist`` (n_out, m): scratch, row j written."""
    L = as_layout(lay)
    n = L.n
    xn = ws[L.w_xn:L.w_xn + n]
    no = prm[L.norm_out + j]
    N = order.shape[0]
    while i < N:
        k = order[i]
        b = _burn_in_history(own, norm_out, start, k, burn_in, j, hist[j])
        _reset_output(S, L, j, hist[j])
        predict_rows_output(F, G, S, prm, lay, ws, X[b:k], cutoff, own[b:k], j)  # burn-in
        _normalise_x(X[k], prm, L, xn)
        own[k, j] = no * _update_output(F, G, S, prm, lay, ws, j, xn, Y[k, j] / no)
        i += 1
        if int(S[j, S_NUM_RFS]) >= cap:
            break
    return i

