"""Compiled hot path of :class:`rlwpr.SSGPR` (incremental sparse-spectrum GP regression).

State of one *feature group* g (a set of outputs sharing random features and
one Cholesky factor; one group for shared length-scales, one per output for
per-output ARD):

``Om[g]`` (D, n_in)
    frequencies ω_i (rows), drawn ~ N(0, diag(1/ℓ²)).
``Rp[g]`` (n(n+1)/2,)
    the upper-triangular Cholesky factor R of A = r·I + ΦᵀΦ (AᵀA = RᵀR),
    n = 2D (2D + n_in + 1 with linear features), stored packed by rows: row k
    holds R[k, k:] at offset ``k·n − k(k−1)/2``. Packing halves the memory the
    update streams through.
``W[g]`` (n, m)
    the posterior mean weights A⁻¹Φᵀy of the group's m outputs.
``B[g]`` (n, m)
    Φᵀy (the right-hand side; kept so the exact solve can be redone).

Feature map (Gijsberts & Metta 2013, eq. 5): z(x) = D^-½ [cos(Ωx); sin(Ωx)],
so zᵀz' ≈ k(x, x')/σ_f² for the Gaussian kernel k = σ_f² exp(−½ Σ (x_i−x'_i)²/ℓ_i²);
with the ``linear`` option z(x) = D^-½ [cos(Ωx); sin(Ωx); x; 1] (n = 2D + n_in + 1).

One update with (x, y) and forgetting factor λ (A ← λA + zzᵀ, b ← λb + z yᵀ):

1. R ← chol(λRᵀR + zzᵀ): R is scaled by √λ row by row inside a sweep of
   Givens rotations that zero z against the diagonal (orthogonal, so stable);
2. the gain g = A⁻¹z by two triangular solves (Rᵀu = z, R g = u);
3. W ← W + g (y − Wᵀz)ᵀ, the recursive-least-squares form of W = A⁻¹B
   (exact in exact arithmetic; a rounding error δ in W is mapped to
   A⁻¹(A − zzᵀ)δ, i.e. contracted, so it does not accumulate);
4. if λ < 1, the prior is re-injected so that it does not decay to zero in
   directions the data no longer excite: A ← A + c e_k e_kᵀ with
   c = (1−λ)·r·n and k cycling through 0..n−1 (one coordinate per update: on
   average λ-forgetting of r·I plus this refill keeps the prior at ≈ r·I);
   R gets a second rank-one update and W ← W − c (A⁻¹e_k) W[k, :].

No allocation: every scratch vector lives in ``ws``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_JIT = {"cache": True, "nogil": True, "fastmath": False, "boundscheck": False}
# the Givens sweeps: fused multiply-adds allowed (no reassociation: every element is
# still the same rotation, rounded once instead of twice; ~10 % faster at n = 919)
_JIT_FMA = {**_JIT, "fastmath": {"contract"}}

# ws layout (per call): z | u | g | h  (each n), err (m)


@numba.njit(**_JIT)
def _row(k, n):
    return k * n - (k * (k - 1)) // 2


@numba.njit(**_JIT)
def features(Om, x, z):
    """z ← D^-½ [cos(Ωx); sin(Ωx)] for one group's Om (D, n_in): z (2D,); or, when
    z is longer (2D + n_in + 1,: the model's ``linear`` option), D^-½ [cos(Ωx);
    sin(Ωx); x; 1] — a linear term σ_f²(xᵀx' + 1)/D added to the kernel."""
    D, d = Om.shape
    s = 1.0 / math.sqrt(D)
    for i in range(D):
        a = 0.0
        for j in range(d):
            a += Om[i, j] * x[j]
        z[i] = s * math.cos(a)
        z[D + i] = s * math.sin(a)
    if z.shape[0] > 2 * D:
        for j in range(d):
            z[2 * D + j] = s * x[j]
        z[2 * D + d] = s


@numba.njit(**_JIT_FMA)
def chol_update(Rp, n, v, scale, k0):
    """R ← chol(scale²·RᵀR + vvᵀ) in place (packed upper R); v is destroyed.

    Only rows ≥ k0 change (v[:k0] must be zero; with scale == 1 rows < k0 are
    untouched). Returns False if R became singular (a zero diagonal)."""
    if scale != 1.0:
        for k in range(k0):
            o = _row(k, n)
            for j in range(n - k):
                Rp[o + j] *= scale
    for k in range(k0, n):
        o = _row(k, n)
        if scale != 1.0:
            for j in range(n - k):
                Rp[o + j] *= scale
        vk = v[k]
        if vk == 0.0:
            continue
        rkk = Rp[o]
        r = math.hypot(rkk, vk)
        if r == 0.0:
            return False
        c = rkk / r
        s = vk / r
        Rp[o] = r
        for j in range(k + 1, n):
            a = Rp[o + j - k]
            b = v[j]
            Rp[o + j - k] = c * a + s * b
            v[j] = c * b - s * a
    return True


@numba.njit(**_JIT_FMA)
def chol_update_solve(Rp, n, v, scale, u):
    """chol_update(Rp, n, v, scale, 0) fused with u ← R'⁻ᵀu (the forward solve with
    the *updated* factor): row k of R' is final once rotated, so it is used for the
    forward substitution in the same pass (one sweep through R instead of two)."""
    for k in range(n):
        o = _row(k, n)
        if scale != 1.0:
            for j in range(n - k):
                Rp[o + j] *= scale
        vk = v[k]
        rkk = Rp[o]
        if vk == 0.0:
            uk = u[k] / rkk
            u[k] = uk
            for j in range(k + 1, n):
                u[j] -= Rp[o + j - k] * uk
            continue
        r = math.hypot(rkk, vk)
        if r == 0.0:
            return False
        c = rkk / r
        s = vk / r
        Rp[o] = r
        uk = u[k] / r
        u[k] = uk
        for j in range(k + 1, n):
            a = Rp[o + j - k]
            b = v[j]
            rn = c * a + s * b
            Rp[o + j - k] = rn
            v[j] = c * b - s * a
            u[j] -= rn * uk
    return True


@numba.njit(**_JIT)
def solve_rt(Rp, n, b, u, k0):
    """u ← R⁻ᵀ b (forward substitution, row-oriented axpy); b[:k0] must be 0."""
    for i in range(n):
        u[i] = b[i]
    for i in range(k0):
        u[i] = 0.0
    for k in range(k0, n):
        o = _row(k, n)
        uk = u[k] / Rp[o]
        u[k] = uk
        if uk != 0.0:
            for j in range(k + 1, n):
                u[j] -= Rp[o + j - k] * uk


@numba.njit(cache=True, nogil=True, boundscheck=False, fastmath={"reassoc", "contract"})
def solve_r(Rp, n, u, g):
    """g ← R⁻¹ u (back substitution, row dot products)."""
    for k in range(n - 1, -1, -1):
        o = _row(k, n)
        a = u[k]
        for j in range(k + 1, n):
            a -= Rp[o + j - k] * g[j]
        g[k] = a / Rp[o]


@numba.njit(**_JIT)
def _predict_group(Om, W, x, z, out, o0):
    features(Om, x, z)
    n, m = W.shape
    for i in range(m):
        out[o0 + i] = 0.0
    for k in range(n):
        zk = z[k]
        for i in range(m):
            out[o0 + i] += W[k, i] * zk


@numba.njit(**_JIT)
def predict_one(Om, W, x, ws, out):
    """out (n_out,) ← the posterior mean at x (groups side by side)."""
    G = Om.shape[0]
    m = W.shape[2]
    n = W.shape[1]
    z = ws[:n]
    for g in range(G):
        _predict_group(Om[g], W[g], x, z, out, g * m)


@numba.njit(**_JIT)
def predict_var_one(Om, Rp, W, x, ws, out, var):
    """Mean (out) and f-variance zᵀA⁻¹z per group (var, (G,)) at x."""
    G = Om.shape[0]
    n = W.shape[1]
    m = W.shape[2]
    z = ws[:n]
    u = ws[n:2 * n]
    for g in range(G):
        _predict_group(Om[g], W[g], x, z, out, g * m)
        solve_rt(Rp[g], n, z, u, 0)
        a = 0.0
        for k in range(n):
            a += u[k] * u[k]
        var[g] = a


@numba.njit(**_JIT)
def predict_batch(Om, Rp, W, X, ws, out, var, want_var):
    """Rows of X (N, n_in) → out (N, n_out) and, if want_var, var (N, G)."""
    for t in range(X.shape[0]):
        if want_var:
            predict_var_one(Om, Rp, W, X[t], ws, out[t], var[t])
        else:
            predict_one(Om, W, X[t], ws, out[t])


@numba.njit(**_JIT)
def update(Om, Rp, W, B, ratio, st, lam, x, y, ws, out):
    """Learn (x, y) in every group; out ← the prediction before learning.

    st: [n_updates, next prior coordinate]. Returns 0, or -1 if a factor became
    singular (cannot happen with a positive prior; reported, never hidden)."""
    G = Om.shape[0]
    n = W.shape[1]
    m = W.shape[2]
    z = ws[:n]
    u = ws[n:2 * n]
    gv = ws[2 * n:3 * n]
    h = ws[3 * n:4 * n]
    err = ws[4 * n:4 * n + m]
    sl = math.sqrt(lam)
    kp = int(st[1])
    status = 0
    for g in range(G):
        Wg = W[g]
        Bg = B[g]
        Rg = Rp[g]
        _predict_group(Om[g], Wg, x, z, out, g * m)
        for i in range(m):
            err[i] = y[g * m + i] - out[g * m + i]
        for k in range(n):
            h[k] = z[k]
            u[k] = z[k]
        if not chol_update_solve(Rg, n, h, sl, u):
            status = -1
        solve_r(Rg, n, u, gv)
        for k in range(n):
            gk = gv[k]
            zk = z[k]
            for i in range(m):
                Wg[k, i] += gk * err[i]
                Bg[k, i] = lam * Bg[k, i] + zk * y[g * m + i]
        if lam < 1.0:
            c = (1.0 - lam) * ratio[g] * n
            for k in range(n):
                h[k] = 0.0
            h[kp] = math.sqrt(c)
            if not chol_update(Rg, n, h, 1.0, kp):
                status = -1
            for k in range(n):
                h[k] = 0.0
            h[kp] = 1.0
            solve_rt(Rg, n, h, u, kp)
            solve_r(Rg, n, u, gv)
            for i in range(m):
                wk = c * Wg[kp, i]
                for k in range(n):
                    Wg[k, i] -= gv[k] * wk
    st[0] += 1.0
    if lam < 1.0:
        st[1] = float((kp + 1) % n)
    return status


@numba.njit(**_JIT)
def update_batch(Om, Rp, W, B, ratio, st, lam, X, Y, ws, out):
    """update() for every row in order; out (N, n_out) the predictions before learning."""
    s = 0
    for t in range(X.shape[0]):
        r = update(Om, Rp, W, B, ratio, st, lam, X[t], Y[t], ws, out[t])
        if r < 0:
            s = r
    return s


@numba.njit(**_JIT)
def exact_weights(Rp, B, W, ws):
    """W ← A⁻¹B by triangular solves (the batch answer for the current factor)."""
    G, n, m = W.shape
    u = ws[n:2 * n]
    gv = ws[2 * n:3 * n]
    b = ws[3 * n:4 * n]
    for g in range(G):
        for i in range(m):
            for k in range(n):
                b[k] = B[g, k, i]
            solve_rt(Rp[g], n, b, u, 0)
            solve_r(Rp[g], n, u, gv)
            for k in range(n):
                W[g, k, i] = gv[k]


def packed_from_dense(R: np.ndarray) -> np.ndarray:
    """Packed rows of an upper-triangular (n, n) matrix (for tests and loading)."""
    n = R.shape[0]
    return np.concatenate([R[k, k:] for k in range(n)]) if n else np.zeros(0)


def dense_from_packed(Rp: np.ndarray, n: int) -> np.ndarray:
    """The (n, n) upper-triangular matrix of packed rows."""
    R = np.zeros((n, n))
    for k in range(n):
        o = k * n - (k * (k - 1)) // 2
        R[k, k:] = Rp[o:o + n - k]
    return R
