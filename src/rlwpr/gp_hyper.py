"""GP hyper-parameters by marginal likelihood (for :meth:`rlwpr.SSGPR.fit_hyperparameters`).

An exact GP on a subsample, not the SSGP marginal likelihood: the exact GP's
evidence is the quantity the random-feature model approximates, it has no
dependence on the random frequencies (the SSGP evidence with D features is
itself noisy in ℓ and over-fits for small D, Lázaro-Gredilla et al. 2010),
and on m rows it costs one m×m Cholesky per evaluation, O(m³) — about 0.1 s
for m = 1000, so L-BFGS with analytic gradients converges in seconds.

Kernel k(x, x') = σ_f² exp(−½ Σ_i (x_i − x'_i)²/ℓ_i²) + σ_n² δ(x, x'),
zero mean. With p outputs sharing the kernel (columns of Y, each scaled by
the caller), the negative log marginal likelihood is

    NLL = ½ tr(Yᵀ K⁻¹ Y) + (p/2) log|K| + (m p / 2) log 2π

and its gradient ∂NLL/∂θ = −½ tr((ααᵀ − p K⁻¹) ∂K/∂θ), α = K⁻¹Y, over
θ = (log ℓ_1..n, log σ_f², log σ_n²). Needs scipy (L-BFGS-B).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

__all__ = ["fit_gp_hyperparameters", "gp_nll"]


def gp_nll(theta: Array, X: Array, Y: Array) -> tuple[float, Array]:
    """(NLL, gradient) at θ = (log ℓ (d,), log σ_f², log σ_n²) for X (m, d), Y (m, p)."""
    from scipy.linalg import cho_factor, cho_solve, lapack

    m, d = X.shape
    p = Y.shape[1]
    ell = np.exp(theta[:d])
    sf2, sn2 = np.exp(theta[d]), np.exp(theta[d + 1])
    Xs = X / ell
    sq = (Xs ** 2).sum(axis=1)
    r2 = np.maximum(sq[:, None] + sq[None, :] - 2.0 * Xs @ Xs.T, 0.0)
    Kf = sf2 * np.exp(-0.5 * r2)
    Kmat = Kf + (sn2 + 1e-8 * sf2) * np.eye(m)
    try:
        c = cho_factor(Kmat, lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        return 1e25, np.zeros_like(theta)
    alpha = cho_solve(c, Y, check_finite=False)
    logdet = 2.0 * np.log(np.diag(c[0])).sum()
    nll = 0.5 * float((Y * alpha).sum()) + 0.5 * p * logdet + 0.5 * m * p * np.log(2 * np.pi)
    # K⁻¹ from the factor (LAPACK potri: a third of the flops of solving with I)
    Kinv, info = lapack.dpotri(c[0], lower=True)
    if info != 0:
        return 1e25, np.zeros_like(theta)
    Kinv = np.tril(Kinv) + np.tril(Kinv, -1).T
    Q = alpha @ alpha.T - p * Kinv
    M = Q * Kf
    s = M.sum(axis=1)
    # Σ_ab M_ab (x_ai − x_bi)² / ℓ_i² = 2 (Σ_a xs_ai² s_a − xs_iᵀ M xs_i)
    quad = (Xs ** 2 * s[:, None]).sum(axis=0) - (Xs * (M @ Xs)).sum(axis=0)
    grad = np.empty_like(theta)
    grad[:d] = -0.5 * 2.0 * quad  # ∂K/∂log ℓ_i = Kf ∘ (Δ_i/ℓ_i)²
    grad[d] = -0.5 * float(M.sum())  # ∂K/∂log σ_f² = Kf
    grad[d + 1] = -0.5 * sn2 * float(np.trace(Q))  # ∂K/∂log σ_n² = σ_n² I
    return nll, grad


def fit_gp_hyperparameters(X: Array, Y: Array, max_iter: int = 200,
                           init: dict[str, Any] | None = None,
                           isotropic: bool = False, min_noise: float = 1e-4) -> dict[str, Any]:
    """Maximise the marginal likelihood of an exact ARD-GP on (X (m, d), Y (m, p)).

    Start: ℓ_i = the std of input i (1 if constant), σ_f² = mean of Y², σ_n² =
    1 % of it (or ``init``). ``isotropic``: one length-scale for every input
    (the gradient is the sum of the per-input ones). Bounds keep ℓ in [1e-3, 1e3]·std,
    σ_f² in [1e-4, 1e4]·mean(Y²) and σ_n² ≥ ``min_noise``·mean(Y²). The floor matters
    for noise-free (simulated) data: there the evidence drives σ_n² → 0, which is
    right for the exact GP but turns a random-feature model, whose kernel is only
    approximated, into an unregularised interpolator that extrapolates wildly (seen
    on E3's movement: errors of 10³ N m). 1e-4 is a 1 % RMS noise. Returns
    length_scales (d,), signal_var, noise_var, nll, n_iter, success.
    """
    from scipy.optimize import minimize

    X = np.asarray(X, dtype=np.float64)
    Y = np.asarray(Y, dtype=np.float64)
    if Y.ndim == 1:
        Y = Y[:, None]
    std = X.std(axis=0)
    std = np.where(std > 1e-12, std, 1.0)
    v = float((Y ** 2).mean()) or 1.0
    init = init or {}
    theta0 = np.concatenate([np.log(np.asarray(init.get("length_scales", std), float)),
                             [np.log(init.get("signal_var", v)),
                              np.log(init.get("noise_var", 0.01 * v))]])
    d = X.shape[1]
    bounds = ([(float(np.log(1e-3 * s)), float(np.log(1e3 * s))) for s in std]
              + [(np.log(1e-4 * v), np.log(1e4 * v)), (np.log(min_noise * v), np.log(10 * v))])
    theta0 = np.clip(theta0, [b[0] for b in bounds], [b[1] for b in bounds])
    if isotropic:
        def f(t: Array) -> tuple[float, Array]:
            v_, g_ = gp_nll(np.concatenate([np.full(d, t[0]), t[1:]]), X, Y)
            return v_, np.concatenate([[g_[:d].sum()], g_[d:]])

        lo = float(np.log(1e-3 * std.min()))
        hi = float(np.log(1e3 * std.max()))
        res = minimize(f, np.concatenate([[np.log(np.sqrt(d) * std.mean())], theta0[d:]]),
                       jac=True, method="L-BFGS-B", bounds=[(lo, hi), *bounds[d:]],
                       options={"maxiter": int(max_iter)})
        th = np.concatenate([np.full(d, res.x[0]), res.x[1:]])
    else:
        res = minimize(gp_nll, theta0, args=(X, Y), jac=True, method="L-BFGS-B",
                       bounds=bounds, options={"maxiter": int(max_iter)})
        th = res.x
    return {"length_scales": np.exp(th[:d]), "signal_var": float(np.exp(th[d])),
            "noise_var": float(np.exp(th[d + 1])), "nll": float(res.fun),
            "n_iter": int(res.nit), "success": bool(res.success)}
