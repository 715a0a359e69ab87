"""Feedback error learning (FEL) of the feed-forward network (the paper's eq. 17).

On-line, the network learns from the feedback controller (Kawato's feedback
error learning, ``rlwpr.md`` §5). At network tick t the input is the desired
state x_d(t) and the output ŷ(t) is the feed-forward torque. The pseudo-target
for that input is

    ỹ_d(t) = ŷ(t) + τ_PD(t+1)                                   (eq. 17)

with τ_PD = K_P(c)(q_d − q) + K_D(c)(q̇_d − q̇) the PD part of the feedback of
eq. 2 *without* the gravity term ĝ(q) (gravity compensation is a model term
of its own; the network learns the gravity-free torque of eq. 3 plus whatever
the nominal gravity model gets wrong). The one-tick shift is the delay
between applying a torque and seeing its effect in the error. Because the
update for tick t needs τ_PD of tick t+1, the previous input and output are
kept for one tick.

The scheme (one network time step per tick, exactly). With ticks every
``period`` seconds (100 Hz by default, see :mod:`rlwpr.control.feedforward`),
at tick k, with τ_PD(k) the PD torque of this control step:

1. learn the pending pair of tick k−1: ``model.update(x_d(k−1), ỹ_d(k−1))``
   with ``ỹ_d(k−1) = ŷ(k−1) + gain·τ_PD(k)``. For an :class:`rlwpr.RLWPR`
   this *is* the network's time step k−1: its recurrent state at that moment
   is the state ŷ(k−1) was predicted from (nothing has advanced it since), so
   the pair is learned with the right history, and ``update`` advances time
   by one step;
2. predict the feed-forward of tick k *without advancing time*: ŷ(k) from
   x_d(k) and the state after step k−1. It is applied (held) until tick k+1
   and kept, with x_d(k), as the pending pair.

So the network is always one step behind the feed-forward it has emitted,
and advances exactly once per tick (at the first tick after a reset there is
nothing to learn yet: only step 2). Step 2 is ``predict_one(x, advance=False)``,
which resolves every RF's recurrent input exactly as a step would (an RF not
evaluated at the previous tick takes the network's previous output) and
stores nothing. One approximation remains: after ``update`` the recurrent
history holds the output *fitted* with the updated parameters (what RLWPR's
``update`` pushes, as in off-line training), not the ŷ(k−1) that was
applied; they differ by the share of τ_PD(k) learned in that one update.

The learning rate is the network's own (its RLS forgetting and distance
metric learning); ``gain`` (default 1, the paper's eq. 17) scales τ_PD in the
pseudo-target. ``pd_average=True`` uses the mean τ_PD over the control steps
of (t_{k−1}, t_k] instead of the sample at t_k (the same at the control rate).
The last pending pair of a trajectory is dropped at :meth:`FELFeedForward.reset`.

New receptive fields (``init_S2``). FEL adapts a network trained off-line on
many movements, along one path repeated over and over. Where the path leaves
the training data the network creates RFs, and such an RF learns its linear
model from a short stretch of that one path: inputs that hardly vary and move
together, and torque changes caused by q̈ (not an input) put on tiny changes of
q. Each PLS projection's slope is Σ w s y / (init_S2 + Σ w s²); with the
library's init_S2 = 1e-10 it is the ratio of two tiny numbers, and the RF is
trustworthy after 2n updates. In the E3 experiment such RFs broke the torque
limits (0.2.0 full run): one created at the start of the movement reached
normalised slopes of ~900 on q after 57 updates and, the strongest RF near the
path, predicted −339 N m (joint 2, 0.58 s into repetition 1); one created at
the hold position (flat in q by the metric copied from a trained neighbour) was
active at 0.94 at the start of the next repetition, 2.2 rad away, and one
sample there turned it to −148 N m (joint 1, repetition 48). ``init_S2``
(E3: 1.0, in normalised units one sample of unit spread) is set on the network
(:meth:`rlwpr.LWPR.set_init_S2`) before learning: a ridge prior on the slopes
of every RF and projection created on-line, negligible for the RFs of the
off-line training. ``None`` (the default) leaves the network as it is.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .feedforward import Desired, NetworkFeedForward

__all__ = ["FELFeedForward", "predict_no_advance", "pseudo_target"]

FloatArray = NDArray[np.float64]


def pseudo_target(y_hat: ArrayLike, tau_pd_next: ArrayLike, gain: float = 1.0) -> FloatArray:
    """Eq. (17): ỹ_d(t) = ŷ(t) + gain·τ_PD(t+1), (n,) [N m]."""
    return np.asarray(y_hat, dtype=np.float64) + gain * np.asarray(tau_pd_next, dtype=np.float64)


def predict_no_advance(model: Any, x: FloatArray, cutoff: float = 0.001) -> FloatArray:
    """The network's prediction at ``x`` without moving a recurrent network's time.

    LWPR: ``model.predict(x)``. RLWPR: ``predict_one(x, advance=False)``.
    """
    if callable(getattr(model, "predict_one", None)):
        return np.asarray(model.predict_one(x, cutoff, advance=False), dtype=np.float64)
    return np.asarray(model.predict(x, cutoff), dtype=np.float64)


class FELFeedForward(NetworkFeedForward):
    """A network feed-forward that learns on-line by feedback error learning (RLWPR_FEL).

    Same arguments as :class:`~rlwpr.control.feedforward.NetworkFeedForward`, plus:

    Args:
        gain: factor on τ_PD in the pseudo-target of eq. 17 (1 = the paper).
        pd_average: use the mean τ_PD over the last network period.
        enabled: learn (True) or behave like the frozen network but with the
            one-step-behind timing (False; for tests).
        init_S2: if given, set on the model (``model.set_init_S2(init_S2)``)
            before learning: the ridge prior on the slopes of RFs created on-line
            (module docstring). ``None``: the model's own.

    The controller must call :meth:`learn` with τ_PD of each control step
    before calling the module (``CoactivationController`` does).
    """

    learning = True

    def __init__(self, model: Any, inputs: str | Sequence[str] = "q_d,qd_d",
                 period: float | None = 0.01, cutoff: float = 0.001, gain: float = 1.0,
                 pd_average: bool = False, enabled: bool = True,
                 init_S2: float | None = None) -> None:
        super().__init__(model, inputs, period, cutoff)
        if not np.isfinite(gain):
            raise ValueError(f"gain must be finite, got {gain}")
        if init_S2 is not None:
            if not callable(getattr(model, "set_init_S2", None)):
                raise TypeError(f"init_S2 is given but {type(model).__name__} has no PLS "
                                "projections (no set_init_S2)")
            model.set_init_S2(init_S2)
        self.init_S2 = init_S2
        self.gain = float(gain)
        self.pd_average = bool(pd_average)
        self.enabled = bool(enabled)
        self.n_updates = 0
        self._pending: tuple[FloatArray, FloatArray] | None = None
        self._pd_last: FloatArray | None = None
        self._pd_sum = np.zeros(self.n)
        self._pd_count = 0
        self.sum_abs_pd = 0.0

    def reset(self) -> None:
        """Start a trajectory; the pending pair of the previous one is dropped."""
        super().reset()
        self._pending = None
        self._pd_last = None
        self._pd_sum[:] = 0.0
        self._pd_count = 0

    def learn(self, t: float, tau_pd: FloatArray) -> None:
        """Record τ_PD(t) (n,) [N m] of this control step (used at the next tick)."""
        self._pd_last = tau_pd
        if self.pd_average:
            self._pd_sum += tau_pd
            self._pd_count += 1

    def __call__(self, t: float, desired: Desired) -> FloatArray:
        """τ_FF (n,) [N m]; at a tick: learn the pending pair, then predict (module docstring)."""
        if not self._clock.tick(t):
            return self._held
        model = self.model
        pend = self._pending
        pd = self._pd_last
        if self.pd_average and self._pd_count:
            pd = self._pd_sum / self._pd_count
        # consume this tick's τ_PD and pending pair before learning: if the update
        # refuses a bad sample (NaN, overflow), the next tick starts clean
        self._pd_sum[:] = 0.0
        self._pd_count = 0
        self._pd_last = None
        self._pending = None
        if pend is not None:
            x_prev, y_prev = pend
            if self.enabled and pd is not None:
                model.update(x_prev, pseudo_target(y_prev, pd, self.gain))
                self.n_updates += 1
                self.sum_abs_pd += float(np.abs(pd).sum())
            elif self.recurrent:
                model.predict_one(x_prev, self.cutoff)  # keep one step per tick
        x = self.network_input(desired)
        y = predict_no_advance(model, x, self.cutoff)
        self._pending = (x, y)
        self._held = y
        self.n_ticks += 1
        return y
