"""Incremental sparse-spectrum Gaussian-process regression (I-SSGPR).

Gijsberts & Metta, "Real-time model learning using incremental sparse spectrum
Gaussian process regression", Neural Networks 41 (2013). A GP with the
Gaussian (ARD) kernel k(x, x') = σ_f² exp(−½ Σ_i (x_i − x'_i)²/ℓ_i²) is
approximated by ``n_features`` random Fourier frequencies ω ~ N(0, diag(ℓ⁻²)):
f(x) = zᵀw with z(x) = D^-½ [cos(Ωx); sin(Ωx)] (2D features) and the prior
w ~ N(0, σ_f² I). Bayesian linear regression on z with noise σ_n² has the
posterior mean w = A⁻¹Zᵀy, A = (σ_n²/σ_f²)·I + ZᵀZ, and the predictive
variance σ_n²(1 + zᵀA⁻¹z). On-line, the upper-triangular Cholesky factor R of
A gets one rank-one update per sample and the weights a recursive-least-squares
step with the gain A⁻¹z (two triangular solves); see :mod:`rlwpr._ssgpr_kernels`
for the numerics, the forgetting factor and why it is stable. Cost per
update O(n²) with n = 2·n_features, independent of the number of samples.

Feature groups. With one vector of length-scales (shared by every output)
all outputs share one set of frequencies and one factor R: an update costs one
rank-one update whatever the number of outputs. With a (n_out, n_in) matrix
of length-scales each output has its own frequencies and factor (the
per-output ARD of the paper; n_out times the cost). Within a group the ratio
σ_n²/σ_f² must be the same for all outputs (it is what R factorises).
"""

from __future__ import annotations

import json
import math
import numbers
import os
import threading
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _ssgpr_kernels as K
from ._files import NpzReader, atomic_write
from ._version import MODEL_FORMAT, MODEL_FORMAT_VERSION, __version__
from .gp_hyper import fit_gp_hyperparameters  # scipy only when called
from .network import _as_batch, _as_float_array, _kernel_ready, _Writer, fork_safe

Array = NDArray[np.float64]

__all__ = ["SSGPR"]

DEFAULTS: dict[str, Any] = {
    "n_features": 200,
    "length_scales": 1.0,
    "signal_var": 1.0,
    "noise_var": 0.01,
    "forgetting": 1.0,
    "linear": False,
    "orthogonal": False,
    "linear_scale": None,
    "seed": 0,
}

#: length-scale factors tried by ``fit_hyperparameters(..., holdout=...)``
SELECT_SCALES = (0.4, 0.5, 0.6, 0.7, 0.85, 1.0)
#: noise/signal ratios tried by ``fit_hyperparameters(..., holdout=...)`` (besides the GP's)
SELECT_RATIOS = tuple(float(r) for r in np.logspace(-7, -1, 13))


#: Smallest forgetting**n_basis (see _check_params), range of signal_var / noise_var and of
#: their ratio: measured, noise_var=1e-300 or signal_var=1e300 gave non-finite weights;
#: ratios of 1e-16 and variances of 1e±100 stayed finite and accurate.
FORGET_MIN = 1e-16
VAR_RANGE = (1e-100, 1e100)
RATIO_RANGE = (1e-16, 1e16)


def _bad(msg: str) -> ValueError:
    return ValueError(msg)


class SSGPR:
    """Incremental sparse-spectrum GP regression, ``n_in`` inputs → ``n_out`` outputs.

    Parameters:
        n_features: number of random frequencies D (2D features; memory and
            time per update grow as D²).
        length_scales: ARD length-scales ℓ in input units: a scalar, (n_in,)
            (shared by all outputs: one feature group) or (n_out, n_in) (one
            group per output).
        signal_var: σ_f², scalar or (n_out,), in output units squared.
        noise_var: σ_n², scalar or (n_out,).
        forgetting: λ in (0, 1]: A ← λA + zzᵀ, b ← λb + zy per update (1: no
            forgetting; 0.9999 ≈ a window of 10⁴ samples). With λ < 1 the prior
            is refilled one coordinate per update so that A stays ≥ ≈ (σ_n²/σ_f²)·I.
        linear: append the inputs and a constant to the features, D^-½ [x; 1]
            (n_in + 1 more basis functions, the same prior): the kernel gains the
            linear term σ_f²(xᵀx' + 1)/D, so functions linear in some inputs (robot
            dynamics are linear in q̈) need no random features to express that.
        linear_scale: None, or (n_in,) positive input scales s_i (with ``linear``): the
            prior of the linear weight of input i is N(0, σ_f²/s_i²) — the same model as
            linear features x_i/s_i, so the linear part treats inputs of any units alike
            (:meth:`from_data` sets s = the inputs' standard deviations). Needs
            ``forgetting`` = 1 (the prior refill of forgetting is uniform).
        orthogonal: orthogonal random features (blocks of n_in frequencies
            orthogonal in the ℓ-scaled space, norms χ-distributed; Yu et al.,
            NeurIPS 2016): the same kernel, a lower-variance estimate of it.
        seed: seed of the frequencies.

    Start with :meth:`from_data` (the configuration that works; the constructor's
    defaults — plain features, no linear part — are the textbook model).

    Example::

        gp = SSGPR.from_data(X[:20000], Y[:20000])   # rows in time order, any units
        for x, y in stream:
            y_before = gp.update(x, y)
        mean, var = gp.predict(X_test, return_var=True)
    """

    def __init__(self, n_in: int, n_out: int = 1, **params: Any) -> None:
        for name, v in (("n_in", n_in), ("n_out", n_out)):
            if not isinstance(v, numbers.Integral) or isinstance(v, bool) or v < 1:
                raise _bad(f"{name} must be a positive integer, got {v!r}")
        unknown = sorted(set(params) - set(DEFAULTS))
        if unknown:
            raise TypeError(f"unknown parameter(s) for SSGPR: {', '.join(unknown)}; "
                            f"known: {', '.join(sorted(DEFAULTS))}")
        self.n_in, self.n_out = int(n_in), int(n_out)
        p = {**DEFAULTS, **params}
        ell, sf2, sn2 = self._check_params(p)
        self._params = p
        self._ell, self._sf2, self._sn2 = ell, sf2, sn2
        self._lam = float(p["forgetting"])
        self._init_sync()
        self._init_state()

    @classmethod
    def from_data(cls, X: ArrayLike, Y: ArrayLike, n_features: int = 450, *, seed: int = 0,
                  holdout: float = 0.2, n_subsample: int = 1000, min_noise: float = 1e-8,
                  n_select: int = 20000, forgetting: float = 1.0, learn: bool = True
                  ) -> SSGPR:
        """The configuration that works, in one call: the README's "SSGPR, ARD, shared
        features" row (E1 test nMSE 0.0065 in the full run).

        ``n_features`` orthogonal random features of one shared ARD kernel plus linear
        features ``[x; 1]``; the kernel's hyper-parameters by an exact GP's marginal
        likelihood on ``n_subsample`` rows (noise floor ``min_noise``), then the
        length-scale factor and the noise ratio of *this* finite feature model chosen
        on held-out blocks of the rows (``holdout``, see :meth:`fit_hyperparameters`;
        off when X has fewer than 600 rows); with ``learn`` the rows are then learned
        once each in a seeded shuffled order. X (N, n_in) in time order (the hold-out
        blocks are contiguous rows: whole stretches of movement), Y (N, n_out) or (N,).
        Inputs in any units: the length-scales are per input and the linear features'
        prior is scaled by the inputs' standard deviations (``linear_scale``; with
        ``forgetting`` < 1 it is left out). Needs scipy. Why these values, measured on
        E1, the KUKA log and a synthetic set: ``benchmarks/ssgpr_defaults.py`` and
        ``docs/ssgpr.md``.
        """
        Xv = _as_float_array(X, "X")
        if Xv.ndim != 2 or Xv.shape[0] < 2 or Xv.shape[1] < 1:
            raise _bad(f"X must be a 2-D array (N, n_in) with N ≥ 2, got shape {Xv.shape}")
        Yv = _as_float_array(Y, "Y")
        if Yv.ndim == 1:
            Yv = Yv[:, None]
        if Yv.ndim != 2 or Yv.shape[0] != Xv.shape[0]:
            raise _bad(f"Y must be (N,) or (N, n_out) with the N = {Xv.shape[0]} rows of "
                       f"X, got shape {np.shape(Y)}")
        sd = Xv.std(axis=0)  # the linear features' prior in the inputs' own units
        scale = np.where(np.isfinite(sd) & (sd > 1e-12), sd, 1.0)
        m = cls(int(Xv.shape[1]), int(Yv.shape[1]), n_features=n_features, linear=True,
                orthogonal=True, seed=seed, forgetting=forgetting,
                **({"linear_scale": scale.tolist()} if forgetting == 1.0 else {}))
        Xv = m._batch(Xv, m.n_in, "X")
        Yv = m._batch(Yv, m.n_out, "Y")
        block = 300
        m.fit_hyperparameters(Xv, Yv, n_subsample=n_subsample, seed=seed,
                              min_noise=min_noise,
                              holdout=holdout if Xv.shape[0] >= 2 * block else 0.0,
                              block=block, n_select=n_select)
        if learn:
            idx = np.random.default_rng(seed).permutation(Xv.shape[0])
            m.partial_fit(Xv[idx], Yv[idx])
        return m

    # ------------------------------------------------------------------ parameters
    def _check_params(self, p: dict[str, Any]) -> tuple[Array, Array, Array]:
        nf = p["n_features"]
        if isinstance(nf, bool) or not isinstance(nf, numbers.Integral) or not 1 <= nf <= 20000:
            raise _bad(f"n_features must be an integer in [1, 20000], got {nf!r}")
        lam = p["forgetting"]
        if isinstance(lam, bool) or not isinstance(lam, numbers.Real) or not 0.0 < lam <= 1.0:
            raise _bad(f"forgetting must be a number in (0, 1], got {lam!r}")
        # the prior is refilled one coordinate per update, so each coordinate of A decays
        # by λ^n_basis between refills; below FORGET_MIN (double precision's resolution)
        # A loses positive definiteness: measured, forgetting=0.5 with 200 features gave
        # NaN after ~100 samples, 0.8 with 100 features (λ^200 = 4e-20) stayed finite
        nb = 2 * int(nf) + (self.n_in + 1 if p["linear"] is True else 0)
        if lam ** nb < FORGET_MIN:
            raise _bad(f"forgetting={lam!r} is too small for {nb} basis functions: the prior, "
                       f"refilled once every {nb} updates, would decay by forgetting**{nb} "
                       f"< {FORGET_MIN:g} in between (NaN); use forgetting >= "
                       f"{FORGET_MIN ** (1 / nb):.6f} or fewer features")
        for name in ("linear", "orthogonal"):
            if not isinstance(p[name], (bool, np.bool_)):
                raise _bad(f"{name} must be True or False, got {p[name]!r}")
        ls = p["linear_scale"]
        if ls is not None:
            lsa = _as_float_array(ls, "linear_scale")
            if lsa.shape != (self.n_in,) or not (np.isfinite(lsa).all() and (lsa > 0).all()):
                raise _bad(f"linear_scale must be None or {self.n_in} finite positive numbers, "
                           f"got shape {lsa.shape}")
            if not p["linear"]:
                raise _bad("linear_scale scales the linear features: it needs linear=True")
            if p["forgetting"] != 1.0:
                raise _bad("linear_scale needs forgetting=1 (forgetting refills a uniform "
                           "prior)")
        sd = p["seed"]
        if isinstance(sd, bool) or not isinstance(sd, numbers.Integral) or sd < 0:
            raise _bad(f"seed must be a non-negative integer, got {sd!r}")
        ell = _as_float_array(p["length_scales"], "length_scales")
        if ell.ndim == 0:
            ell = np.full((1, self.n_in), float(ell))
        elif ell.shape == (self.n_in,):
            ell = ell.reshape(1, -1).copy()
        elif ell.shape != (self.n_out, self.n_in):
            raise _bad(f"length_scales must be a scalar, ({self.n_in},) or "
                       f"({self.n_out}, {self.n_in}); got shape {ell.shape}")
        if not (np.isfinite(ell).all() and (ell > 0).all()):
            raise _bad("length_scales must be finite and positive")
        out = []
        for name in ("signal_var", "noise_var"):
            a = _as_float_array(p[name], name)
            if a.ndim == 0:
                a = np.full(self.n_out, float(a))
            if a.shape != (self.n_out,):
                raise _bad(f"{name} must be a scalar or ({self.n_out},); got shape {a.shape}")
            if not (np.isfinite(a).all() and (a >= VAR_RANGE[0]).all()
                    and (a <= VAR_RANGE[1]).all()):
                raise _bad(f"{name} must be finite, in [{VAR_RANGE[0]:g}, {VAR_RANGE[1]:g}], "
                           f"got {a.tolist()}")
            out.append(a.astype(np.float64))
        sf2, sn2 = out
        r = sn2 / sf2
        if not ((r >= RATIO_RANGE[0]) & (r <= RATIO_RANGE[1])).all():
            raise _bad(f"noise_var / signal_var must be in [{RATIO_RANGE[0]:g}, "
                       f"{RATIO_RANGE[1]:g}] (the prior's weight in the Cholesky factor; "
                       f"beyond, the factor is singular to double precision), got "
                       f"{r.tolist()}")
        G = ell.shape[0]
        ratio = (sn2 / sf2).reshape(G, -1)
        if not np.allclose(ratio, ratio[:, :1], rtol=1e-9, atol=0.0):
            raise _bad("with shared length_scales every output needs the same noise_var/"
                       "signal_var ratio (it is what the one Cholesky factor holds); give "
                       "(n_out, n_in) length_scales for independent outputs")
        return ell.astype(np.float64), sf2, sn2

    @property
    def params(self) -> dict[str, Any]:
        """The parameters as given (arrays as lists), a copy."""
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                for k, v in self._params.items()}

    @property
    def n_groups(self) -> int:
        """Feature groups: 1 (shared length-scales) or n_out (per-output ARD)."""
        return self._ell.shape[0]

    @property
    def n_basis(self) -> int:
        """Number of basis functions per group: 2·n_features (+ n_in + 1 if linear)."""
        lin = self.n_in + 1 if self._params["linear"] else 0
        return 2 * int(self._params["n_features"]) + lin

    @property
    def length_scales(self) -> Array:
        """(n_groups, n_in) length-scales."""
        return self._ell.copy()

    @property
    def n_data(self) -> int:
        """Number of samples learned."""
        return int(self._st[0])

    def _draws(self) -> Array:
        """(n_groups, D, n_in) frequencies for unit length-scales, from ``seed``: i.i.d.
        N(0, I) rows, or with ``orthogonal`` blocks of n_in rows s_i·q_i, q_i the rows
        of a Haar-random orthogonal matrix, s_i ~ χ(n_in) (Yu et al. 2016: each row
        is still N(0, I), rows within a block orthogonal: a kernel estimate of lower
        variance)."""
        G, D, d = self.n_groups, int(self._params["n_features"]), self.n_in
        rng = np.random.default_rng(int(self._params["seed"]))
        if not self._params["orthogonal"]:
            return rng.standard_normal((G, D, d))
        E = np.empty((G, D, d))
        for g in range(G):
            for k0 in range(0, D, d):
                Q, R = np.linalg.qr(rng.standard_normal((d, d)))
                Q = Q * np.where(np.diag(R) < 0, -1.0, 1.0)  # Haar: fix the signs
                s = np.sqrt(rng.chisquare(d, d))
                E[g, k0:k0 + d] = (s[:, None] * Q.T)[:D - k0]
        return E

    def _init_state(self) -> None:
        G, n = self.n_groups, self.n_basis
        m = self.n_out // G
        self._Om = self._draws() / self._ell[:, None, :]
        self._ratio = (self._sn2 / self._sf2).reshape(G, m)[:, 0].copy()
        self._Rp = np.zeros((G, n * (n + 1) // 2))
        diag = np.array([k * n - (k * (k - 1)) // 2 for k in range(n)])
        self._Rp[:, diag] = np.sqrt(self._ratio)[:, None] * self._prior_scale()[None, :]
        self._W = np.zeros((G, n, m))
        self._B = np.zeros((G, n, m))
        self._st = np.zeros(2)
        self._ws = np.zeros(4 * n + m)
        self._out = np.zeros(self.n_out)
        self._var = np.zeros(G)

    def _init_sync(self) -> None:
        """The lock, state version and per-thread scratch (not pickled). Threads: as the
        networks (rlwpr.network.Network, "Threads"): calls that change the state hold
        the lock; a prediction uses its thread's own workspace and output arrays, and is
        repeated under the lock if an update overlapped it (a version counter), so it
        returns the answer of the state before or after that update."""
        self._lock = threading.RLock()
        self._depth = 0
        self._ver = 0
        self._writer = _Writer(self)  # type: ignore[arg-type]
        self._tls = threading.local()
        fork_safe(self)  # a fork never copies the lock held (rlwpr.network)

    def _scratch(self) -> Array:
        """This thread's workspace for the prediction kernels."""
        ws = getattr(self._tls, "ws", None)
        if ws is None or ws.shape[0] != self._ws.shape[0]:
            ws = self._tls.ws = np.zeros(self._ws.shape[0])
        return ws

    def _prior_scale(self) -> Array:
        """(n_basis,) square roots of the prior precisions relative to σ_n²/σ_f²: 1, and
        ``linear_scale`` for the linear features' inputs."""
        sc = np.ones(self.n_basis)
        ls = self._params.get("linear_scale")
        if ls is not None:
            D = 2 * int(self._params["n_features"])
            sc[D:D + self.n_in] = np.asarray(ls, dtype=np.float64)
        return sc

    def reset(self) -> None:
        """Forget everything learned (back to the prior; same frequencies)."""
        with self._writer:
            self._init_state()

    # ------------------------------------------------------------------ validation
    def _vec(self, a: ArrayLike, size: int, name: str) -> Array:
        if not (type(a) is np.ndarray and a.dtype == np.float64 and a.shape == (size,)
                and a.flags.carray):  # read-only / strided: copied (no new compilation)
            arr = _as_float_array(a, name)
            if arr.ndim == 0 and size == 1:
                arr = arr.reshape(1)
            if arr.shape != (size,):
                raise _bad(f"{name} must have shape ({size},), got {arr.shape}")
            a = _kernel_ready(arr)
        if not np.isfinite(a).all():
            raise _bad(f"{name} contains NaN or inf; the model was not changed")
        return a

    def _batch(self, a: ArrayLike, size: int, name: str) -> Array:
        return _as_batch(a, size, name)

    def _pairs(self, X: ArrayLike, Y: ArrayLike) -> tuple[Array, Array]:
        """Validated (N, n_in), (N, n_out) float64 batches of equal length."""
        Xv = self._batch(X, self.n_in, "X")
        Yv = self._batch(Y, self.n_out, "Y")
        if Xv.shape[0] != Yv.shape[0]:
            raise _bad(f"X and Y have different numbers of samples ({Xv.shape[0]} != "
                       f"{Yv.shape[0]})")
        return Xv, Yv

    def _check_out(self, out: Any) -> Array:
        if type(out) is not np.ndarray or out.dtype != np.float64:
            raise TypeError(f"out must be a float64 numpy array, got {type(out).__name__}")
        if out.shape != (self.n_out,) or not out.flags.c_contiguous or not out.flags.writeable:
            raise _bad(f"out must be a writable contiguous array of shape ({self.n_out},), "
                       f"got shape {out.shape}")
        return out

    # ------------------------------------------------------------------ learning
    def update(self, x: ArrayLike, y: ArrayLike, out: Array | None = None) -> Array:
        """Learn one sample; returns the prediction at x made *before* learning it.

        x: (n_in,), y: (n_out,) (a scalar when n_out == 1). out: optional float64
        (n_out,) array to write the prediction into (no allocation). Bad input →
        ValueError/TypeError, model unchanged.

        A block of samples, x (k, n_in) and y (k, n_out): learned as one block, in
        order — the factor R is streamed through once per block instead of twice per
        sample (the update's cost on a large model is that memory traffic), and the
        state equals that of k single updates to rounding (the factor and Φᵀy are the
        same operations; the weights are solved exactly, W = A⁻¹Φᵀy, where the
        recursion reaches them up to rounding). Returns the predictions of the model
        *before* the block (k, n_out): what a controller had while the samples were
        taken. ``out`` is for single samples only.
        """
        if isinstance(x, np.ndarray) and x.ndim == 2:
            return self._update_block(x, y, out)
        xv = self._vec(x, self.n_in, "x")
        yv = self._vec(y, self.n_out, "y")
        buf = np.empty(self.n_out) if out is None else self._check_out(out)
        with self._writer:
            r = K.update(self._Om, self._Rp, self._W, self._B, self._ratio, self._st,
                         self._lam, xv, yv, self._ws, buf)
        if r < 0:  # pragma: no cover - impossible with a positive prior
            raise FloatingPointError("SSGPR: the Cholesky factor became singular")
        return buf

    #: rows learned per call of the block kernel (its scratch: ~2·BLOCK·n floats)
    BLOCK = 32

    def _update_block(self, X: Array, Y: ArrayLike, out: Any) -> Array:
        if out is not None:
            raise _bad("out= is for a single sample; a block returns a new array")
        Xv, Yv = self._pairs(X, Y)
        res = np.empty((Xv.shape[0], self.n_out))
        n, m = self.n_basis, self._W.shape[2]
        b = min(self.BLOCK, Xv.shape[0])
        need = 2 * b * n + 2 * b + 2 * b * m + m * n
        r = 0
        with self._writer:
            bws = getattr(self, "_bws", None)
            if bws is None or bws.shape[0] < need:
                bws = self._bws = np.zeros(need)
            # U = R⁻ᵀB, carried from block to block while nothing else changed R or B
            rp, at, U = getattr(self, "_ucache", (None, -1.0, None))
            have = rp is self._Rp and at == self._st[0]
            if not have:
                U = np.empty((self.n_groups, m, n))
            many = Xv.shape[0] > self.BLOCK  # learned in chunks; predicted before all
            if many:
                K.predict_batch(self._Om, self._Rp, self._W, Xv, self._ws, res,
                                np.empty((Xv.shape[0], self.n_groups)), False)
            sink = np.empty((self.BLOCK, self.n_out)) if many else res
            for i in range(0, Xv.shape[0], self.BLOCK):
                j = min(i + self.BLOCK, Xv.shape[0])
                r = min(r, K.update_block(self._Om, self._Rp, self._W, self._B, self._ratio,
                                          self._st, self._lam, Xv[i:j], Yv[i:j], bws,
                                          sink[:j - i] if many else res[i:j], U, have))
                have = True
            self._ucache = (self._Rp, float(self._st[0]), U)
        if r < 0:  # pragma: no cover - impossible with a positive prior
            raise FloatingPointError("SSGPR: the Cholesky factor became singular")
        return res

    def partial_fit(self, X: ArrayLike, Y: ArrayLike) -> Array:
        """Learn the rows of (X, Y) once each, in order; returns the predictions made
        before each row was learned (N, n_out)."""
        Xv, Yv = self._pairs(X, Y)
        out = np.empty((Xv.shape[0], self.n_out))
        with self._writer:
            r = K.update_batch(self._Om, self._Rp, self._W, self._B, self._ratio, self._st,
                               self._lam, Xv, Yv, self._ws, out)
        if r < 0:  # pragma: no cover
            raise FloatingPointError("SSGPR: the Cholesky factor became singular")
        return out

    def fit(self, X: ArrayLike, Y: ArrayLike) -> SSGPR:
        """Learn (X, Y) in the given order (one pass: the posterior does not improve
        with repeated presentations, it would count the data twice). Returns self."""
        self.partial_fit(X, Y)
        return self

    def refresh_weights(self) -> None:
        """Recompute the weights exactly, W = A⁻¹b, from the factor and b (the batch
        solution; the recursive update agrees with it to rounding)."""
        with self._writer:
            K.exact_weights(self._Rp, self._B, self._W, self._ws)

    # ------------------------------------------------------------------ prediction
    def predict(self, X: ArrayLike, cutoff: float | None = None, return_var: bool = False,
                out: Array | None = None) -> Array | tuple[Array, Array]:
        """Posterior mean for one sample ((n_in,) → (n_out,)) or a batch ((N, n_in) →
        (N, n_out)). return_var: also the predictive variance of y, σ_n²(1 + zᵀA⁻¹z)
        (same shape; an extra O(n²) triangular solve per sample and group).
        ``cutoff`` is accepted for the networks' call signature ``predict(x, cutoff)``
        (the feed-forward modules use it) and ignored: there are no activations here."""
        if not (type(X) is np.ndarray and X.dtype == np.float64 and X.shape == (self.n_in,)
                and X.flags.carray):
            arr = _as_float_array(X, "X")
            if arr.ndim > 1:
                if out is not None:
                    raise _bad("out= is for a single sample; a batch returns a new array")
                Xv = self._batch(arr, self.n_in, "X")
                mean = np.empty((Xv.shape[0], self.n_out))
                v = np.empty((Xv.shape[0], self.n_groups))
                want = bool(return_var)
                self._read(lambda: K.predict_batch(self._Om, self._Rp, self._W, Xv,
                                                   self._scratch(), mean, v, want))
                if not return_var:
                    return mean
                return mean, self._sn2 * (1.0 + np.repeat(v, self.n_out // self.n_groups, 1))
            X = self._vec(arr, self.n_in, "x")
        elif not np.isfinite(X).all():
            raise _bad("x contains NaN or inf")
        buf = np.empty(self.n_out) if out is None else self._check_out(out)
        if return_var:
            var = np.empty(self.n_groups)
            self._read(lambda: K.predict_var_one(self._Om, self._Rp, self._W, X,
                                                 self._scratch(), buf, var))
            return buf, self._sn2 * (1.0 + np.repeat(var, self.n_out // self.n_groups))
        self._read(lambda: K.predict_one(self._Om, self._W, X, self._scratch(), buf))
        return buf

    def _read(self, f: Any) -> None:
        """Run the read-only kernel call f(); again under the lock if an update overlapped."""
        v = self._ver
        f()
        if v & 1 or self._ver != v:
            with self._lock:
                f()

    # ------------------------------------------------------------------ hyper-parameters
    def fit_hyperparameters(self, X: ArrayLike, Y: ArrayLike, n_subsample: int = 1000,
                            seed: int = 0, max_iter: int = 200,
                            isotropic: bool = False, min_noise: float = 1e-4,
                            holdout: float = 0.0, block: int = 300,
                            n_select: int = 10000, blas_threads: int | None = 1) -> SSGPR:
        """Length-scales, σ_f², σ_n² by maximising an exact GP's marginal likelihood
        on a seeded subsample of (X, Y) (at most ``n_subsample`` rows); see
        :func:`rlwpr.gp_hyper.fit_gp_hyperparameters`.

        Shared length-scales (one group): one ARD kernel for all outputs, each
        output scaled by its RMS (so the noise/signal ratio is common); per-output
        length-scales: one fit per output. ``isotropic``: one length-scale for
        all inputs. ``min_noise``: floor of σ_n² relative to the (scaled) outputs'
        mean square (see :func:`rlwpr.gp_hyper.fit_gp_hyperparameters`).

        ``holdout`` > 0: then adapt the GP's values to *this* model's finite set of
        features. The exact GP's evidence is the wrong criterion for them: its
        noise is the data's (≈ 0 on simulated torques), but a model of 2D random
        features also misfits by its kernel approximation, and its
        long-length-scale directions are nearly collinear features; with the
        GP's ratio σ_n²/σ_f² (1e-10 on E1) the weights interpolate the training
        movements and extrapolate badly, more so with more features. So: X, Y
        (in time order) are cut into contiguous blocks of ``block`` rows (≥ one
        movement), at most ``n_select`` rows of them are drawn (seeded), a
        fraction ``holdout`` of those blocks is held out, and the factor c of
        ℓ ← c·ℓ (in :data:`SELECT_SCALES`) and the ratio r = σ_n²/σ_f² (in
        :data:`SELECT_RATIOS` or the GP's) with the least held-out nMSE of the
        closed-form posterior mean of these very features, (ΦᵀΦ + r I)⁻¹Φᵀy,
        are kept (σ_n² ← r·σ_f²: the *effective* noise of the finite model).

        ``blas_threads``: BLAS threads during the fit (None: leave as is; needs
        threadpoolctl, else ignored). 1 by default: the matrices are small, and on
        a busy 2-core machine a multi-threaded BLAS made one NLL evaluation on
        1000 rows 20–70× slower (4–12 s against 0.15 s).

        Then the frequencies are redrawn (same seed) and the learned state is reset
        to the new prior. Needs scipy. Returns self; ``hyperparameter_fit`` holds
        the fit's details (time, NLL, the selection's table).
        """
        Xv = self._batch(X, self.n_in, "X")
        Yv = self._batch(Y, self.n_out, "Y")
        if Xv.shape[0] != Yv.shape[0]:
            raise _bad(f"X and Y have different numbers of samples ({Xv.shape[0]} != "
                       f"{Yv.shape[0]})")
        if isinstance(holdout, bool) or not isinstance(holdout, numbers.Real) \
                or not 0.0 <= holdout < 1.0:
            raise _bad(f"holdout must be a fraction in [0, 1), got {holdout!r}")
        for name, v in (("block", block), ("n_select", n_select)):
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 1:
                raise _bad(f"{name} must be a positive integer, got {v!r}")
        if blas_threads is not None and (isinstance(blas_threads, bool) or not isinstance(
                blas_threads, numbers.Integral) or blas_threads < 1):
            raise _bad(f"blas_threads must be None or a positive integer, got {blas_threads!r}")
        if holdout > 0 and Xv.shape[0] < 2 * block:
            raise _bad(f"holdout needs at least two blocks of {block} rows; got "
                       f"{Xv.shape[0]} rows")
        with _blas_limit(blas_threads):
            info, ell, sf2, sn2 = self._fit_hyper(Xv, Yv, n_subsample, seed, max_iter,
                                                  isotropic, min_noise, holdout, block,
                                                  n_select)
        new = {**self._params, "length_scales": ell if self.n_groups > 1 else ell[0],
               "signal_var": sf2, "noise_var": sn2}
        ell, sf2, sn2 = self._check_params(new)
        with self._writer:
            self._ell, self._sf2, self._sn2 = ell, sf2, sn2
            self._params = {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                            for k, v in new.items()}
            self._init_state()
        self.hyperparameter_fit = info
        return self

    def _fit_hyper(self, Xv: Array, Yv: Array, n_subsample: int, seed: int, max_iter: int,
                   isotropic: bool, min_noise: float, holdout: float, block: int,
                   n_select: int) -> tuple[dict[str, Any], Array, Array, Array]:
        t0 = time.perf_counter()
        rng = np.random.default_rng(seed)
        idx = rng.permutation(Xv.shape[0])[:max(2, int(n_subsample))]
        Xs, Ys = Xv[idx], Yv[idx]
        G = self.n_groups
        ell = np.empty((G, self.n_in))
        sf2, sn2 = np.empty(self.n_out), np.empty(self.n_out)
        info: dict[str, Any] = {"n_subsample": len(idx), "groups": []}
        for g in range(G):
            cols = list(range(self.n_out)) if G == 1 else [g]
            rms = np.sqrt((Ys[:, cols] ** 2).mean(axis=0))
            rms = np.where(rms > 1e-12, rms, 1.0)
            res = fit_gp_hyperparameters(Xs, Ys[:, cols] / rms, max_iter=max_iter,
                                         isotropic=isotropic, min_noise=min_noise)
            ell[g] = res["length_scales"]
            sf2[cols] = res["signal_var"] * rms ** 2
            sn2[cols] = res["noise_var"] * rms ** 2
            info["groups"].append({k: res[k] for k in ("nll", "n_iter", "success")})
        info["gp_seconds"] = time.perf_counter() - t0
        if holdout > 0:
            E = self._draws()
            tr, va = _holdout_blocks(Xv.shape[0], block, n_select, holdout,
                                     np.random.default_rng(seed + 1))
            for g in range(G):
                cols = list(range(self.n_out)) if G == 1 else [g]
                c, r, table = _select_scale_ratio(
                    Xv, Yv[:, cols], tr, va, E[g], ell[g], sn2[cols[0]] / sf2[cols[0]],
                    bool(self._params["linear"]), self._params.get("linear_scale"))
                ell[g] *= c
                sn2[cols] = r * sf2[cols]
                info["groups"][g].update({"gp_ratio": float(sn2[cols[0]] / sf2[cols[0]]),
                                          "scale": c, "ratio": r, "holdout_nmse": table})
            info["select_rows"] = [int(tr.size), int(va.size)]
        info["seconds"] = time.perf_counter() - t0
        return info, ell, sf2, sn2

    # ------------------------------------------------------------------ persistence
    def _arrays(self) -> dict[str, Array]:
        return {"Om": self._Om, "Rp": self._Rp, "W": self._W, "B": self._B,
                "ratio": self._ratio, "st": self._st}

    def save(self, path: str | os.PathLike[str]) -> None:
        """Save to a versioned, code-free ``.npz`` (the format of :mod:`rlwpr.io`,
        class "SSGPR"; entries Om, Rp, W, B, ratio, st)."""
        with self._lock:  # one state, not one taken half-way through an update
            header = {"format": MODEL_FORMAT, "format_version": MODEL_FORMAT_VERSION,
                      "class": "SSGPR",
                      "n_in": self.n_in, "n_out": self.n_out, "params": self.params,
                      "library_version": __version__}
            text = np.array(json.dumps(header))
            arrays = {k: v.copy() for k, v in self._arrays().items()}
        atomic_write(path, lambda fh: np.savez_compressed(fh, header=text, **arrays))

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, max_bytes: int | None = None) -> SSGPR:
        """Read a file written by :meth:`save` (also reached through :func:`rlwpr.load`).

        ``max_bytes``: the most memory (arrays read and the model's own) the file may
        make this call allocate (default: the read budget of :class:`rlwpr._files.NpzReader`,
        64 MB + 256 × the file size)."""
        where = repr(os.fspath(path))
        need = ("Om", "Rp", "W", "B", "ratio", "st")
        # bounded reading (rlwpr._files.NpzReader: regular files only, sizes checked before
        # decompressing). The shapes of every array follow from the header; they are
        # checked against the arrays' own headers, and the memory the model needs against
        # the budget, before any array is read or the model (whose Cholesky factor is
        # O(n_features²)) is built.
        with NpzReader(path, "rlwpr SSGPR model file", budget=max_bytes) as z:
            header = z.json_header(need, "SSGPR model file", where)
            if not isinstance(header, dict) or header.get("format") != MODEL_FORMAT \
                    or header.get("class") != "SSGPR":
                raise ValueError(f"{where} is not an rlwpr SSGPR model file")
            ver = header.get("format_version")
            if not isinstance(ver, int) or not 1 <= ver <= MODEL_FORMAT_VERSION:
                raise ValueError(f"{where} has format version {ver!r}; this library reads "
                                 f"1..{MODEL_FORMAT_VERSION}")
            shapes = _file_shapes(header, where)
            for k in need:
                shp, dt = z.info(k)
                if shp != shapes[k] or dt != np.float64:
                    raise ValueError(f"{where}: the header's sizes do not match its arrays "
                                     f"(entry {k} is {shp} {dt}, the header gives "
                                     f"{shapes[k]} float64)")
            nbytes = 2 * 8 * sum(math.prod(v) for v in shapes.values())  # read + model
            if nbytes > z.budget:
                raise ValueError(f"{where}: an SSGPR of this header needs {nbytes} bytes, "
                                 f"more than the {z.budget} allowed for a file of {z.size} "
                                 "bytes (pass max_bytes= to allow more)")
            arrays = {k: z.read(k, np.float64, shapes[k]) for k in need}
        p = header["params"]
        try:
            model = cls(header["n_in"], header["n_out"], **p)
        except (KeyError, TypeError, ValueError, OverflowError, MemoryError) as exc:
            raise ValueError(f"invalid parameters in {where}: {exc}") from None
        for k, a in arrays.items():
            ref = getattr(model, f"_{k}")
            if a.dtype != np.float64 or a.shape != ref.shape:
                raise ValueError(f"entry {k} in {where} has shape {a.shape} / {a.dtype}, "
                                 f"expected {ref.shape} float64")
            if not np.isfinite(a).all():
                raise ValueError(f"entry {k} in {where} has NaN or inf")
        n = model.n_basis
        diag = np.array([k * n - (k * (k - 1)) // 2 for k in range(n)])
        if not (arrays["Rp"][:, diag] > 0).all() or not (arrays["ratio"] > 0).all():
            raise ValueError(f"the Cholesky factor in {where} is not positive definite")
        st = arrays["st"]
        if st[0] < 0 or st[0] != math.floor(st[0]) or not 0 <= st[1] < n:
            raise ValueError(f"inconsistent counters in {where}")
        for k, a in arrays.items():
            setattr(model, f"_{k}", np.ascontiguousarray(a))
        return model

    _UNPICKLED = ("_lock", "_depth", "_ver", "_writer", "_tls", "_bws", "_ucache")

    def __getstate__(self) -> dict[str, Any]:
        with self._lock:  # a consistent copy, not one taken half-way through an update
            return {k: (v.copy() if isinstance(v, np.ndarray) else v)
                    for k, v in self.__dict__.items() if k not in self._UNPICKLED}

    def __setstate__(self, state: dict[str, Any]) -> None:
        # pickling works (joblib, multiprocessing) but is not the file format (save/load);
        # unpickled arrays may be read-only, which the compiled kernels cannot write
        for k, v in state.items():
            if isinstance(v, np.ndarray) and not v.flags.writeable:
                state[k] = v.copy()
        self.__dict__.update({k: v for k, v in state.items() if k not in self._UNPICKLED})
        self._init_sync()

    def __repr__(self) -> str:
        return (f"SSGPR(n_in={self.n_in}, n_out={self.n_out}, n_features="
                f"{self._params['n_features']}, groups={self.n_groups}, n_data={self.n_data})")



def _file_shapes(header: dict[str, Any], where: str) -> dict[str, tuple[int, ...]]:
    """The shapes of an SSGPR file's arrays as its header's sizes and parameters give them
    (without building the model); ValueError for a header that gives none."""
    n_in, n_out, p = header.get("n_in"), header.get("n_out"), header.get("params")
    for name, v in (("n_in", n_in), ("n_out", n_out)):
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 100_000:
            raise ValueError(f"{where}: header field {name!r} must be an integer in "
                             f"[1, 100000], got {v!r}")
    if not isinstance(p, dict):
        raise ValueError(f"{where}: header field 'params' must be an object")
    nf = p.get("n_features", DEFAULTS["n_features"])
    if isinstance(nf, bool) or not isinstance(nf, int) or not 1 <= nf <= 20000:
        raise ValueError(f"{where}: invalid n_features {nf!r}")
    try:
        ell_shape = np.shape(p.get("length_scales", DEFAULTS["length_scales"]))
    except (TypeError, ValueError):
        ell_shape = (-1,)
    G = n_out if len(ell_shape) == 2 else 1
    lin = p.get("linear", DEFAULTS["linear"])
    n = 2 * nf + (n_in + 1 if lin is True else 0)
    m = n_out // G
    return {"Om": (G, nf, n_in), "Rp": (G, n * (n + 1) // 2), "W": (G, n, m), "B": (G, n, m),
            "ratio": (G,), "st": (2,)}


def _blas_limit(n: int | None) -> Any:
    """A context limiting BLAS to n threads (threadpoolctl), or doing nothing."""
    import contextlib

    if n is None:
        return contextlib.nullcontext()
    try:
        import scipy.linalg  # noqa: F401  (load scipy's own BLAS first, so it is limited too)
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional
        return contextlib.nullcontext()
    return threadpool_limits(limits=int(n), user_api="blas")


def _holdout_blocks(N: int, block: int, n_select: int, holdout: float,
                    rng: np.random.Generator) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Row indices (train, held out) of ≤ n_select rows in contiguous blocks of ``block``
    rows, a fraction ``holdout`` of the drawn blocks (at least one) held out."""
    nb = -(-N // block)
    k = int(min(nb, max(2, n_select // block)))
    chosen = np.sort(rng.choice(nb, size=k, replace=False))
    n_va = int(min(k - 1, max(1, round(holdout * k))))
    va_blocks = set(rng.choice(chosen, size=n_va, replace=False).tolist())
    tr, va = [], []
    for b in chosen.tolist():
        (va if b in va_blocks else tr).append(np.arange(b * block, min(N, (b + 1) * block)))
    return np.concatenate(tr), np.concatenate(va)


def _select_scale_ratio(X: Array, Y: Array, tr: NDArray[np.int64], va: NDArray[np.int64],
                        E: Array, ell: Array, gp_ratio: float, linear: bool,
                        linear_scale: Any = None) -> tuple[float, float, list[list[float]]]:
    """The (length-scale factor c, ratio r) of the least held-out nMSE of the batch
    posterior mean W = (ΦᵀΦ + r I)⁻¹ΦᵀY of the features D^-½[cos(Ωx); sin(Ωx)(; x; 1)],
    Ω = E/(cℓ) (E: the model's standard-normal draws), trained on rows ``tr`` and
    scored on rows ``va`` (nMSE per output, averaged); the linear features' inputs
    divided by ``linear_scale`` (the model's prior, see :class:`SSGPR`). Returns (c, r,
    table of [c, r, nMSE] rows)."""
    ls = np.ones(X.shape[1]) if linear_scale is None else np.asarray(linear_scale, float)
    D = E.shape[0]
    ratios = sorted({*SELECT_RATIOS, float(gp_ratio)})
    var = Y[va].var(axis=0)
    var = np.where(var > 1e-12, var, 1.0)

    def phi(Om: Array, Xr: Array) -> Array:
        A = Xr @ Om.T
        parts = [np.cos(A), np.sin(A)]
        if linear:
            parts += [Xr / ls, np.ones((len(Xr), 1))]
        return np.hstack(parts) / math.sqrt(D)

    table: list[list[float]] = []
    for c in SELECT_SCALES:
        Om = E / (c * ell)
        Pt, Pv = phi(Om, X[tr]), phi(Om, X[va])
        ev, V = np.linalg.eigh(Pt.T @ Pt)
        VB = V.T @ (Pt.T @ Y[tr])
        PvV = Pv @ V
        for r in ratios:
            pred = PvV @ (VB / (np.maximum(ev, 0.0) + r)[:, None])
            table.append([c, r, float((((pred - Y[va]) ** 2).mean(axis=0) / var).mean())])
    best = min(table, key=lambda t: t[2])
    return best[0], best[1], table
