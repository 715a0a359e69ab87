"""A standalone first-order TSK evaluator (numpy only, independent of the kernels).

It evaluates a :class:`~rlwpr.fuzzy.RuleBase` as a fuzzy system — product
T-norm over per-input Gaussian memberships, weighted-average defuzzification,
rules with firing strength ≤ cut-off ignored, output 0 where no rule fires —
and so reproduces the network it was extracted from, to floating-point
accuracy (tsk.md). It is the reference the tests hold the network to, and a
way to run a rule base that came from a person or another tool.

For recurrent rule bases, :func:`tsk_predict_sequence` carries each rule's
recurrent state along a trajectory with exactly the network's semantics
(``rlwpr.recurrent``): after the reset every rule's history is the given
previous outputs; at each step a firing rule takes, as ρ, its own previous m
outputs if it fired at the previous step with strength ≥ ``w_own_history``
(local recurrence), else the network's previous m outputs; then it shifts its
own output into its state.
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:  # rules imports this module (RuleBase.predict); annotations only here
    from .rules import Array, RuleBase


def _check_cutoff(rb: RuleBase, cutoff: float | None) -> float:
    if cutoff is None:
        return float(rb.cutoff)
    if isinstance(cutoff, bool) or not isinstance(cutoff, numbers.Real) \
            or not 0.0 <= cutoff < 1.0:
        raise ValueError(f"cutoff must be a number in [0, 1), got {cutoff!r}")
    return float(cutoff)


def _clipped(rb: RuleBase, Xa: Array) -> Array:
    """The inputs clipped into the rule base's ``input_box`` (if it has one)."""
    return Xa if rb.input_box is None else np.clip(Xa, rb.input_box[0], rb.input_box[1])


def _inputs(rb: RuleBase, X: ArrayLike) -> Array:
    if isinstance(X, str | bytes):
        raise TypeError("X must be numeric")
    try:
        a = np.asarray(X, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"X must be a numeric array: {exc}") from None
    if a.ndim == 1 and rb.n_in == 1:
        a = a.reshape(-1, 1)
    elif a.ndim == 1 and a.shape[0] == rb.n_in:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != rb.n_in:
        raise ValueError(f"X must have shape (N, {rb.n_in}), got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError("X contains NaN or inf")
    return a


def _sq_distance(rb: RuleBase, X: Array) -> Array:
    """q_k(x) = Σ_i ((x_i − c_ki)/σ_ki)²: (N, K)."""
    d = (X[:, None, :] - rb.centre[None, :, :]) / rb.sigma[None, :, :]
    return np.einsum("nki,nki->nk", d, d)


def _strength(rb: RuleBase, q: Array) -> Array:
    if rb.kernel == "gaussian":
        return np.exp(-0.5 * q)
    t = np.clip(1.0 - 0.25 * q, 0.0, None)
    return t * t


def _active(rb: RuleBase, q: Array, cut: float) -> Array:
    """Rules that fire above the cut-off, decided on q as the network does
    (w > cut ⇔ q < q_cut; with cut = 0 a Gaussian still ends at q = 1400)."""
    if rb.kernel == "gaussian":
        qc = -2.0 * math.log(cut) if cut > 0.0 else 1400.0
    else:
        qc = 4.0 * (1.0 - math.sqrt(cut))
    return q < qc


def firing_strengths(rb: RuleBase, X: ArrayLike) -> Array:
    """Firing strength (product of the memberships) of every rule at every row: (N, K)."""
    return _strength(rb, _sq_distance(rb, _inputs(rb, X)))


def tsk_predict(rb: RuleBase, X: ArrayLike, cutoff: float | None = None) -> Array:
    """Output of a feed-forward TSK rule base at every row of X (N, n) → (N,).

    ŷ(x) = Σ_k w_k(x) y_k(x) / Σ_k w_k(x) over the rules with w_k > cutoff
    (default: the rule base's own cutoff), y_k = a_k0 + a_kᵀx; 0 where no rule
    fires; plus the background rule b(x) if there is one (``background_slope``).
    Recurrent rule bases need a trajectory: use :func:`tsk_predict_sequence`.
    """
    if rb.is_recurrent:
        raise ValueError("recurrent rules depend on the past: use tsk_predict_sequence(X) "
                         "on one trajectory in time order")
    cut = _check_cutoff(rb, cutoff)
    Xa = _clipped(rb, _inputs(rb, X))
    q = _sq_distance(rb, Xa)
    w = np.where(_active(rb, q, cut), _strength(rb, q), 0.0)
    yk = rb.intercept[None, :] + Xa @ rb.slope.T
    sw = w.sum(axis=1)
    num = (w * yk).sum(axis=1)
    out = np.where(sw > 0.0, num / np.where(sw > 0.0, sw, 1.0), 0.0)
    if rb.background_slope is not None:  # the background rule: b(x) added everywhere
        out = out + rb.background_intercept + Xa @ rb.background_slope
    return out


def tsk_predict_sequence(rb: RuleBase, X: ArrayLike, y_prev: ArrayLike | None = None,
                         cutoff: float | None = None) -> Array:
    """Outputs along one trajectory X (N, n), in time order → (N,).

    y_prev: the m outputs before the first step (most recent first), a
    scalar (all m equal) or shape (m,); default 0 — as ``RLWPR.reset``. For
    feed-forward rules this equals :func:`tsk_predict`.
    """
    cut = _check_cutoff(rb, cutoff)
    Xa = _clipped(rb, _inputs(rb, X))
    m = rb.order
    if m == 0:
        return tsk_predict(rb, Xa, cutoff=cut)
    if y_prev is None:
        hist = np.zeros(m)
    else:
        h = np.asarray(y_prev, dtype=np.float64)
        hist = np.broadcast_to(h, (m,)).copy() if h.ndim == 0 else h.reshape(-1).copy()
        if hist.shape != (m,):
            raise ValueError(f"y_prev must be a scalar or have shape ({m},), got {h.shape}")
        if not np.isfinite(hist).all():
            raise ValueError("y_prev contains NaN or inf")
    assert rb.beta_rec is not None
    K = rb.n_rules
    q_all = _sq_distance(rb, Xa)
    a0 = rb.intercept_raw
    static = a0[None, :] + Xa @ rb.slope.T  # (N, K)
    rho = np.zeros((K, m))  # raw previous outputs seen by each rule
    own = np.zeros(K, dtype=bool)  # fired at the previous step with w >= w_own_history
    local = rb.recurrence == "local"
    out = np.empty(Xa.shape[0])
    for t in range(Xa.shape[0]):
        q = q_all[t]
        act = _active(rb, q, cut)
        idx = np.flatnonzero(act)
        w = _strength(rb, q[idx])
        take_net = idx if not local else idx[~own[idx]]
        rho[take_net] = hist
        yk = static[t, idx] + np.einsum("km,km->k", rb.beta_rec[idx], rho[idx])
        sw = w.sum()
        yhat = float((w * yk).sum() / sw) if sw > 0.0 else 0.0
        rho[idx, 1:] = rho[idx, :-1]
        rho[idx, 0] = yk
        own[:] = False
        own[idx] = w >= rb.w_own_history
        hist[1:] = hist[:-1]
        hist[0] = yhat
        out[t] = yhat
    return out
