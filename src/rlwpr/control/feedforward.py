"""Feed-forward torque modules τ_FF behind one interface (the paper's eq. 1 and 3).

Every module is a :class:`FeedForward`: ``ff(t, desired) -> τ_FF`` (n,) [N m]
on the desired state ``desired = (q_d, q̇_d, q̈_d)`` at time t [s], and
``ff.reset()`` at the start of every trajectory (a repetition of E3). A module
that learns on-line also has ``ff.learn(t, τ_PD)``; the controller
(:class:`rlwpr.control.CoactivationController`) calls it with the PD part of
the feedback of the *same* control step, just before ``ff(t, desired)``.

The choices of ``puma560-and-experiments.md`` §2:

* :class:`NoFeedForward` — τ_FF = 0 (pure PD + gravity compensation);
* :class:`RNEFeedForward` — recursive Newton-Euler of the controller's
  *nominal* model on the desired state, gravity-free (eq. 3:
  B(q_d)q̈_d + C(q_d, q̇_d)q̇_d + F q̇_d), the paper's "RNE" baseline;
* :class:`NetworkFeedForward` — a trained network, frozen (RLWPR_OFF): an
  :class:`rlwpr.RLWPR` on (q_d, q̇_d) or an :class:`rlwpr.LWPR` on
  (q_d, q̇_d, q̈_d), or any network with the same methods;
* :class:`rlwpr.control.fel.FELFeedForward` — the same, learning on-line by
  feedback error learning (eq. 17, RLWPR_FEL).

Network time step. A network may run slower than the control loop:
``period`` [s] (default 0.01 s, 100 Hz, the sample time of the training data)
is the time between *network ticks*. At a tick the network is evaluated on
the desired state of that control step and its output is held constant
(zero-order hold) until the next tick. An :class:`~rlwpr.RLWPR` must tick at
the rate it was trained at, because its recurrence ŷ(n−1) → ŷ(n) is one
sample of the training data: with 100 Hz training data and a 1 kHz control
loop it ticks every 10th control step (``period=0.01``), exactly once per
tick (one ``predict_one`` — or, when learning, one ``update`` — per tick).
The hold delays the feed-forward by half a period on average (5 ms at
100 Hz); no interpolation is done, because the controller only knows the
desired state up to the current instant. A non-recurrent :class:`~rlwpr.LWPR`
can tick at the control rate (``period=None``: every call is a tick).
Ticks are placed on a grid of ``period`` anchored at the first call after
:meth:`reset`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..robots.model import Robot

__all__ = [
    "INPUT_FIELDS",
    "FeedForward",
    "LearningFeedForward",
    "NetworkFeedForward",
    "NoFeedForward",
    "RNEFeedForward",
    "TickClock",
]

FloatArray = NDArray[np.float64]
Desired = tuple[FloatArray, FloatArray, FloatArray]

#: Names of the parts of the desired state a network may take as input.
INPUT_FIELDS = ("q_d", "qd_d", "qdd_d")


@runtime_checkable
class FeedForward(Protocol):
    """``tau_ff = ff(t, (q_d, qd_d, qdd_d))`` (n,) [N m]; ``ff.reset()`` starts a trajectory."""

    def reset(self) -> None: ...

    def __call__(self, t: float, desired: Desired) -> FloatArray: ...


@runtime_checkable
class LearningFeedForward(FeedForward, Protocol):
    """A feed-forward that learns from the feedback: ``ff.learn(t, tau_pd)`` before ``ff(t, …)``."""

    def learn(self, t: float, tau_pd: FloatArray) -> None: ...


class TickClock:
    """Decides which control steps are network ticks (see the module docstring).

    Args:
        period: time between ticks [s]; ``None`` or 0: every call is a tick.
    """

    def __init__(self, period: float | None) -> None:
        if period is not None and not (period >= 0 and math.isfinite(period)):
            raise ValueError(f"period must be None or finite and >= 0, got {period}")
        self.period = float(period) if period else 0.0
        self._next: float | None = None

    def reset(self) -> None:
        """The next call is a tick and anchors the grid."""
        self._next = None

    def tick(self, t: float) -> bool:
        """Whether the control step at time ``t`` [s] is a network tick."""
        if self.period == 0.0:
            return True
        nxt = self._next
        if nxt is None or t >= nxt - 1e-9 * max(1.0, abs(t)):
            base = t if nxt is None else nxt
            nxt = base + self.period
            if nxt <= t + 1e-12:  # fell behind by more than one period: re-anchor
                nxt = t + self.period
            self._next = nxt
            return True
        return False


class NoFeedForward:
    """τ_FF = 0 for an ``n``-joint robot."""

    def __init__(self, n: int) -> None:
        self.n = int(n)
        self._zero = np.zeros(self.n)

    def reset(self) -> None:
        """Nothing to reset."""

    def __call__(self, t: float, desired: Desired) -> FloatArray:
        """Zeros (n,) [N m]."""
        return self._zero


class RNEFeedForward:
    """Eq. (3) of the controller's nominal model on the desired state (the paper's "RNE").

    ``τ_FF = B(q_d)q̈_d + C(q_d, q̇_d)q̇_d + F q̇_d`` [+ Coulomb τ_c(q̇_d)] — Pinocchio's
    ``rnea`` on a gravity-free copy of the model (armature included) plus the
    model's friction; gravity is compensated in the feedback (eq. 2).

    Args:
        model: the controller's nominal robot.
        viscous: include viscous friction F q̇_d.
        coulomb: include the model's Coulomb friction at q̇_d (sign law).
        period: ``None`` (default): computed at every call; else held between
            ticks ``period`` seconds apart, like a network.
    """

    def __init__(self, model: Robot, viscous: bool = True, coulomb: bool = False,
                 period: float | None = None) -> None:
        self.model = model
        self.n = model.n
        self.viscous = bool(viscous)
        self.coulomb = bool(coulomb)
        self._m0 = pin.Model(model.pin_model)
        self._m0.gravity = pin.Motion.Zero()
        self._d0 = self._m0.createData()
        self._visc = np.array(model.viscous)
        self._cpos = np.array(model.coulomb_pos)
        self._cneg = np.array(model.coulomb_neg)
        self._clock = TickClock(period)
        self._held = np.zeros(self.n)

    def reset(self) -> None:
        """Start a trajectory (re-anchors the tick grid)."""
        self._clock.reset()

    def torque(self, desired: Desired) -> FloatArray:
        """τ_FF (n,) [N m] of the nominal model at ``desired`` (no hold)."""
        q_d, qd_d, qdd_d = desired
        tau = pin.rnea(self._m0, self._d0, q_d, qd_d, qdd_d)
        if self.viscous:
            tau = tau + self._visc * qd_d
        if self.coulomb:
            tau = tau + np.where(qd_d > 0, self._cpos, 0.0) + np.where(qd_d < 0, self._cneg, 0.0)
        return tau

    def __call__(self, t: float, desired: Desired) -> FloatArray:
        """τ_FF (n,) [N m] at time ``t`` [s] (held between ticks if a period is set)."""
        if self._clock.tick(t):
            self._held = self.torque(desired)
        return self._held


def parse_inputs(inputs: str | Sequence[str]) -> tuple[int, ...]:
    """``"q_d,qd_d"`` → indices into (q_d, q̇_d, q̈_d), validated."""
    keys = [s.strip() for s in inputs.split(",")] if isinstance(inputs, str) else list(inputs)
    if not keys:
        raise ValueError("no network inputs given")
    bad = [k for k in keys if k not in INPUT_FIELDS]
    if bad:
        raise ValueError(f"unknown network input(s) {bad}; choose from {INPUT_FIELDS}")
    return tuple(INPUT_FIELDS.index(k) for k in keys)


def is_recurrent(model: Any) -> bool:
    """Whether ``model`` is a recurrent network (has ``predict_one`` and ``reset``)."""
    return callable(getattr(model, "predict_one", None)) and callable(getattr(model, "reset", None))


class NetworkFeedForward:
    """A trained network as the feed-forward, frozen (RLWPR_OFF; or LWPR).

    At every network tick the input is built from the desired state (the
    parts named in ``inputs``, concatenated in that order) and the network's
    prediction is the feed-forward torque, held until the next tick.

    * recurrent (:class:`rlwpr.RLWPR`): ``model.predict_one(x)`` — one time
      step per tick; :meth:`reset` calls ``model.reset()`` (history 0: the
      arm starts at rest, where the gravity-free torque of eq. 3 is zero);
    * otherwise (:class:`rlwpr.LWPR`): ``model.predict(x)``.

    The network is used in place (not copied): pass a copy
    (``copy.deepcopy(model)``) to keep the original unchanged.

    Args:
        model: the network, n_in = 6·len(inputs) inputs, n outputs [N m].
        inputs: e.g. ``"q_d,qd_d"`` (RLWPR, 12-D) or ``"q_d,qd_d,qdd_d"`` (LWPR, 18-D).
        period: time between network ticks [s] (0.01 = 100 Hz, the training
            data's rate); ``None``: every control step.
        cutoff: activation cut-off of the predictions.
    """

    learning = False

    def __init__(self, model: Any, inputs: str | Sequence[str] = "q_d,qd_d",
                 period: float | None = 0.01, cutoff: float = 0.001) -> None:
        self.model = model
        self.inputs = parse_inputs(inputs)
        self.n = int(model.n_out)
        n_joint = self.n
        n_in = int(getattr(model, "n_in_raw", model.n_in))  # RLWPR: before its input history
        if n_in != n_joint * len(self.inputs):
            raise ValueError(
                f"the network has {n_in} inputs but {len(self.inputs)} input field(s) of "
                f"{n_joint} joints make {n_joint * len(self.inputs)}"
            )
        self.recurrent = is_recurrent(model)
        self.cutoff = float(cutoff)
        self._clock = TickClock(period)
        self._held = np.zeros(self.n)
        self._x = np.zeros(n_in)
        self.n_ticks = 0

    @property
    def period(self) -> float:
        """Time between network ticks [s] (0: every control step)."""
        return self._clock.period

    def reset(self) -> None:
        """Start a trajectory: network history reset (recurrent), tick grid re-anchored."""
        self._clock.reset()
        self._held = np.zeros(self.n)
        if self.recurrent:
            self.model.reset()

    def network_input(self, desired: Desired) -> FloatArray:
        """The network input x_d (n_in,) built from the desired state."""
        k = self.n
        x = self._x
        for j, i in enumerate(self.inputs):
            x[j * k:(j + 1) * k] = desired[i]
        return x.copy()

    def _predict(self, x: FloatArray) -> FloatArray:
        if self.recurrent:
            return np.asarray(self.model.predict_one(x, self.cutoff), dtype=np.float64)
        return np.asarray(self.model.predict(x, self.cutoff), dtype=np.float64)

    def __call__(self, t: float, desired: Desired) -> FloatArray:
        """τ_FF (n,) [N m] at time ``t`` [s]: the network output of the last tick."""
        if self._clock.tick(t):
            self._held = self._predict(self.network_input(desired))
            self.n_ticks += 1
        return self._held
