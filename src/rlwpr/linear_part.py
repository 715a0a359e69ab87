"""A global linear part for LWPR / RFWR: never worse than a linear model.

With ``linear=True`` the network's prediction is

    ŷ(x) = b(x) + ŷ_RF(x),    b(x) = W_linᵀ [x/norm_in; 1]

where b is one global linear model per output, learned on-line by recursive
least squares (RLS) on (x, y) itself, and the receptive fields learn the
*residual* y − b(x) with b as it is *after* the RLS step of this sample (the
a-posteriori residual: on a linear function it is ~0 from the first sample,
so the RFs learn nothing spurious while the RLS converges). ``update``
returns b(x) + ŷ_RF(x), both as computed during the update. Why: on the
PUMA 560 inverse dynamics LWPR on its own loses to a plain linear fit (issue
13: 0.0487 against Ridge's 0.0439), because RFs that have not seen a region
extrapolate badly or predict nothing; here the linear part carries the global
trend everywhere (where no RF is active the prediction *is* the linear fit),
and the RFs only add local corrections. The RLS is the exact on-line
least-squares solution (ridge ``1/linear_P0`` on normalised inputs), so the
linear part converges to the batch least-squares fit of the data seen.

When it does not help: the linear part is *global*, so where the inputs leave the
region the training data covered it extrapolates the least-squares trend of that
data, while plain LWPR predicts from its nearest RFs (or 0). Measured
(``benchmarks/lwpr_linear.py``, E1's LWPR settings, test nMSE without → with):
E1 quick 0.209 → 0.025, the KUKA log's held-out whole trajectories 0.25 → 0.11, but
its last 30 % of every trajectory 0.95 → 1.31 and a synthetic set without a global
trend 0.093 → 0.111; a 12× loss (0.048 → 0.57) was reported on another arm's last
30 % of the time.

RLS with forgetting λ = ``linear_lambda`` (1: plain least squares):
k = P x̃ / (λ + x̃ᵀP x̃), W ← W + k (y − Wᵀx̃)ᵀ, P ← (P − k x̃ᵀP)/λ,
symmetrised. O((n+1)²) per update, compiled, no allocation.

Fuzzy view: the linear part is a *background rule* ("whatever x, add
a_0 + aᵀx"), see :class:`rlwpr.fuzzy.RuleBase` (``background_slope``,
``background_intercept``). It is a separate module so that the RF learning
rule in :mod:`rlwpr._kernels` is untouched: one call before and one after the
kernels' update, one addition after their prediction.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numba
import numpy as np

from . import _kernels as K
from . import _layout as L
from . import _params as P

_JIT = {"cache": True, "nogil": True}

#: The linear part's parameters' defaults (types and ranges: rlwpr._params.LINEAR, checked
#: with the network's other parameters).
LINEAR_DEFAULTS: dict[str, Any] = P.defaults(P.LINEAR)


@numba.njit(**_JIT)
def lin_predict(LW, nin, x, out):
    """out (n_out,) ← W_linᵀ [x/norm_in; 1]."""
    n = nin.shape[0]
    for j in range(LW.shape[1]):
        a = LW[n, j]
        for i in range(n):
            a += LW[i, j] * (x[i] / nin[i])
        out[j] = a


@numba.njit(**_JIT)
def lin_update(LW, LP, lam, nin, x, y, ws):
    """One RLS step on (x, y); ws needs 2(n+1) + n_out floats."""
    n = nin.shape[0]
    m = n + 1
    xt = ws[:m]
    Px = ws[m:2 * m]
    for i in range(n):
        xt[i] = x[i] / nin[i]
    xt[n] = 1.0
    den = lam
    for i in range(m):
        a = 0.0
        for k in range(m):
            a += LP[i, k] * xt[k]
        Px[i] = a
        den += xt[i] * a
    for j in range(LW.shape[1]):
        e = y[j]
        for i in range(m):
            e -= LW[i, j] * xt[i]
        for i in range(m):
            LW[i, j] += Px[i] / den * e
    for i in range(m):
        for k in range(i, m):
            v = (LP[i, k] - Px[i] * Px[k] / den) / lam
            LP[i, k] = v
            LP[k, i] = v


@numba.njit(**_JIT)
def update_batch(F, G, S, prm, lay, ws, X, Y, start, out, cap, LW, LP, lam, nin, lws):
    """K.update for rows start.. of (X, Y) with the residual target; stops (returns the
    next row) when an output's RF count reaches cap, as K.update_batch does."""
    n_out = Y.shape[1]
    lp = lws[:n_out]
    res = lws[n_out:2 * n_out]
    rws = lws[2 * n_out:]
    i = start
    while i < X.shape[0]:
        lin_update(LW, LP, lam, nin, X[i], Y[i], rws)
        lin_predict(LW, nin, X[i], lp)
        for j in range(n_out):
            res[j] = Y[i, j] - lp[j]
        r = K.update(F, G, S, prm, lay, ws, X[i], res, out[i])
        for j in range(n_out):
            out[i, j] += lp[j]
        i += 1
        if r >= cap:
            break
    return i


class LinearPart:
    """Mixin for :class:`~rlwpr.network.Network` subclasses: the ``linear`` option."""

    _EXTRA_STATE: ClassVar[tuple[str, ...]] = ("LW", "LP")

    def __init__(self, n_in: int, n_out: int = 1, **params: Any) -> None:
        super().__init__(n_in, n_out, **params)  # type: ignore[call-arg]
        self._init_linear()

    def _init_linear(self) -> None:
        p = self._params  # type: ignore[attr-defined]  # checked by Network._build_prm
        lam, p0 = p["linear_lambda"], p["linear_P0"]
        n, n_out = self.n_in, self.n_out  # type: ignore[attr-defined]
        self._lam_lin = float(lam)
        if p["linear"]:
            self._LW = np.zeros((n + 1, n_out))
            self._LP = np.eye(n + 1) * float(p0)
            self._lws = np.zeros(4 * n_out + 2 * (n + 1))
        else:
            self._LW = self._LP = None
        self._set_plain()  # type: ignore[attr-defined]  # the fast path: no linear part

    def _nin(self) -> np.ndarray:
        return self._prm[L.prm_slice("norm_in", self.n_in, self.n_out)]  # type: ignore[attr-defined]

    # -------------------------------------------------------------- hooks
    # Threads: the linear part is state like the RFs. It changes only under the model's
    # writer lock, together with the RF update of the same sample, and is read inside the
    # same version check as the RFs (Network, "Threads"): a prediction, a save or a pickle
    # sees both parts of one state. A refused update restores it (nothing changed).
    def _update(self, x: Any, y: Any, out: Any) -> np.ndarray:
        if self._LW is None:
            return super()._update(x, y, out)  # type: ignore[misc]
        xv = self._vec(x, self.n_in, "x")  # type: ignore[attr-defined]
        yv = self._vec(y, self.n_out, "y")  # type: ignore[attr-defined]
        if not np.isfinite(xv).all():
            raise ValueError("x contains NaN or inf; the model was not changed")
        if not np.isfinite(yv).all():
            raise ValueError("y contains NaN or inf; the model was not changed")
        buf = np.empty(self.n_out) if out is None else self._check_out(out)  # type: ignore
        lp = np.empty(self.n_out)  # type: ignore[attr-defined]
        with self._writer:  # type: ignore[attr-defined]
            LW0, LP0 = self._LW.copy(), self._LP.copy()
            nin = self._nin()
            lin_update(self._LW, self._LP, self._lam_lin, nin, xv, yv, self._lws)
            lin_predict(self._LW, nin, xv, lp)
            res = yv - lp
            if self._robust:  # type: ignore[attr-defined]
                res = self._robust_target(xv, res)  # type: ignore[attr-defined]
            r = K.update(self._F, self._G, self._S, self._prm, self._lay,  # type: ignore
                         self._ws, xv, res, buf)  # type: ignore[attr-defined]
            if r < 0:  # refused (x or the residual too large): the linear part as it was
                self._LW[...] = LW0
                self._LP[...] = LP0
            elif r >= self.capacity:  # type: ignore[attr-defined]
                self._ensure_capacity(r)  # type: ignore[attr-defined]
        if r < 0:
            self._raise_status(r)  # type: ignore[attr-defined]
        buf += lp
        return buf

    def _learn_batch(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        if self._LW is None:
            return super()._learn_batch(X, Y)  # type: ignore[misc]
        out = np.empty((X.shape[0], self.n_out))  # type: ignore[attr-defined]
        i = 0
        while i < X.shape[0]:
            i = update_batch(self._F, self._G, self._S, self._prm, self._lay,  # type: ignore
                             self._ws, X, Y, i, out, self.capacity, self._LW,  # type: ignore
                             self._LP, self._lam_lin, self._nin(), self._lws)
            self._ensure_capacity(int(self._S[:, L.S_NUM_RFS].max()))  # type: ignore
        return out

    def _read(self, f: Any) -> Any:
        """f() (reads the state) as one state: repeated under the lock if an update overlapped."""
        v = self._ver  # type: ignore[attr-defined]
        r = f()
        if v & 1 or self._ver != v:  # type: ignore[attr-defined]
            with self._lock:  # type: ignore[attr-defined]
                r = f()
        return r

    def _predict(self, X: Any, cutoff: float, return_conf: bool, advance: bool,
                 out: Any = None) -> Any:
        if self._LW is None:
            return super()._predict(X, cutoff, return_conf, advance, out)  # type: ignore[misc]
        sup = super()._predict  # type: ignore[misc]

        def both() -> tuple[Any, np.ndarray]:
            res = sup(X, cutoff, return_conf, advance, out)
            y = res[0] if return_conf else res
            LW, nin = self._LW, self._nin()
            Xa = X if type(X) is np.ndarray and X.dtype == np.float64 else \
                np.asarray(X, dtype=np.float64)
            if y.ndim == 1:
                lp = np.empty(self.n_out)  # type: ignore[attr-defined]
                lin_predict(LW, nin, np.ascontiguousarray(Xa.reshape(-1)), lp)
            else:
                lp = (Xa / nin) @ LW[:-1] + LW[-1]
            return res, lp

        res, lp = self._read(both)
        (res[0] if return_conf else res)[...] += lp
        return res

    def jacobian(self, x: Any, cutoff: float = 0.001) -> np.ndarray:
        if self._LW is None:
            return super().jacobian(x, cutoff)  # type: ignore[misc]
        sup = super().jacobian  # type: ignore[misc]
        return self._read(lambda: sup(x, cutoff) + (self._LW[:-1] / self._nin()[:, None]).T)

    # -------------------------------------------------------------- views and state
    def linear_part(self, output: int = 0) -> tuple[np.ndarray, float]:
        """(slope (n_in,), intercept) of the global linear part of one output in user
        units (zeros without ``linear=True``)."""
        j = self._check_output(output)  # type: ignore[attr-defined]
        if self._LW is None:
            return np.zeros(self.n_in), 0.0  # type: ignore[attr-defined]
        return self._read(lambda: (self._LW[:-1, j] / self._nin(), float(self._LW[-1, j])))

    def _state(self, copy: bool = True) -> dict[str, np.ndarray]:
        with self._lock:  # type: ignore[attr-defined]  # RFs and linear part of one state
            st = super()._state(copy)  # type: ignore[misc]
            if self._LW is not None:
                st["LW"], st["LP"] = self._LW.copy(), self._LP.copy()
        return st

    def _set_extra_state(self, arrays: dict[str, np.ndarray], where: str) -> None:
        """Restore LW/LP from a file (called by :func:`rlwpr.io.load`)."""
        if self._LW is None:
            if arrays:
                raise ValueError(f"{where} has a linear part but the model has linear=False")
            return
        for k, ref in (("LW", self._LW), ("LP", self._LP)):
            a = arrays.get(k)
            if a is None:
                raise ValueError(f"{where} lacks the linear part's entry {k}")
            if a.dtype != np.float64 or a.shape != ref.shape or not np.isfinite(a).all():
                raise ValueError(f"entry {k} in {where} has the wrong shape/type or NaN/inf")
            ref[...] = a
