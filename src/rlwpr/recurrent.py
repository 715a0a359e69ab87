"""RLWPR: LWPR whose local models feed their own output back to themselves.

The seed paper's eq. (10) adds a recurrent term to each local model; this
implementation gives it a form that cannot cancel the local model
(``docs/rlwpr-e1.md`` argues the design and shows the measurements):

    ŷ_k(n) = f_k(x(n)) + g_k·β_rec,kᵀ ρ̃_k(n),   ρ̃_k = ρ_k − μ_ρ,k − Γ_k s_k(x(n)),

* f_k is the LWPR local model (PLS, or full RLS with ``local_model="rls"``) and
  learns the target y itself, exactly as LWPR would;
* ρ_k(n) are the m previous outputs (raw), μ_ρ,k their weighted mean and
  Γ_k s_k their regression on the RF's own PLS projections (RLS: on
  [x − c; 1]) — so ρ̃ is the part of the history that the local input cannot
  explain. The joint least-squares fit of y on (local input, ρ) splits exactly
  into f_k on y and β_rec on (y − f_k, ρ̃) (Frisch-Waugh-Lovell): β_rec is
  learned jointly with the local model, yet cannot trade off against its
  slopes (the old rule's failure: slopes up to 953 cancelling β_rec·ρ);
* β_rec is learned by the paper's weighted RLS with forgetting λ_rec (eqs.
  11-12, standard sign) on (ρ̃, y − f_k), regularised against covariance
  wind-up by virtual data scaled to the recurrent input's own power (eqs.
  13-16);
* the gate g_k ∈ {0, 1} opens only while the recurrent term's error
  (forgetting-discounted, free-running, with the parameters *before* each
  update) is below (1 − ``gate_margin``) times that of f_k alone: where
  recurrence does not help, the RF is plain LWPR.

The readings of the paper that ``rlwpr.md`` fixes, and this implementation follows:

* an RF not evaluated at the previous step (activation below the cut-off)
  takes the network's previous outputs as its missing history; after
  :meth:`RLWPR.reset` unseen history entries are 0 (no recurrent contribution);
* ``recurrence="global"``: every RF sees the network's previous outputs;
* P_rec starts at p0·I divided by the power of the RF's first recurrent input
  (ours: the prior on β_rec is then the same whatever the output's normalisation);
* with PLS local models, Γ_k takes part in ρ̃ only once the RF is mature (more than
  2n samples on its first projection, LWPR's own rule; ours: before, the only bound
  on a new RF's Γ was LWPR's absolute init_S2, which made β_rec's learning depend
  on the input normalisation);
* ``input_history`` (ours): the differences x_i(n) − x_i(n−L) of chosen inputs are
  inputs of the local models too (an output recurrence cannot differentiate its
  inputs); L = ``history_lag`` samples (default 1; ``rlwpr train`` sets it from a log's
  sample rate);
* streamed :meth:`RLWPR.update` on a fresh network estimates norms left None from
  its first ``norm_warmup`` samples, held back and then learned (ours);
* ``teacher_forcing=True`` (off-line training only): the history is the
  previous *targets*; predictions use the model's own outputs unless a
  series-parallel ``history`` is given (:meth:`RLWPR.predict_one`);
* regularisation: Δ² = Σλ^k w‖ρ̃‖² / (m Σλ^k w), virtual vectors
  γ_i = sqrt(alpha_reg)·Δ·e_i fed through the rank-one update of eq. (15) with
  weight λ_rec·w, either all i every step (``reg_schedule="all"``) or one i per
  step in turn with weight m·λ_rec·w (``"cyclic"``); ``alpha_reg=0`` turns it off.

Two guards that are ours, not the paper's, both documented and switchable:
``p_max`` bounds the largest diagonal element of P_rec (a numerical backstop so
that no inf can enter the state even with the regulariser off), and
``gain_max`` keeps Σ|β_rec| ≤ gain_max < 1, a sufficient condition for each
local recurrence to be stable (spectral radius of its companion matrix < 1).
"""

from __future__ import annotations

import itertools
import numbers
from collections.abc import Iterable, Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from . import _kernels as K
from . import _layout as L
from . import _params as P
from ._mixins import SaveAndRules
from .network import (
    _C,
    _F64,
    _ND,
    Array,
    Network,
    _bad,
    conf_code,
    network_class,
)

_network_update = Network.update
_BOX: list[Any] = []  # [widen_box, clip_to_box] entry points, once _box_entries ran


def _box_entries() -> list[Any]:
    """The compiled entry points (no type dispatch) of K.widen_box and K.clip_to_box for
    a C-contiguous (2, n) box and float64 vectors of any stride (the kernels check the
    lengths); called only with arguments of exactly these types."""
    if not _BOX:
        from numba import types as T

        box, v = T.float64[:, ::1], T.float64[:]
        _BOX[:] = [K.widen_box.compile((box, v)), K.clip_to_box.compile((v, box, v))]
    return _BOX
_RECURRENCE = {"local": 0, "global": 1}
_SCHEDULE = {"all": 0, "cyclic": 1}
_LOCAL_MODELS = {"pls": L.LM_PLS, "rls": L.LM_RLS}


def _check_not_arrays(sequences: Any, epochs: Any) -> None:
    """``fit(X, Y)`` written as for LWPR: say what fit takes (a list of trajectories)."""
    if isinstance(sequences, np.ndarray) or (not isinstance(epochs, numbers.Integral) and \
            np.ndim(epochs) > 0):
        got = (f"an array of shape {np.shape(sequences)}" if isinstance(sequences, np.ndarray)
               else "an array as its second argument (epochs)")
        raise _bad("RLWPR.fit takes a list of trajectories [(X_1, Y_1), (X_2, Y_2), ...], each "
                   f"in time order, not (X, Y); got {got}. For one trajectory write "
                   "fit([(X, Y)]); to cut a log into trajectories by an id column, "
                   "rlwpr.split_sequences(X, Y, ids)")


@network_class
class RLWPR(SaveAndRules, Network):
    """Recurrent LWPR (the seed paper's RLWPR network).

    ``RLWPR(n_in, n_out=1, order=1, recurrence="local", lambda_rec=0.999,
    alpha_reg=0.1, p0=100.0, teacher_forcing=False, **lwpr_params)``.

    Time matters: :meth:`reset` starts a trajectory; :meth:`update` and
    :meth:`predict_one` each advance time by one step; :meth:`predict_sequence`
    runs a whole trajectory from a reset state; :meth:`fit` presents whole
    trajectories in shuffled order. ``predict`` refuses unordered batches
    unless told that the batch is one trajectory (``sequence=True``).

    Extra parameters: ``order`` m (recurrent state size), ``recurrence``
    ("local" | "global"), ``lambda_rec``, ``alpha_reg`` (0 disables the
    regulariser), ``p0`` (P_rec starts at p0·I on normalised data),
    ``reg_schedule`` ("all" | "cyclic"), ``teacher_forcing``, ``p_max``,
    ``gain_max`` (None disables), ``nonneg_recurrence`` (keep β_rec ≥ 0: no
    sign-alternating local recurrence; off by default), ``gate_margin`` (the
    relative error reduction the recurrent term must achieve for an RF to use
    it, default 0.2; None: always used), ``local_model`` ("pls" as LWPR, or
    "rls" as RFWR, with ``init_P``), ``input_history`` (indices of inputs whose
    difference x_i(n) − x_i(n−L) the local models also see; then ``n_in``
    counts them and ``n_in_raw`` is what the caller gives; ``docs/algorithm/rlwpr.md``
    §1b), ``history_lag`` (that lag L in samples, default 1), ``norm_warmup``
    (samples a streamed :meth:`update` holds back to estimate norms left None,
    default 1000; 0: norms of 1). Unlike LWPR, ``template_projections``
    defaults to False: an RF created next to a trustworthy one copies its metric but
    starts with 2 projections.
    """

    #: BASE and RECURRENT of rlwpr._params (RECURRENT also changes template_projections'
    #: default to False: an RF created next to a trained one starts with 2 projections).
    _PARAMETERS: ClassVar[dict[str, P.Param]] = {**P.BASE, **P.RECURRENT}
    _DEFAULTS: ClassVar[dict[str, Any]] = P.defaults(_PARAMETERS)

    def __init__(self, n_in: int, n_out: int = 1, **params: Any) -> None:
        # the two parameters that shape the state arrays, checked before they are built
        T = self._PARAMETERS
        lm = T["local_model"].constraint.check("local_model", params.get("local_model", "pls"))
        self._m = int(T["order"].constraint.check("order", params.get("order", 1)))
        self._LM = _LOCAL_MODELS[lm]  # instance attribute: the local-model type of this network
        taps = T["input_history"].constraint.check("input_history",
                                                   params.get("input_history", ()))
        lag = int(T["history_lag"].constraint.check("history_lag",  # type: ignore[arg-type]
                                                    params.get("history_lag", 1)))
        if not isinstance(n_in, numbers.Integral) or isinstance(n_in, bool) or n_in < 1:
            raise _bad(f"n_in must be a positive integer, got {n_in!r}")
        if any(i >= n_in for i in taps):
            raise _bad(f"input_history indices must be < n_in = {n_in}, got {taps}")
        if taps:
            params = {**params, "input_history": taps}
        #: inputs the caller gives (x(n)); ``n_in`` is what the local models see: these
        #: plus one difference per ``input_history`` index (rlwpr.md §1b)
        self.n_in_raw = int(n_in)
        self._taps = np.array(taps, dtype=np.int64)
        #: the input history's lag L (``history_lag``) and a ring of the last L values of
        #: the ``input_history`` inputs: row (n mod L) holds x(n − L) at step n, every row
        #: x(0) after a trajectory's first step (the input constant before it)
        self._lag = lag
        self._xprev = np.zeros((lag, len(taps)))
        self._xpos = 0
        self._have_prev = False
        super().__init__(int(n_in) + len(taps), n_out, **params)
        self._xa = np.zeros(self.n_in)
        # the box of the network inputs learned from (rlwpr.md §1c): lo > hi while
        # nothing is learned; (−inf, +inf) when unknown (a file written without it).
        # Row 0 lo, row 1 hi (one array: the compiled widen and clip take it whole).
        self._box = np.array([np.full(self.n_in, np.inf), np.full(self.n_in, -np.inf)])
        self._clip = self._params["outside"] == "clip"
        # streamed warm-up (rlwpr.md §1, "Streaming and the norms"): held-back samples
        # and resets of a fresh network whose norms are still to be estimated
        self._warm: list[tuple[Array, Array] | tuple[None, Array | None]] | None = (
            [] if any(self._norm_auto) and self._params["norm_warmup"] > 0 else None)
        self._warm_n = 0

    def _order(self) -> int:
        return self._m

    def _extra_prm(self, prm: Array, v: Mapping[str, Any]) -> None:
        prm[L.P_REC_MODE] = _RECURRENCE[v["recurrence"]]
        prm[L.P_REG_SCHEDULE] = _SCHEDULE[v["reg_schedule"]]
        prm[L.P_TEACHER] = v["teacher_forcing"]
        prm[L.P_LAMBDA_REC] = v["lambda_rec"]
        prm[L.P_ALPHA_REG] = v["alpha_reg"]
        prm[L.P_P0_REC] = v["p0"]
        prm[L.P_PREC_MAX] = v["p_max"]
        # Σ|β_rec| ≤ gain_max < 1 is what makes the guard a stability condition (module doc)
        prm[L.P_REC_GAIN_MAX] = 0.0 if v["gain_max"] is None else v["gain_max"]
        prm[L.P_RLS_P0] = v["init_P"]
        prm[L.P_W_OWN] = v["w_own_history"]
        prm[L.P_REC_NONNEG] = v["nonneg_recurrence"]
        prm[L.P_REC_GATE] = -1.0 if v["gate_margin"] is None else v["gate_margin"]

    @property
    def order(self) -> int:
        """Recurrence order m."""
        return self._m

    # ------------------------------------------------------------------ input history
    @property
    def input_history(self) -> tuple[int, ...]:
        """Indices of the inputs whose difference x_i(n) − x_i(n−L) the local models also
        see (L = :attr:`history_lag`)."""
        return tuple(int(i) for i in self._taps)

    @property
    def history_lag(self) -> int:
        """The input history's lag L in samples (``history_lag``, rlwpr.md §1b)."""
        return self._lag

    def with_input_history(self, X: ArrayLike) -> Array:
        """One trajectory's network inputs (N, n_in): X (N, n_in_raw) followed by the
        difference x_i(n) − x_i(n−L) (L = ``history_lag``) of every ``input_history``
        input i; for n < L it is x_i(n) − x_i(0) (the input taken as constant before the
        trajectory, as after :meth:`reset`), so 0 at the first row. What the local models
        and the rules (``rlwpr.fuzzy``) see."""
        Xv = self._batch(X, self.n_in_raw, "X")
        if not len(self._taps):
            return Xv
        V = Xv[:, self._taps]
        back = np.maximum(np.arange(Xv.shape[0]) - self._lag, 0)  # row n − L, at least 0
        return np.hstack([Xv, V - V[back]])

    def _x_net(self, x: ArrayLike) -> Array:
        """One sample's network input (validated), from the stream's last L inputs (the
        stream's state unchanged: :meth:`_advance_input` moves it)."""
        xv = self._vec(x, self.n_in_raw, "x")
        xa, t, r = self._xa, self._taps, self.n_in_raw
        xa[:r] = xv
        hist = xa[r:]
        if self._have_prev:  # x(n) − x(n − L), into the preallocated input (no allocation)
            np.take(xv, t, out=hist)
            hist -= self._xprev[self._xpos]
        else:
            hist[:] = 0.0
        return xa

    def _advance_input(self, xv: Array) -> None:
        """The raw input xv (n_in_raw,), already validated, joins the stream's last L
        inputs (the oldest leaves the ring)."""
        t = self._taps
        if self._have_prev:
            np.take(xv, t, out=self._xprev[self._xpos])
        else:  # a trajectory's first step: x(n) = x(0) for every n < 0 too
            self._xprev[:] = xv[t]
            self._have_prev = True
        self._xpos = (self._xpos + 1) % self._lag

    def _set_input_state(self, Xv: Array) -> None:
        """The stream's input ring after the trajectory of network inputs Xv (N, n_in),
        as :meth:`_advance_input` would have left it (N ≥ 1)."""
        N, L = Xv.shape[0], self._lag
        ms = np.arange(N - L, N)
        self._xprev[ms % L] = Xv[np.maximum(ms, 0)][:, self._taps]
        self._xpos = N % L
        self._have_prev = True

    # ------------------------------------------------------------------ streaming warm-up
    @property
    def warming_up(self) -> bool:
        """True while streamed samples are held back to estimate the norms (``norm_warmup``)."""
        return self._warm is not None and self._warm_n > 0

    def update(self, x: ArrayLike, y: ArrayLike, out: Array | None = None) -> Array:
        """Learn one sample, one time step (rlwpr.md §1); returns the prediction made
        while learning.

        On a fresh network with ``norm_in`` or ``norm_out`` None (estimate them), the
        first ``norm_warmup`` samples (default 1000) are held back, with the
        :meth:`reset` calls between them: the prediction returned is that of the
        empty network (0). At the ``norm_warmup``-th sample the norms left None
        become those samples' standard deviations (as :meth:`fit` sets them from its
        data) and every held-back sample is learned, in order, with its resets; from
        then on each update learns at once. :meth:`end_warmup` ends it early. Why:
        streamed with norms of 1 the output's and inputs' scales set the receptive
        fields' widths and the recurrent rule's prior (``docs/algorithm/rlwpr.md``
        §6). ``norm_warmup=0``: norms of 1, as LWPR.
        """
        if not len(self._taps):
            if self._warm is None:  # the common call: straight to Network.update's fast path
                r = _network_update(self, x, y, out)
                if type(x) is _ND and x.ndim == 1 and x.dtype is _F64:  # _seen, inlined
                    (_BOX or _box_entries())[0](self._box, x)
                else:
                    self._seen(x)
                return r
            return self._update_net(x, y, out)
        x = self._x_net(x)
        self._vec(y, self.n_out, "y")  # bad y: refused before the input state moves
        r = self._update_net(x, y, out)
        self._advance_input(x[:self.n_in_raw])
        return r

    def _seen(self, x: ArrayLike) -> None:
        """Widen the input box to a learned network input x (n_in,) (rlwpr.md §1c)."""
        if not (type(x) is _ND and x.dtype is _F64 and x.ndim == 1):
            x = np.asarray(x, dtype=np.float64).reshape(-1)
        (_BOX or _box_entries())[0](self._box, x)

    def _seen_rows(self, X: Array) -> None:
        """Widen the input box to learned network inputs X (N, n_in)."""
        if len(X):
            self._seen(X.min(0))
            self._seen(X.max(0))

    @property
    def input_box(self) -> tuple[Array, Array]:
        """(lo, hi), each (n_in,): per network input (with its input-history differences)
        the smallest and largest value learned from, user units; with ``outside="clip"``
        a prediction's inputs are clipped into it (rlwpr.md §1c). lo > hi (±inf) before
        anything is learned; (−inf, +inf) for a model loaded from a file written without
        it (nothing clipped)."""
        return self._box[0].copy(), self._box[1].copy()

    def _learn_batch(self, X: Array, Y: Array) -> Array:
        out = super()._learn_batch(X, Y)
        self._seen_rows(X)
        return out

    def _predict(self, X: ArrayLike, cutoff: float, return_conf: bool, advance: bool,
                 out: Array | None = None):
        """Network._predict at the inputs clipped into the input box (``outside="clip"``,
        once something is learned); a bad X is left to Network._predict to refuse."""
        if self._clip:
            if not (type(X) is _ND and X.dtype is _F64):
                self._check_feature_names(X)  # before a table's names are lost
                try:
                    X = np.asarray(X, dtype=np.float64)
                except (TypeError, ValueError):
                    return super()._predict(X, cutoff, return_conf, advance, out)
            if X.ndim == 1:  # one sample: compiled, into this thread's buffer
                buf = getattr(self._tls, "xc", None)
                if buf is None or buf.shape[0] != self.n_in:
                    buf = self._tls.xc = np.empty(self.n_in)
                if (_BOX or _box_entries())[1](X, self._box, buf):
                    X = buf
                # else a NaN / inf or a wrong length: refused below, not clipped
            elif (X.ndim == 2 and X.shape[1] == self.n_in and self._box[0, 0] <= self._box[1, 0]
                  and np.isfinite(X).all()):  # (a NaN / inf is refused below)
                X = np.clip(X, self._box[0], self._box[1])
        return super()._predict(X, cutoff, return_conf, advance, out)

    def jacobian(self, x: ArrayLike, cutoff: float = 0.001) -> Array:
        """∂ŷ/∂x at one network input x (n_in,), as :meth:`Network.jacobian
        <rlwpr.network.Network.jacobian>`; with ``outside="clip"`` that of the clipped
        network: taken at the clipped input, 0 along every input outside the box."""
        if not (self._clip and self._box[0, 0] <= self._box[1, 0]):
            return super().jacobian(x, cutoff)
        self._check_x(x)  # NaN / inf refused, not clipped finite
        xv = self._vec(x, self.n_in, "x")
        lo, hi = self._box
        J = super().jacobian(np.clip(xv, lo, hi), cutoff)
        J[:, (xv < lo) | (xv > hi)] = 0.0
        return J

    def _update_net(self, x: ArrayLike, y: ArrayLike, out: Array | None) -> Array:
        if self._warm is None:
            r = super().update(x, y, out)
            self._seen(x)
            return r
        xv = self._vec(x, self.n_in, "x").copy()
        yv = self._vec(y, self.n_out, "y").copy()
        buf = np.empty(self.n_out) if out is None else self._check_out(out)
        with self._writer:
            if self._warm_n == 0 and not (self.n_data == 0 and not any(self.num_rfs)):
                self._warm = None  # not fresh (loaded, or fitted): nothing to estimate
                r = super().update(xv, yv, buf)
                self._seen(xv)
                return r
            for v, name in ((xv, "x"), (yv, "y")):  # held back: refused now, not at replay
                if not np.isfinite(v).all():
                    raise _bad(f"{name} contains NaN or inf")
                if not (np.abs(v) <= K.VALUE_MAX).all():
                    raise _bad(f"{name} is too large: |{name}| must be <= {K.VALUE_MAX:g}")
            self._warm.append((xv, yv))
            self._warm_n += 1
            if self._warm_n < int(self._params["norm_warmup"]):
                self._predict(xv, 0.001, False, advance=True, out=buf)
                return buf
            p = self._end_warmup()
            buf[:] = p
        return buf

    def end_warmup(self) -> None:
        """End the streamed warm-up now: estimate the norms from the samples held back
        so far and learn them (nothing happens if none are held back)."""
        with self._writer:
            if self._warm is not None and self._warm_n > 0:
                self._end_warmup()
            self._warm = None

    def _end_warmup(self, X_more: Array | None = None, Y_more: Array | None = None) -> Array:
        """Norms from the held-back samples (and X_more, Y_more: the data of a ``fit``
        that follows a streamed start), then learn the held-back samples in order with
        their resets; returns the last prediction made while learning."""
        assert self._warm is not None
        items = self._warm
        X = np.array([x for x, _ in items if x is not None])
        Y = np.array([y for x, y in items if x is not None])
        if X_more is not None and Y_more is not None:
            X, Y = np.vstack([X, X_more]), np.vstack([Y, Y_more])
        Network._estimate_norms(self, X, Y)  # raises having changed nothing (buffer kept)
        self._warm = None
        self._warm_n = 0
        last = np.zeros(self.n_out)
        run_x: list[Array] = []
        run_y: list[Array] = []

        def flush() -> None:
            nonlocal last
            if run_x:
                last = self._learn_batch(np.array(run_x), np.array(run_y))[-1]
                run_x.clear()
                run_y.clear()

        K.reset_recurrence(self._S, self._lay, np.zeros((self.n_out, self._m)))
        for xi, yi in items:
            if xi is None:
                flush()
                K.reset_recurrence(self._S, self._lay, self._history(yi, "y_prev"))
            else:
                run_x.append(xi)
                run_y.append(yi)
        flush()
        return last

    def _estimate_norms(self, X: Array, Y: Array) -> None:
        if len(self._taps) and X.ndim == 2 and X.shape[1] == self.n_in_raw:
            # rows of several trajectories: the differences across their boundaries are
            # wrong, a negligible share of the standard deviation
            X = self.with_input_history(X)
        if self._warm is not None and self._warm_n > 0:  # fit after a streamed start
            with self._writer:
                self._end_warmup(X, Y)
        self._warm = None
        super()._estimate_norms(X, Y)

    # ------------------------------------------------------------------ time
    def reset(self, y_prev: ArrayLike | None = None) -> None:
        """Start a new trajectory.

        y_prev: the outputs before the trajectory's first step, user units —
        shape (n_out,) (the same value for all m steps back) or (m, n_out) (most
        recent first). Default 0: the system was at rest (for inverse dynamics
        from rest the torque of eq. 3 is 0). Every RF takes this history.
        """
        y0 = self._history(y_prev, "y_prev")
        self._have_prev = False  # the input is taken as constant before the trajectory
        self._xpos = 0
        with self._writer:
            if self._warm is not None:  # replayed at the warm-up's end
                self._warm.append((None, None if y_prev is None else
                                   np.array(y_prev, dtype=float)))
            K.reset_recurrence(self._S, self._lay, y0)

    def _history(self, h: ArrayLike | None, name: str) -> Array:
        """Validated past outputs (n_out,) or (m, n_out) → normalised (n_out, m)."""
        if h is None:
            return np.zeros((self.n_out, self._m))
        a = np.asarray(h, dtype=float) if not isinstance(h, np.ndarray) else h.astype(float)
        if self.n_out == 1 and a.shape == (self._m,):
            a = a.reshape(self._m, 1)
        elif a.shape in ((self.n_out,), ()):
            a = np.broadcast_to(a, (self._m, self.n_out))
        if a.shape != (self._m, self.n_out):
            raise _bad(f"{name} must have shape ({self.n_out},) or ({self._m}, "
                       f"{self.n_out}), got {a.shape}")
        if not np.isfinite(a).all():
            raise _bad(f"{name} contains NaN or inf")
        return (a / self.norm_out).T.copy()

    def predict_one(self, x: ArrayLike, cutoff: float = 0.001, return_conf: bool = False,
                    advance: bool = True, out: Array | None = None,
                    history: ArrayLike | None = None, conf_form: str = "c"
                    ) -> Array | tuple[Array, Array]:
        """Predict at one input (no learning) and, by default, advance time one step.

        ``return_conf``/``conf_form``: the one-sigma confidence, as
        :meth:`Network.predict <rlwpr.network.Network.predict>`.

        ``advance=False`` looks at what the next step would give, recurrent
        inputs resolved exactly as a step would, but changes no recurrent state
        (the feedback-error-learning loop predicts, then learns that same step).
        ``out``: a float64 array (n_out,) to write the prediction into.

        ``history``: *series-parallel* prediction. The known true previous
        outputs, shape (n_out,) or (m, n_out) most recent first (user units):
        every RF takes them as its recurrent input for this step, instead of the
        network's own past outputs (free-running, the default, what a controller
        gets). Use it to evaluate a one-step-ahead predictor when the true past
        output is measured; it is not a model of the output on its own (see
        ``docs/rlwpr-e1.md``: in E1 plain persistence of the true past torque
        beats any model given it).
        """
        if conf_form is not _C:
            return_conf = conf_code(return_conf, conf_form)
        if not (type(x) is np.ndarray and x.ndim == 1):
            arr = np.asarray(x) if not isinstance(x, np.ndarray) else x
            if arr.ndim > 1:
                raise _bad(f"x must be one sample of shape ({self.n_in},), got {arr.shape}")
        if advance is not False and advance is not True \
                and not isinstance(advance, np.bool_):  # "no" would be truthy: advancing
            raise TypeError(f"advance must be True or False, got {advance!r}")
        if len(self._taps):
            x = self._x_net(x)
        if history is not None:
            h = self._history(history, "history")
            self._check_x(x)
            self._check_cutoff(cutoff)
            K.reset_recurrence(self._S, self._lay, h)
        r = self._predict(x, cutoff, return_conf, advance=bool(advance), out=out)
        if len(self._taps) and advance:
            self._advance_input(x[:self.n_in_raw])
        return r

    def _check_x(self, x: ArrayLike) -> None:
        a = np.asarray(x, dtype=float)
        if a.shape != (self.n_in,):
            raise _bad(f"x must have shape ({self.n_in},), got {a.shape}")
        if not np.isfinite(a).all():
            raise _bad("x contains NaN or inf")

    def predict_sequence(self, X: ArrayLike, cutoff: float = 0.001,
                         return_conf: bool = False,
                         y_prev: ArrayLike | None = None,
                         history: ArrayLike | None = None, conf_form: str = "c"
                         ) -> Array | tuple[Array, Array]:
        """Predict a whole trajectory X (N, n_in), in time order, from a reset state
        (``reset(y_prev)``). ``conf_form``: as :meth:`predict_one`.

        Free-running by default (the recurrent input is the network's own past
        output). ``history``: the true outputs Y (N, n_out) of this trajectory
        for a *series-parallel* prediction: step n takes Y[n−1], …, Y[n−m] as its
        recurrent input (``y_prev`` before the first step), as
        ``predict_one(x, history=...)``.

        Leaves the network at the end of the trajectory (call :meth:`reset`
        before starting another one with :meth:`predict_one`).
        """
        return_conf = conf_code(return_conf, conf_form)
        Xv = self.with_input_history(X)
        r = self._predict_seq(Xv, cutoff, return_conf, y_prev, history)
        if len(self._taps) and len(Xv):
            self._set_input_state(Xv)
        return r

    def _predict_seq(self, X: Array, cutoff: float, return_conf: bool,
                     y_prev: ArrayLike | None, history: ArrayLike | None
                     ) -> Array | tuple[Array, Array]:
        """:meth:`predict_sequence` on network inputs (with their input history)."""
        Xv = self._batch(X, self.n_in, "X")
        if history is None:
            with self._writer:  # reset and trajectory as one call: no other update in between
                self.reset(y_prev)
                return self._predict(Xv, cutoff, return_conf, advance=True)
        Yh = self._batch(history, self.n_out, "history")
        if Yh.shape[0] != Xv.shape[0]:
            raise _bad(f"X and history lengths differ ({Xv.shape[0]} != {Yh.shape[0]})")
        self._check_cutoff(cutoff)
        m = self._m
        past = np.zeros((Xv.shape[0] + m, self.n_out))
        past[:m] = (self._history(y_prev, "y_prev").T * self.norm_out)[::-1]
        past[m:] = Yh
        out = np.empty((Xv.shape[0], self.n_out))
        conf = np.empty_like(out)
        with self._writer:
            self.reset(y_prev)
            for i in range(Xv.shape[0]):
                K.reset_recurrence(self._S, self._lay,
                                   (past[i:i + m][::-1] / self.norm_out).T.copy())
                r = self._predict(Xv[i], cutoff, return_conf or True, advance=True)
                out[i], conf[i] = r  # type: ignore[misc]
        return (out, conf) if return_conf else out

    def predict(self, X: ArrayLike, cutoff: float = 0.001, return_conf: bool = False,
                *, sequence: bool | None = None, conf_form: str = "c"
                ) -> Array | tuple[Array, Array]:
        """Only with ``sequence=True``: X is one trajectory, predicted from a reset state.

        A recurrent network's output depends on what came before, so an
        unordered batch has no meaning: use :meth:`predict_sequence`, or
        :meth:`predict_one` step by step.
        """
        if sequence is not True:
            raise _bad("RLWPR is recurrent: predict(X) needs sequence=True (X is one trajectory "
                       "in time order, predicted from a reset state); or use "
                       "predict_sequence(X), or predict_one(x) step by step")
        return self.predict_sequence(X, cutoff, return_conf, conf_form=conf_form)

    # ------------------------------------------------------------------ learning
    def _check_sequences(self, sequences: Iterable[Any]) -> list[tuple[Array, Array]]:
        """Validated (X, Y) pairs of equally long float arrays; ValueError naming the
        first bad sequence, or if there is none."""
        seqs = []
        for i, item in enumerate(sequences):
            try:
                Xs, Ys = item
            except (TypeError, ValueError):
                raise _bad(f"sequence {i} must be a pair (X, Y)") from None
            Xv = self._net_batch(Xs, f"X of sequence {i}")
            Yv = self._batch(Ys, self.n_out, f"Y of sequence {i}")
            if Xv.shape[0] != Yv.shape[0]:
                raise _bad(f"sequence {i}: X and Y lengths differ ({Xv.shape[0]} != "
                           f"{Yv.shape[0]})")
            seqs.append((Xv, Yv))
        if not seqs:
            raise _bad("no sequences given")
        return seqs

    def _net_batch(self, X: ArrayLike, name: str) -> Array:
        """One trajectory's inputs (N, n_in_raw) → its network inputs (N, n_in)."""
        if not len(self._taps):
            return self._batch(X, self.n_in, name)
        try:
            return self.with_input_history(X)
        except ValueError as exc:
            raise _bad(f"{name}: {exc}") from None

    def fit(self, sequences: Iterable[tuple[ArrayLike, ArrayLike]], epochs: int = 1,  # type: ignore[override]
            shuffle: bool = True, seed: int | None = 0, presentation: str = "sequences",
            burn_in: int = 10) -> RLWPR:
        """Learn from whole trajectories: a list of (X_i, Y_i), each in time order.

        ``presentation="sequences"`` (default): every epoch presents the
        trajectories in a seeded random order, each from a reset state, in time
        order within each. ``presentation="samples"``: every epoch presents the
        samples of all trajectories in a seeded random order, as LWPR sees them;
        before each update the network runs free over the ``burn_in`` samples
        before it in its trajectory, so that the recurrent input is its own
        current free-running output (:class:`SampleOrder`; why:
        ``docs/rlwpr-e1.md`` §4). Before the first update, norm_in / norm_out
        left as None become the data's standard deviations.
        """
        _check_not_arrays(sequences, epochs)
        if presentation not in ("sequences", "samples"):
            raise _bad(f"presentation must be 'sequences' or 'samples', got {presentation!r}")
        if presentation == "samples":
            so = SampleOrder(self, sequences, burn_in=burn_in, seed=seed, shuffle=shuffle)
            so.learn(self._check_epochs(epochs) * so.n_samples)
            self._guard([(X, Y, None) for X, Y in so.sequences])
            return self
        seqs = self._check_sequences(sequences)
        epochs = self._check_epochs(epochs)
        rng = self._rng(seed)
        with self._writer:
            self._estimate_norms(np.concatenate([s[0] for s in seqs]),
                                 np.concatenate([s[1] for s in seqs]))
            for _ in range(epochs):
                order = rng.permutation(len(seqs)) if shuffle else range(len(seqs))
                for i in order:
                    self.reset()
                    self._learn_batch(*seqs[i])
        self._guard([(X, Y, None) for X, Y in seqs])
        return self

    def guard_recurrence(self, sequences: Iterable[tuple[ArrayLike, ...]]) -> list[bool]:
        """Network-level guard (ours): never worse than the feed-forward part, free-running.

        First re-opens every RF gate its own statistics open (so the guard can be
        re-applied with other trajectories), then runs the network free along
        ``sequences`` — trajectories (X_i, Y_i), e.g. the training ones, each from
        rest, or (X_i, Y_i, y_prev_i) with the outputs before it as in
        :meth:`reset` — twice: as it is, and with every recurrence gate closed (its
        feed-forward part, an LWPR); and closes every gate of an output whose
        recurrence does not lower that output's free-running mean squared error by
        at least ``gate_margin`` (the per-RF gate's margin, now judged on the
        network's output along whole trajectories, where a per-RF gate cannot see
        how the fed-back errors of many RFs add up). Then the same judgement on the
        last ``guard_window`` of every trajectory, started from the measured outputs
        before it (as a controller or a held-out piece starts mid-motion): an output
        keeps its recurrence only if it passes both (docs/rlwpr-e1.md §13; 0: the
        whole trajectories only). Returns, per output, whether its recurrence was
        kept; also stored as ``recurrence_kept_``. With ``gate_margin=None`` nothing
        is closed.

        Called at the end of :meth:`fit`. Later updates re-judge each updated RF's
        gate from its own statistics (on-line learning, e.g. FEL, keeps adapting);
        call this again to re-apply the guard.
        """
        seqs = []
        for i, item in enumerate(sequences):
            try:
                Xs, Ys, *rest = item
            except (TypeError, ValueError):
                raise _bad(f"sequence {i} must be a pair (X, Y) or (X, Y, y_prev)") from None
            if len(rest) > 1:
                raise _bad(f"sequence {i} must be a pair (X, Y) or (X, Y, y_prev)")
            Xv = self._net_batch(Xs, f"X of sequence {i}")
            Yv = self._batch(Ys, self.n_out, f"Y of sequence {i}")
            if Xv.shape[0] != Yv.shape[0]:
                raise _bad(f"sequence {i}: X and Y lengths differ ({Xv.shape[0]} != "
                           f"{Yv.shape[0]})")
            y0 = rest[0] if rest else None
            if y0 is not None:
                self._history(y0, f"y_prev of sequence {i}")
            seqs.append((Xv, Yv, y0))
        if not seqs:
            raise _bad("no sequences given")
        return self._guard(seqs)

    def _guard(self, seqs: list[tuple[Array, Array, ArrayLike | None]]) -> list[bool]:
        """:meth:`guard_recurrence` on validated (network inputs, Y, y_prev) trajectories."""
        gm = self._params["gate_margin"]
        keep = [True] * self.n_out
        with self._writer:
            if gm is not None:
                F = self._F
                F[:, :, L.F_GATE] = np.where(F[:, :, L.F_SSE_REC] < (1.0 - gm)
                                             * F[:, :, L.F_SSE_FF], 1.0, 0.0)
                gates = F[:, :, L.F_GATE].copy()
                for part in (seqs, self._guard_windows(seqs)):
                    if not part:
                        continue
                    F[:, :, L.F_GATE] = gates
                    e_rec = self._free_running_mse(part)
                    F[:, :, L.F_GATE] = 0.0
                    e_ff = self._free_running_mse(part)
                    for j in range(self.n_out):
                        if not e_rec[j] < (1.0 - gm) * e_ff[j]:
                            gates[j] = 0.0
                            keep[j] = False
                F[:, :, L.F_GATE] = gates
            self.reset()
        self.recurrence_kept_ = keep
        return keep

    def _free_running_mse(self, seqs: list[tuple[Array, Array, ArrayLike | None]]) -> Array:
        """Per-output mean squared error (n_out,) of the network run free along validated
        (network inputs, Y, y_prev) trajectories, each from ``reset(y_prev)``, with its
        gates as they are (the guard's measure; the caller resets after)."""
        P = np.concatenate([self._predict_seq(X, 0.001, False, y0, None) for X, _, y0 in seqs])
        return ((P - np.concatenate([s[1] for s in seqs])) ** 2).mean(0)

    def _guard_windows(self, seqs: list[tuple[Array, Array, ArrayLike | None]]
                       ) -> list[tuple[Array, Array, Array]]:
        """The last ``guard_window`` of every trajectory of ``seqs`` (of at least two
        samples), each from the measured outputs before it (the guard's second judgement;
        network inputs sliced, so their input history is the trajectory's)."""
        frac = self._params["guard_window"]
        out = []
        for X, Y, _ in seqs if frac else ():
            a = min(len(Y) - 1, round((1.0 - frac) * len(Y)))
            if a < 1:
                continue
            prev = Y[max(0, a - self._m):a][::-1]  # most recent first
            if len(prev) < self._m:  # fewer samples before it than the order: the oldest
                prev = np.vstack([prev, np.repeat(prev[-1:], self._m - len(prev), 0)])
            out.append((X[a:], Y[a:], prev))
        return out

    def learn_sequence(self, X: ArrayLike, Y: ArrayLike, y_prev: ArrayLike | None = None
                       ) -> Array:
        """Reset (``reset(y_prev)``), then update with one trajectory in time order;
        returns the predictions made while learning (N, n_out).

        ``y_prev``: the outputs before the first step, e.g. the true previous
        targets when the trajectory is a piece cut out of a longer one.
        """
        Xv = self._net_batch(X, "X")
        Yv = self._batch(Y, self.n_out, "Y")
        if Xv.shape[0] != Yv.shape[0]:
            raise _bad(f"X and Y lengths differ ({Xv.shape[0]} != {Yv.shape[0]})")
        with self._writer:
            self._check_range(Xv, Yv, self.norm_in, self.norm_out)
            self.reset(y_prev)
            return self._learn_batch(Xv, Yv)

    # ------------------------------------------------------------------ state
    def _state(self, copy: bool = True) -> dict[str, Array]:
        with self._lock:  # RFs and input box of one state
            st = super()._state(copy)
            if np.isfinite(self._box).all():
                st["box_lo"], st["box_hi"] = self._box[0].copy(), self._box[1].copy()
            kept = getattr(self, "recurrence_kept_", None)
            if kept is not None:  # the guard's last verdict (1: kept), as fit left it
                st["recurrence_kept"] = np.array(kept, dtype=np.float64)
        return st

    def _set_extra_state(self, arrays: dict[str, Array], where: str) -> None:
        """Restore the input box and the guard's last verdict from a file (called by
        :func:`rlwpr.io.load`); a file written without the box, of a network that has
        learned, gets (−inf, +inf): nothing clipped (its box is unknown). A file without
        the verdict (written before it was saved, or by a network the guard never
        judged) leaves ``recurrence_kept_`` unset."""
        bad = sorted(set(arrays) - {"box_lo", "box_hi", "recurrence_kept"})
        if bad:
            raise ValueError(f"{where} has entries {bad} an RLWPR does not have")
        arrays = dict(arrays)
        kept = arrays.pop("recurrence_kept", None)
        if kept is not None:
            if kept.shape != (self.n_out,) or not np.isin(kept, (0.0, 1.0)).all():
                raise ValueError(f"entry recurrence_kept in {where} must be {self.n_out} "
                                 f"values 0 or 1, got shape {kept.shape}")
        self._set_box(arrays, where)
        if kept is not None:
            self.recurrence_kept_ = [bool(v) for v in kept]

    def _set_box(self, arrays: dict[str, Array], where: str) -> None:
        """The input box of :meth:`_set_extra_state` (its entries box_lo, box_hi)."""
        if not arrays:
            if any(self.num_rfs) or self.n_data:
                self._box[0], self._box[1] = -np.inf, np.inf
            return
        lo, hi = arrays.get("box_lo"), arrays.get("box_hi")
        if lo is None or hi is None:
            raise ValueError(f"{where} has only one of the input box's entries box_lo, box_hi")
        for k, a in (("box_lo", lo), ("box_hi", hi)):
            if a.dtype != np.float64 or a.shape != (self.n_in,) or not np.isfinite(a).all():
                raise ValueError(f"entry {k} in {where} must be {self.n_in} finite float64 "
                                 f"values, got shape {a.shape}")
        if not (lo <= hi).all():
            raise ValueError(f"the input box in {where} has box_lo > box_hi")
        self._box[0], self._box[1] = lo, hi

    def __setstate__(self, state: dict[str, Any]) -> None:
        # a pickle written before history_lag: the one-step history (lag 1, its one
        # previous input as the ring's only row)
        if "_lag" not in state and "_xprev" in state:
            state = {**state, "_lag": 1, "_xpos": 0,
                     "_xprev": np.asarray(state["_xprev"], dtype=np.float64).reshape(1, -1)}
            if isinstance(state.get("_params"), dict):
                state["_params"] = {**state["_params"], "history_lag": 1}
        # a pickle written before guard_window: the default, as a model file of then loads
        if isinstance(state.get("_params"), dict) and "guard_window" not in state["_params"]:
            state = {**state, "_params": {**state["_params"],
                                          "guard_window": P.RECURRENT["guard_window"].default}}
        super().__setstate__(state)

    # ------------------------------------------------------------------ inspection
    def _extra_fields(self, j: int, rfs: dict[str, Array]) -> None:
        super()._extra_fields(j, rfs)
        m, k = self._m, self.num_rfs[j]
        n = self.n_in
        rfs["beta_rec"] = self._field(j, L.L_BREC, m)
        rfs["rec_gate"] = self._F[j, :k, L.F_GATE] != 0.0
        rfs["beta_rec_effective"] = rfs["beta_rec"] * rfs["rec_gate"][:, None]
        rfs["P_rec"] = self._field(j, L.L_PREC, m * m).reshape(k, m, m)
        rfs["rho"] = self._field(j, L.L_RHO, m) * self.norm_out[j]
        rfs["mean_rho"] = self._field(j, L.L_MRHO, m) * self.norm_out[j]
        rfs["Gamma"] = self._field(j, L.L_GRHO, n * m).reshape(k, n, m)
        rfs["sse_ff"] = self._F[j, :k, L.F_SSE_FF].copy()
        rfs["sse_rec"] = self._F[j, :k, L.F_SSE_REC].copy()


class SampleOrder:
    """Sample-order training of an RLWPR: samples shuffled, recurrent inputs free-running.

    ``SampleOrder(model, sequences, burn_in=10, seed=0)``; :meth:`learn` ``(n)``
    presents the next n samples (one update each). An epoch is a seeded random
    permutation of all samples of all trajectories (``shuffle=False``: in
    order). Before the update at sample k the network is reset to its own
    stored outputs before sample k − ``burn_in`` of k's trajectory (at rest at
    the trajectory's start) and runs free, predicting with ``advance``, over the
    samples in between; so the update sees the recurrent input the *current*
    network produces free-running, up to the burn-in's start, whose influence
    decays like β_rec^burn_in (|β_rec| ≤ gain_max). The stored outputs are
    refreshed by every burn-in step and update.

    Why: the feed-forward part of an RLWPR is an LWPR (its local models, metrics
    and RFs do not depend on the recurrence), and an LWPR fed whole movements
    in time order learns far worse than one fed shuffled samples (E1: test
    nMSE 1.0-1.1 after 10,000 presentations against 0.53; ``docs/rlwpr-e1.md``
    §4). Cost: ``burn_in`` predictions per update.
    """

    def __init__(self, model: RLWPR, sequences: Iterable[tuple[ArrayLike, ArrayLike]],
                 burn_in: int = 10, seed: int | None = 0, shuffle: bool = True) -> None:
        if not isinstance(model, RLWPR):
            raise TypeError("SampleOrder trains an RLWPR")
        if isinstance(burn_in, bool) or not isinstance(burn_in, numbers.Integral) or burn_in < 0:
            raise _bad(f"burn_in must be a non-negative integer, got {burn_in!r}")
        seqs = model._check_sequences(sequences)
        Xs, Ys = [x for x, _ in seqs], [y for _, y in seqs]
        lengths = [len(x) for x in Xs]
        firsts = np.cumsum([0, *lengths[:-1]])
        starts = [np.full(n, a, dtype=np.int64) for n, a in zip(lengths, firsts, strict=True)]
        self.model = model
        self.sequences = list(zip(Xs, Ys, strict=True))  # validated, for guard_recurrence
        self.X = np.ascontiguousarray(np.concatenate(Xs))
        self.Y = np.ascontiguousarray(np.concatenate(Ys))
        self.start = np.concatenate(starts)
        self.burn_in = int(burn_in)
        self.shuffle = bool(shuffle)
        self._rng = model._rng(seed)
        with model._writer:
            model._estimate_norms(self.X, self.Y)
            model._check_range(self.X, self.Y, model.norm_in, model.norm_out)
        self.own = np.zeros_like(self.Y)  # the network's latest own output at every row
        self._order = np.empty(0, dtype=np.int64)
        self._pos = 0

    def _learn_outputs(self, order: Array, end: int, hist: Array) -> bool:
        """Present ``order[self._pos:end]`` with the outputs in parallel threads: each
        output's presentations are K.learn_output (the serial loop's arithmetic for that
        output; it reads no other output's state, and releases the GIL), on the threads
        of ``Network._output_threads`` (the work: presentations × (burn_in + 1) steps),
        the outputs with the most RFs first. The state is the serial loop's bit for bit.
        Python threads, not a numba ``prange``: with numba's OpenMP layer a parallel
        kernel makes a later ``fork()`` of the process abort the child when the child runs
        one too. False, having done nothing, when the outputs stay in this thread."""
        m = self.model
        threads = m._output_threads((end - self._pos) * (self.burn_in + 1))
        if not threads:
            return False
        pos = np.full(m.n_out, self._pos, dtype=np.int64)
        norm_out = m.norm_out
        m._outputs_in_threads(
            lambda state, ws, j, i, cap: K.learn_output(
                *state, ws, self.X, self.Y, order, self.start, self.own, norm_out,
                self.burn_in, 0.001, i, hist, cap, j),
            pos, end, threads)
        return True

    @property
    def n_samples(self) -> int:
        """Samples per epoch."""
        return int(self.X.shape[0])

    def learn(self, n: int) -> None:
        """Present the next ``n`` samples (continuing the current epoch's order)."""
        m = self.model
        hist = np.zeros((m.n_out, m.order))
        conf = np.empty(m.n_out)
        left = int(n)
        with m._writer:
            while left > 0:
                if self._pos >= len(self._order):
                    N = self.n_samples
                    self._order = (self._rng.permutation(N) if self.shuffle
                                   else np.arange(N)).astype(np.int64)
                    self._pos = 0
                end = min(len(self._order), self._pos + left)
                if not self._learn_outputs(self._order[:end], end, hist):
                    pos = self._pos
                    while pos < end:
                        pos = K.learn_samples(m._F, m._G, m._S, m._prm, m._lay, m._ws,
                                              self.X, self.Y, self._order[:end], self.start,
                                              self.own, m.norm_out, self.burn_in, 0.001, pos,
                                              hist, conf, m.capacity)
                        m._ensure_capacity(int(m._S[:, L.S_NUM_RFS].max()))
                m._seen_rows(self.X[self._order[self._pos:end]])
                left -= end - self._pos
                self._pos = end
            m.reset()


def split_sequences(X: ArrayLike, Y: ArrayLike, groups: ArrayLike) -> list[tuple[Array, Array]]:
    """Cut (X, Y) into trajectories where ``groups`` (one id per row) changes value.

    Rows must be in time order within each trajectory; a trajectory is a run
    of equal consecutive ids.
    """
    Xa, Ya, g = np.asarray(X), np.asarray(Y), np.asarray(groups)
    if g.ndim != 1 or g.shape[0] != Xa.shape[0] or Ya.shape[0] != Xa.shape[0]:
        raise _bad("X, Y and groups must have the same number of rows")
    if g.shape[0] == 0:
        raise _bad("empty data")
    cuts = np.flatnonzero(g[1:] != g[:-1]) + 1
    bounds = np.concatenate([[0], cuts, [g.shape[0]]])
    return [(Xa[a:b], Ya[a:b]) for a, b in itertools.pairwise(bounds)]
