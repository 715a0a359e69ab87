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
def _rotate_row(Rp, o, r, n, v):
    """Rotate row r of R (at Rp[o:]) with v so that v[r] becomes 0 (one step of
    chol_update); False if the diagonal became 0."""
    L = n - r
    row = Rp[o:o + L]  # slices (index 0 = the diagonal): the loop vectorises
    vv = v[r:n]
    vk = vv[0]
    if vk == 0.0:
        return True
    rkk = row[0]
    rr = math.hypot(rkk, vk)
    if rr == 0.0:
        return False
    c = rkk / rr
    s = vk / rr
    row[0] = rr
    for j in range(1, L):
        a = row[j]
        b = vv[j]
        row[j] = c * a + s * b
        vv[j] = c * b - s * a
    return True


@numba.njit(**_JIT_FMA)
def chol_update(Rp, n, v, scale, k0):
    """R ← chol(scale²·RᵀR + vvᵀ) in place (packed upper R); v is destroyed.

    Only rows ≥ k0 change (v[:k0] must be zero; with scale == 1 rows < k0 are
    untouched). Returns False if R became singular (a zero diagonal)."""
    if scale != 1.0:
        for k in range(k0):
            o = _row(k, n)
            row = Rp[o:o + n - k]
            for j in range(n - k):
                row[j] *= scale
    for k in range(k0, n):
        o = _row(k, n)
        if scale != 1.0:
            row = Rp[o:o + n - k]
            for j in range(n - k):
                row[j] *= scale
        if not _rotate_row(Rp, o, k, n, v):
            return False
    return True


@numba.njit(**_JIT_FMA)
def chol_update_solve(Rp, n, v, scale, u):
    """chol_update(Rp, n, v, scale, 0) fused with u ← R'⁻ᵀu (the forward solve with
    the *updated* factor): row k of R' is final once rotated, so it is used for the
    forward substitution in the same pass (one sweep through R instead of two)."""
    # rows and vector tails as slices (index 0 = the diagonal): the loops vectorise
    for k in range(n):
        o = _row(k, n)
        L = n - k
        row = Rp[o:o + L]
        vv = v[k:n]
        uu = u[k:n]
        if scale != 1.0:
            for j in range(L):
                row[j] *= scale
        vk = vv[0]
        rkk = row[0]
        if vk == 0.0:
            uk = uu[0] / rkk
            uu[0] = uk
            for j in range(1, L):
                uu[j] -= row[j] * uk
            continue
        r = math.hypot(rkk, vk)
        if r == 0.0:
            return False
        c = rkk / r
        s = vk / r
        row[0] = r
        uk = uu[0] / r
        uu[0] = uk
        for j in range(1, L):
            a = row[j]
            b = vv[j]
            rn = c * a + s * b
            row[j] = rn
            vv[j] = c * b - s * a
            uu[j] -= rn * uk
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
        L = n - k
        row = Rp[o:o + L]
        uu = u[k:n]
        uk = uu[0] / row[0]
        uu[0] = uk
        if uk != 0.0:
            for j in range(1, L):
                uu[j] -= row[j] * uk


@numba.njit(cache=True, nogil=True, boundscheck=False, fastmath={"reassoc", "contract"})
def solve_r(Rp, n, u, g):
    """g ← R⁻¹ u (back substitution, row dot products)."""
    for k in range(n - 1, -1, -1):
        o = _row(k, n)
        L = n - k
        row = Rp[o:o + L]
        gg = g[k:n]
        a = u[k]
        for j in range(1, L):
            a -= row[j] * gg[j]
        g[k] = a / row[0]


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


# ------------------------------------------------------------------ blocks of samples
# k samples learned as one block touch the factor R (the update's memory traffic) twice
# instead of 2k times: one pass applies every sample's rotation to a row of R while the
# row is in cache (the same operations, in the same order per element, as k calls of
# ``update``), one back-substitution pass gives W = A⁻¹B for every output at once.

@numba.njit(**_JIT_FMA)
def _givens(a, b):
    """(c, s, r) of the rotation taking (a, b) to (r, 0); the identity (1, 0, a) when b
    is 0 (then applying it changes nothing: c·x + 0·y = x exactly). r = 0: singular."""
    if b == 0.0:
        return 1.0, 0.0, a
    r = math.hypot(a, b)
    if r == 0.0:
        return 1.0, 0.0, 0.0
    return a / r, b / r, r


@numba.njit(**_JIT_FMA)
def chol_update_block(Rp, n, V, sc, Q, U, Yq):
    """R ← the factor after Q rank-one updates in order, R ← chol(sc_q²·RᵀR + v_q v_qᵀ)
    for q < Q, in one pass over R. V (≥ Q, n): the vectors (rows; destroyed).

    Row r of R is final once every vector has been rotated into it, and a vector
    reaching row r has met every earlier row in the state the sequential updates give
    it: per element, the same operations in the same order as Q calls of
    chol_update (a zero v_q[r] skips the rotation there as well), so the same factor
    up to the rounding of fused multiply-adds. Two vectors per pass over a row (the
    row is loaded once for both).

    U (m, n), Yq (≥ Q, m): the right-hand sides U = R⁻ᵀB, rotated along (QR form of
    recursive least squares: [R | Uᵀ] and [v_qᵀ | y_qᵀ] get the same rotations, so
    that RᵀU'ᵀ = sc²·B + v yᵀ stays R⁻ᵀ of the updated B). Returns False if a
    diagonal became 0."""
    ok = True
    m = U.shape[0]
    for r in range(n):
        o = _row(r, n)
        L = n - r
        row = Rp[o:o + L]
        q = 0
        while q < Q:
            s1 = sc[q]
            v1 = V[q, r:n]
            d = row[0] * s1
            c1, t1, d = _givens(d, v1[0])
            ok &= d != 0.0
            y1 = Yq[q]
            for i in range(m):
                x = U[i, r] * s1
                U[i, r] = c1 * x + t1 * y1[i]
                y1[i] = c1 * y1[i] - t1 * x
            if q + 1 < Q:
                s2 = sc[q + 1]
                v2 = V[q + 1, r:n]
                d = d * s2
                c2, t2, d = _givens(d, v2[0])
                ok &= d != 0.0
                y2 = Yq[q + 1]
                for i in range(m):
                    x = U[i, r] * s2
                    U[i, r] = c2 * x + t2 * y2[i]
                    y2[i] = c2 * y2[i] - t2 * x
                row[0] = d
                v1[0] = 0.0
                v2[0] = 0.0
                for j in range(1, L):
                    x = row[j] * s1
                    b = v1[j]
                    x1 = c1 * x + t1 * b
                    v1[j] = c1 * b - t1 * x
                    x1 = x1 * s2
                    b = v2[j]
                    row[j] = c2 * x1 + t2 * b
                    v2[j] = c2 * b - t2 * x1
                q += 2
            else:
                row[0] = d
                v1[0] = 0.0
                for j in range(1, L):
                    x = row[j] * s1
                    b = v1[j]
                    row[j] = c1 * x + t1 * b
                    v1[j] = c1 * b - t1 * x
                q += 1
    return ok


@numba.njit(**_JIT)
def solve_rt_multi(Rp, n, U):
    """U (m, n) ← rows of R⁻ᵀ Uᵀ: m forward substitutions in one pass over R."""
    m = U.shape[0]
    for k in range(n):
        o = _row(k, n)
        row = Rp[o:o + n - k]
        d = row[0]
        for i in range(m):
            uu = U[i, k:]
            uk = uu[0] / d
            uu[0] = uk
            if uk != 0.0:
                for j in range(1, n - k):
                    uu[j] -= row[j] * uk


@numba.njit(cache=True, nogil=True, boundscheck=False, fastmath={"reassoc", "contract"})
def solve_r_multi(Rp, n, U):
    """U (m, n) ← rows of R⁻¹ Uᵀ: m back substitutions in one pass over R."""
    m = U.shape[0]
    for k in range(n - 1, -1, -1):
        o = _row(k, n)
        row = Rp[o:o + n - k]
        d = row[0]
        for i in range(m):
            uu = U[i, k:]
            a = uu[0]
            for j in range(1, n - k):
                a -= row[j] * uu[j]
            U[i, k] = a / d


@numba.njit(**_JIT)
def update_block(Om, Rp, W, B, ratio, st, lam, X, Y, bws, out, U, have_u):
    """Learn the rows of (X, Y) (k samples) as one block in every group; out (k, n_out)
    ← the predictions of the model before the block.

    The factor and B are those of k calls of ``update`` (the same operations, up to
    the rounding of fused multiply-adds); the weights are then solved, W = R⁻¹U with
    U = R⁻ᵀB carried through the block's rotations (U (G, m, n): given when have_u,
    else computed from B first), where the recursion reaches the same W up to
    rounding. bws: ≥ (2k + m)·n + 2k + 2k·m floats. Returns 0, or -1 if a factor
    became singular."""
    G = Om.shape[0]
    n = W.shape[1]
    m = W.shape[2]
    k = X.shape[0]
    refill = lam < 1.0
    Q = 2 * k if refill else k  # refill: sample s's data vector, then its prior refill
    V = bws[:Q * n].reshape((Q, n))
    sc = bws[Q * n:Q * n + Q]
    Yq = bws[Q * n + Q:Q * n + Q + Q * m].reshape((Q, m))
    o = Q * n + Q + Q * m
    Wt = bws[o:o + m * n].reshape((m, n))  # W by output, for the back substitution
    sl = math.sqrt(lam)
    kp0 = int(st[1])
    status = 0
    for g in range(G):
        Wg = W[g]
        Bg = B[g]
        Ug = U[g]
        if not have_u:
            for i in range(m):
                for kk in range(n):
                    Ug[i, kk] = Bg[kk, i]
            solve_rt_multi(Rp[g], n, Ug)
        for s in range(k):
            q = 2 * s if refill else s
            sc[q] = sl
            z = V[q]
            _predict_group(Om[g], Wg, X[s], z, out[s], g * m)
            for i in range(m):
                Yq[q, i] = Y[s, g * m + i]
            for kk in range(n):
                zk = z[kk]
                for i in range(m):
                    Bg[kk, i] = lam * Bg[kk, i] + zk * Y[s, g * m + i]
            if refill:
                sc[q + 1] = 1.0
                f = V[q + 1]
                for kk in range(n):
                    f[kk] = 0.0
                f[(kp0 + s) % n] = math.sqrt((1.0 - lam) * ratio[g] * n)
                for i in range(m):
                    Yq[q + 1, i] = 0.0
        if not chol_update_block(Rp[g], n, V, sc, Q, Ug, Yq):
            status = -1
        for i in range(m):
            for kk in range(n):
                Wt[i, kk] = Ug[i, kk]
        solve_r_multi(Rp[g], n, Wt)
        for kk in range(n):
            for i in range(m):
                Wg[kk, i] = Wt[i, kk]
    st[0] += k
    if refill:
        st[1] = float((kp0 + k) % n)
    return status
