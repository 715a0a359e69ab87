"""The rule base of one network output as data, and its extraction (tsk.md).

One trustworthy receptive field (RF) of one output is one first-order
Takagi-Sugeno-Kang (TSK) rule (seed paper §III-B, eqs. 8-9)::

    IF x_1 is A_k1 AND ... AND x_n is A_kn
    THEN y_k = a_k0 + a_kᵀ x                                   (LWPR, RFWR)
         y_k = a_k0 + a_kᵀ x + β_rec,kᵀ (ρ_k − beta0_k·1)      (RLWPR)

with Gaussian memberships ``A_ki(x_i) = exp(−(x_i − c_ki)² / (2σ_ki²))``,
``σ_ki = 1/sqrt(d_ki)`` (d_ki the diagonal of the RF's distance metric D in user
units; d_ki = 0, an RF that ignores input i, is the flat membership
σ = FLAT_SIGMA·norm_in_i, exactly 1 in float64), the product T-norm as AND
(so the firing strength is the RF activation, eq. 8) and weighted-average
defuzzification over the rules whose firing
strength exceeds the cut-off (the network's output, eq. 6).

Everything is in the user's units (the network's input/output normalisation
is undone). The PLS local model of LWPR is collapsed to input space (slope
``a_k``, intercept ``a_k0``, ``Network.receptive_fields``).

Recurrence (RLWPR). ``ρ_k`` holds the *raw* (uncentred) previous m outputs that
rule k sees, most recent first: its own local outputs y_k(t−1), …, or, where
the rule did not fire at the previous step (strength ≤ cut-off, or below
``w_own_history``) and after a reset, the network's previous outputs
(``recurrence="local"``); always the network's previous outputs
(``recurrence="global"``). The network's recurrent term β_recᵀ(ρ − μ_ρ − Γs(x))
is linear in x and ρ, so the consequent is

    y_k = a0raw_k + a_kᵀ x + β_rec,kᵀ ρ_k

with the input dependence of the residualisation folded into a_k and a_k0
(``Network.receptive_fields``) and β_rec,k = 0 where the RF's recurrence gate
is closed; extracted RLWPR rules therefore have beta0 = 0 (the general form
``a0raw = a_k0 − beta0_k·Σβ_rec`` of :attr:`RuleBase.intercept_raw` remains for
rules from elsewhere).

Only diagonal distance metrics are separable into one membership per input:
a model trained with ``diag_only=False`` whose metrics have non-zero
off-diagonal elements is refused with a ValueError (a rotated, per-rule
coordinate system would not be a rule on the user's inputs, and no standard
fuzzy format could carry it).
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _layout as L
from .._kernels.weights import KERNEL_IDS
from ..network import NETWORK_CLASSES, Network
from . import linguistic, tsk

Array = NDArray[np.float64]

KINDS = ("LWPR", "RFWR", "RLWPR")
KERNELS = tuple(KERNEL_IDS)  # the kernel registry's names
RECURRENCES = ("local", "global")


def _float_array(value: Any, name: str, shape: tuple[int, ...] | None = None) -> Array:
    """A finite float64 array (TypeError on non-numeric, ValueError on shape/NaN)."""
    if isinstance(value, str | bytes):
        raise TypeError(f"{name} must be numeric, got {type(value).__name__}")
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array: {exc}") from None
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf")
    return a


#: Narrowest membership width a rule may have: 1/σ² must be a finite float.
SIGMA_MIN = 1e-150


@dataclass
class RuleBase:
    """A first-order TSK rule base of one output (all arrays in user units).

    K rules over n inputs, recurrence order m (0 for feed-forward rules):

    ``centre`` (K, n), ``sigma`` (K, n)
        Gaussian membership of rule k on input i: centre c_ki, std σ_ki > 0.
    ``slope`` (K, n), ``intercept`` (K,)
        Consequent without recurrence: y_k = intercept_k + slope_kᵀ x.
    ``beta_rec`` (K, m), ``beta0`` (K,)
        Recurrent coefficients and the centring value of the recurrent input
        (RLWPR; see the module docstring). For feed-forward rules m = 0 and
        beta0 is the local model's value at its mean input (informative).
    ``n_data`` (K,), ``mse`` (K,)
        Rule statistics: the (forgetting-discounted) number of data the RF has
        seen, and its expected (leave-one-out) mean squared error, in output
        units squared. 0 where unknown.
    ``index`` (K,)
        The RF index in the network (-1 for rules not taken from a network).

    ``background_slope`` (n,) or None, ``background_intercept``
        The *background rule* of a network with a global linear part
        (``LWPR(linear=True)``, :mod:`rlwpr.linear_part`): "whatever x, add
        b(x) = background_intercept + background_slopeᵀ x" to the rules'
        weighted average, so ŷ = b(x) + Σ w_k y_k / Σ w_k (and ŷ = b(x) where
        no rule fires). None / 0 for networks without one.

    ``input_box`` (lo (n,), hi (n,)) or None
        An RLWPR with ``outside="clip"``: the box of the inputs it learned from;
        :func:`rlwpr.fuzzy.tsk_predict` / :func:`~rlwpr.fuzzy.tsk_predict_sequence`
        clip their inputs into it, as the network does (``docs/algorithm/rlwpr.md``
        §1c). Not part of the ``.fis`` export.

    Metadata: ``kind`` (LWPR | RFWR | RLWPR), ``kernel`` (gaussian: separable,
    the TSK system above; bisquare: the network's non-separable kernel
    ``(1 − q/4)²`` on q = Σ((x_i − c_i)/σ_i)², evaluated by
    :func:`rlwpr.fuzzy.tsk_predict` but not exportable), ``recurrence``
    (None | local | global), ``w_own_history``, ``cutoff`` (rules with firing
    strength ≤ cutoff are ignored, as by the network; default 0.001),
    ``input_names``, ``output_name``, ``input_units``, ``output_unit``.
    """

    centre: Array
    sigma: Array
    slope: Array
    intercept: Array
    beta_rec: Array | None = None
    beta0: Array | None = None
    n_data: Array | None = None
    mse: Array | None = None
    index: NDArray[np.int64] | None = None
    kind: str = "LWPR"
    kernel: str = "gaussian"
    recurrence: str | None = None
    w_own_history: float = 0.001
    cutoff: float = 0.001
    input_names: tuple[str, ...] | None = None
    output_name: str = "y"
    input_units: tuple[str, ...] | None = None
    output_unit: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    background_slope: Array | None = None
    background_intercept: float = 0.0
    input_box: tuple[Array, Array] | None = None

    def __post_init__(self) -> None:
        c = _float_array(self.centre, "centre")
        if c.ndim == 1:
            c = c.reshape(-1, 1) if c.size else c.reshape(0, 1)
        if c.ndim != 2:
            raise ValueError(f"centre must have shape (K, n), got {c.shape}")
        K, n = c.shape
        if n < 1:
            raise ValueError("rules need at least one input")
        self.centre = c
        self.sigma = _mat(self.sigma, "sigma", K, n)
        if np.any(self.sigma <= 0):
            raise ValueError("sigma (membership widths) must be > 0")
        if np.any(self.sigma < SIGMA_MIN):
            raise ValueError(f"sigma (membership widths) must be >= {SIGMA_MIN:g}: 1/sigma² "
                             "of a narrower membership overflows")
        self.slope = _mat(self.slope, "slope", K, n)
        self.intercept = _vecK(self.intercept, "intercept", K)
        if self.beta_rec is None:
            self.beta_rec = np.zeros((K, 0))
        else:
            b = _float_array(self.beta_rec, "beta_rec")
            if b.ndim == 1 and b.size == K:
                b = b.reshape(K, 1)
            if b.ndim != 2 or b.shape[0] != K:
                raise ValueError(f"beta_rec must have shape ({K}, m), got {b.shape}")
            self.beta_rec = b
        for name in ("beta0", "n_data", "mse"):
            v = getattr(self, name)
            setattr(self, name, np.zeros(K) if v is None else _vecK(v, name, K))
        self.index = np.full(K, -1, dtype=np.int64) if self.index is None \
            else np.asarray(self.index, dtype=np.int64).reshape(K)
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if self.kernel not in KERNELS:
            raise ValueError(f"kernel must be one of {KERNELS}, got {self.kernel!r}")
        m = self.beta_rec.shape[1]
        if m > 0 and self.recurrence is None:
            self.recurrence = "local"
        if self.recurrence is not None and self.recurrence not in RECURRENCES:
            raise ValueError(f"recurrence must be None or one of {RECURRENCES}, got "
                             f"{self.recurrence!r}")
        for name in ("cutoff", "w_own_history"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not 0 <= v < 1:
                raise ValueError(f"{name} must be a number in [0, 1), got {v!r}")
        self.input_names = _names(self.input_names, n, "x")
        if self.input_units is None:
            self.input_units = ("",) * n
        else:
            self.input_units = tuple(str(u) for u in self.input_units)
            if len(self.input_units) != n:
                raise ValueError(f"input_units must have {n} entries, got "
                                 f"{len(self.input_units)}")
        if not isinstance(self.output_name, str) or not self.output_name:
            raise TypeError("output_name must be a non-empty string")
        if self.background_slope is not None:
            self.background_slope = _float_array(self.background_slope, "background_slope",
                                                 (n,))
        b0 = self.background_intercept
        if isinstance(b0, bool) or not isinstance(b0, numbers.Real) or not np.isfinite(b0):
            raise ValueError(f"background_intercept must be a finite number, got {b0!r}")
        self.background_intercept = float(b0)

    @property
    def has_background(self) -> bool:
        """Whether the rule base has a background (global linear) rule."""
        return self.background_slope is not None

    # ------------------------------------------------------------------ shape
    @property
    def n_rules(self) -> int:
        """Number of rules K."""
        return int(self.centre.shape[0])

    @property
    def n_in(self) -> int:
        """Number of inputs n."""
        return int(self.centre.shape[1])

    @property
    def order(self) -> int:
        """Recurrence order m (0: feed-forward rules)."""
        assert self.beta_rec is not None
        return int(self.beta_rec.shape[1])

    @property
    def is_recurrent(self) -> bool:
        """True if the consequents have recurrent terms (m > 0)."""
        return self.order > 0

    @property
    def intercept_raw(self) -> Array:
        """Intercept of the uncentred consequent y_k = a0raw + aᵀx + β_recᵀ ρ_raw:
        ``intercept − beta0·Σβ_rec`` (= intercept for feed-forward rules)."""
        assert self.beta_rec is not None and self.beta0 is not None
        return self.intercept - self.beta0 * self.beta_rec.sum(axis=1)

    def __len__(self) -> int:
        return self.n_rules

    # ------------------------------------------------------------------ views
    def subset(self, idx: ArrayLike) -> RuleBase:
        """The rule base of the rules ``idx`` (indices or a boolean mask), in that order."""
        i = np.asarray(idx)
        if i.dtype == bool:
            if i.shape != (self.n_rules,):
                raise ValueError(f"mask must have shape ({self.n_rules},)")
            i = np.flatnonzero(i)
        i = i.astype(np.int64).reshape(-1)
        if np.any((i < 0) | (i >= self.n_rules)):
            raise ValueError(f"rule indices must be in [0, {self.n_rules})")
        arrays = {f.name: getattr(self, f.name)[i] for f in fields(self)
                  if isinstance(getattr(self, f.name), np.ndarray)}
        return replace(self, **arrays)

    def top(self, n: int | None) -> RuleBase:
        """The n rules with the most data support (n_data), most first (None: all)."""
        order = np.argsort(-np.asarray(self.n_data), kind="stable")
        if n is not None:
            if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 0:
                raise ValueError(f"n must be a non-negative integer, got {n!r}")
            order = order[:n]
        return self.subset(order)

    def firing_strengths(self, X: ArrayLike) -> Array:
        """Firing strength of every rule at every row of X: (N, K)."""
        return tsk.firing_strengths(self, X)

    def predict(self, X: ArrayLike, cutoff: float | None = None) -> Array:
        """The TSK system's output at every row of X (N,) (feed-forward rules only);
        see :func:`rlwpr.fuzzy.tsk_predict`."""
        return tsk.tsk_predict(self, X, cutoff=cutoff)

    def predict_sequence(self, X: ArrayLike, y_prev: ArrayLike | None = None,
                         cutoff: float | None = None) -> Array:
        """The TSK system's outputs along one trajectory (N,), carrying the
        recurrent state; see :func:`rlwpr.fuzzy.tsk_predict_sequence`."""
        return tsk.tsk_predict_sequence(self, X, y_prev=y_prev, cutoff=cutoff)

    def to_dict(self) -> dict[str, Any]:
        """Plain Python data (lists, numbers, strings), e.g. for JSON."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = v.tolist() if isinstance(v, np.ndarray) else (
                list(v) if isinstance(v, tuple) else v)
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RuleBase:
        """Inverse of :meth:`to_dict`; unknown keys raise TypeError."""
        known = {f.name for f in fields(cls)}
        bad = sorted(set(d) - known)
        if bad:
            raise TypeError(f"unknown RuleBase field(s): {', '.join(bad)}")
        return cls(**d)


def _mat(value: Any, name: str, K: int, n: int) -> Array:
    """A (K, n) array; a vector of K is accepted when n == 1."""
    a = _float_array(value, name)
    if a.ndim == 1 and n == 1 and a.size == K:
        a = a.reshape(K, 1)
    if a.shape != (K, n):
        raise ValueError(f"{name} must have shape ({K}, {n}), got {a.shape}")
    return a


def _vecK(value: Any, name: str, K: int) -> Array:
    """A (K,) array; a scalar is accepted when K == 1."""
    a = _float_array(value, name)
    if a.ndim == 0 and K == 1:
        a = a.reshape(1)
    if a.shape != (K,):
        raise ValueError(f"{name} must have shape ({K},), got {a.shape}")
    return a


def _names(names: Sequence[str] | None, n: int, prefix: str) -> tuple[str, ...]:
    """n distinct non-empty names (default prefix1..prefixn); a comma-separated string works."""
    if names is None:
        return tuple(f"{prefix}{i + 1}" for i in range(n))
    if isinstance(names, str):
        names = [s.strip() for s in names.split(",")]
    out = tuple(str(s) for s in names)
    if len(out) != n:
        raise ValueError(f"expected {n} input names, got {len(out)}: {out}")
    if any(not s for s in out):
        raise ValueError("input names must be non-empty")
    if len(set(out)) != n:
        raise ValueError(f"input names must be distinct, got {out}")
    return out


#: Width of the membership of an RF with d_ki = 0 (it does not depend on input i),
#: in units of the input's normalisation scale: finite, so that every tool that
#: works with widths (ranges, plots, .fis export) keeps working, and so wide that
#: exp(−½((x − c)/σ)²) is exactly 1.0 in float64 for any |x − c| < 1e4 scales.
FLAT_SIGMA = 1e12


def _widths(dg: Array, norm_in: Array) -> Array:
    """Membership widths σ = 1/sqrt(d) of diagonal metrics (user units); d = 0 gives
    the flat membership FLAT_SIGMA·norm_in (a rule that ignores that input)."""
    flat = FLAT_SIGMA * np.broadcast_to(np.asarray(norm_in, dtype=np.float64), dg.shape)
    with np.errstate(divide="ignore"):
        sig = 1.0 / np.sqrt(np.maximum(dg, 0.0))
    return np.where(dg > 0.0, np.minimum(sig, flat), flat)


def _kind_of(model: Network) -> str:
    for kind in ("RLWPR", "RFWR", "LWPR"):  # most specific first
        if isinstance(model, NETWORK_CLASSES[kind]):
            return kind
    raise TypeError(f"expected an LWPR, RFWR or RLWPR model, got {type(model).__name__}")


def _input_box(model: Any) -> tuple[Array, Array] | None:
    """The box a network clips its prediction's inputs into (RLWPR ``outside="clip"``
    with a known box), else None."""
    if not getattr(model, "_clip", False):
        return None
    lo, hi = model.input_box
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (lo <= hi).all()):
        return None
    return lo, hi


def extract_rules(model: Network, output: int = 0, *,
                  input_names: Sequence[str] | None = None,
                  output_name: str | None = None,
                  input_units: Sequence[str] | None = None,
                  output_unit: str = "",
                  cutoff: float = 0.001) -> RuleBase:
    """The rule base of output ``output`` of a network (``model.rules(output)``).

    One rule per trustworthy RF (untrustworthy RFs are left out, as the network
    leaves them out of its predictions), in RF order. ``cutoff`` is stored
    with the rules (the firing-strength threshold the evaluator applies,
    default the network's default 0.001).

    Raises ValueError for a bad output index and for a full (non-diagonal)
    distance metric, which has no product-of-memberships form.
    """
    kind = _kind_of(model)
    j = model._check_output(output)
    rfs = model.receptive_fields(j)
    trust = np.asarray(rfs["trustworthy"], dtype=bool)
    n = model.n_in
    D = rfs["D"][trust]
    dg = np.einsum("kii->ki", D) if D.size else np.zeros((0, n))
    if model._prm[L.P_DIAG] == 0.0 and D.size:
        off = D - np.einsum("ki,ij->kij", dg, np.eye(n))
        scale = np.sqrt(np.einsum("ki,kj->kij", dg, dg))
        if np.any(np.abs(off) > 1e-12 * scale):
            raise ValueError(
                "this model has a full distance metric (diag_only=False): its receptive "
                "fields are not a product of one membership per input, so they are not "
                "TSK rules on the inputs; train with diag_only=True for a rule view")
    kernel = model.params["kernel"]
    beta_rec = rfs.get("beta_rec")
    recurrence = None
    w_own = 0.001
    if kind == "RLWPR":
        recurrence = "global" if model._prm[L.P_REC_MODE] == 1.0 else "local"
        w_own = float(model._prm[L.P_W_OWN])
    rb = RuleBase(
        centre=rfs["centre"][trust],
        sigma=_widths(dg, model.norm_in),
        slope=rfs["slope"][trust],
        intercept=rfs["intercept"][trust],
        # RLWPR: the consequent of the network is already uncentred (a0 + aᵀx + β_recᵀρ,
        # β_rec counted only where the RF's recurrence gate is open): centring value 0
        beta_rec=None if beta_rec is None else rfs["beta_rec_effective"][trust],
        beta0=rfs["beta0"][trust] if beta_rec is None else np.zeros(int(trust.sum())),
        n_data=rfs["n_data"][trust],
        mse=rfs["mse"][trust],
        index=np.flatnonzero(trust),
        kind=kind,
        kernel=kernel,
        recurrence=recurrence,
        w_own_history=w_own,
        cutoff=cutoff,
        input_names=None if input_names is None else tuple(input_names),
        output_name=output_name if output_name is not None else (
            "y" if model.n_out == 1 else f"y{j + 1}"),
        input_units=None if input_units is None else tuple(input_units),
        output_unit=output_unit,
        extra={"output": j, "norm_in": model.norm_in.tolist(),
               "norm_out": float(model.norm_out[j])},
        input_box=_input_box(model),
    )
    if getattr(model, "_LW", None) is not None:  # LWPR(linear=True): the background rule
        rb.background_slope, rb.background_intercept = model.linear_part(j)
    rb.extra["input_range"] = linguistic.default_ranges(rb)
    return rb
