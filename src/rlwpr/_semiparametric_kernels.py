"""Compiled hot path of :class:`rlwpr.SemiparametricDynamics` (the parametric part).

The measurement of one sample is linear in the parameters θ (p,)::

    τ = A(q, q̇, q̈) θ,   A = [Y(q, q̇, q̈) | F(q̇, q̈)]   (n, p)

with Y Pinocchio's joint-torque regressor (10 inertial parameters per body) and F the
block-diagonal joint basis (per joint: viscous q̇ⱼ, Coulomb σ(q̇ⱼ), its even part |σ(q̇ⱼ)|,
an offset 1, the armature q̈ⱼ; the options chosen). θ is the minimiser of the
forgetting-weighted, prior-regularised least-squares cost

    J(θ) = Σₛ λᵗ⁻ˢ Σⱼ wⱼ (τₛⱼ − Aₛⱼ θ)² + (θ − θ₀)ᵀ Λ₀ (θ − θ₀)

held in information form: R = Σ λᵗ⁻ˢ AᵀWA + Λ₀ (p, p) and b = Σ λᵗ⁻ˢ AᵀWτ + Λ₀θ₀, updated
by

    R ← λR + AᵀWA + (1 − λ)Λ₀,   b ← λb + AᵀWτ + (1 − λ)Λ₀θ₀,   θ = R⁻¹b.

The (1 − λ) terms are what keep the prior at full strength under forgetting (Kulhavý's
regularised forgetting): R ≥ Λ₀ for ever, so the covariance R⁻¹ is bounded by Λ₀⁻¹ in
directions the data stop exciting, and R ≤ Λ₀ + max‖AᵀWA‖/(1 − λ) — no wind-up either
way. θ is solved from a fresh Cholesky factor of R every update (p³/6 flops: p ≈ 100 on a
7-joint arm), so no rounding error accumulates in θ.

Every kernel writes into arrays the caller preallocated; nothing allocates per sample
except the 4×4 eigendecompositions of :func:`project_consistent`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_JIT = {"cache": True, "nogil": True, "fastmath": False, "boundscheck": False}
# the dense linear algebra (sums of products): reassociation lets the dot products
# vectorise (about 3x at p = 100); no flag that assumes finite values, so NaN still shows
_JIT_LA = {**_JIT, "fastmath": {"reassoc", "contract"}}

#: Joint-basis ids (the order of the columns of one joint's block in F).
BASIS_IDS = {"viscous": 0, "coulomb": 1, "coulomb_even": 2, "offset": 3, "armature": 4}
#: Smooth-sign shapes of the Coulomb columns.
SIGN_IDS = {"tanh": 0, "ramp": 1}


@numba.njit(**_JIT)
def _smooth_sign(v, vs, shape):
    if vs <= 0.0:
        return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    if shape == 0:
        return math.tanh(v / vs)
    s = v / vs
    return 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)


@numba.njit(**_JIT)
def joint_basis(qd, qdd, kinds, vs, shape, A, col0):
    """Write the block-diagonal joint basis F into columns ``col0:`` of A (n, p).

    Joint j's block is columns ``col0 + j·k : col0 + (j+1)·k`` (k = len(kinds)), row j;
    every other entry of those columns is zero. ``kinds``: basis ids (BASIS_IDS);
    ``vs``: Coulomb smoothing velocity [rad/s]; ``shape``: SIGN_IDS."""
    n = qd.shape[0]
    k = kinds.shape[0]
    for i in range(n):
        for c in range(col0, col0 + n * k):
            A[i, c] = 0.0
    for j in range(n):
        s = _smooth_sign(qd[j], vs, shape)
        for c in range(k):
            kind = kinds[c]
            if kind == 0:
                v = qd[j]
            elif kind == 1:
                v = s
            elif kind == 2:
                v = abs(s)
            elif kind == 3:
                v = 1.0
            else:
                v = qdd[j]
            A[j, col0 + j * k + c] = v


@numba.njit(**_JIT)
def _smooth_sign_slope(v, vs, shape):
    """dσ/dv of :func:`_smooth_sign` [1/(rad/s)]: (1 − tanh²)/v_s, or 1/v_s inside the ramp
    (|v| < v_s; 0 outside and at its corners: the one-sided slope toward the outside);
    0 for the hard sign (v_s ≤ 0) except at 0, where it is undefined and taken as 0."""
    if vs <= 0.0:
        return 0.0
    if shape == 0:
        t = math.tanh(v / vs)
        return (1.0 - t * t) / vs
    return 1.0 / vs if abs(v) < vs else 0.0


@numba.njit(**_JIT)
def joint_basis_jacobian(qd, kinds, vs, shape, theta, col0, J):
    """Add ∂(F·φ)/∂q̇ and ∂(F·φ)/∂q̈ to J (n, 3n) (columns n + j and 2n + j of row j).

    Per joint j with block parameters φⱼ,c = θ[col0 + j·k + c]: viscous φ, Coulomb
    φ·σ'(q̇ⱼ), its even part φ·sign(σ)·σ'(q̇ⱼ), offset 0 (no dependence), armature φ (on q̈ⱼ)."""
    n = qd.shape[0]
    k = kinds.shape[0]
    for j in range(n):
        s = _smooth_sign(qd[j], vs, shape)
        ds = _smooth_sign_slope(qd[j], vs, shape)
        for c in range(k):
            phi = theta[col0 + j * k + c]
            kind = kinds[c]
            if kind == 0:
                J[j, n + j] += phi
            elif kind == 1:
                J[j, n + j] += phi * ds
            elif kind == 2:
                if s > 0.0:
                    J[j, n + j] += phi * ds
                elif s < 0.0:
                    J[j, n + j] -= phi * ds
            elif kind == 4:
                J[j, 2 * n + j] += phi


@numba.njit(**_JIT)
def add_rnea_derivatives(J, sign, dq, dv, M):
    """J (n, 3n) += sign·[∂τ/∂q | ∂τ/∂q̇ | M] from Pinocchio's RNEA derivatives, M read
    from its upper triangle (the part Pinocchio fills) and mirrored."""
    n = dq.shape[0]
    for i in range(n):
        for j in range(n):
            J[i, j] += sign * dq[i, j]
            J[i, n + j] += sign * dv[i, j]
            J[i, 2 * n + j] += sign * (M[i, j] if j >= i else M[j, i])


@numba.njit(**_JIT_LA)
def apply(A, theta, out):
    """out = A θ (n,)."""
    n, p = A.shape
    for i in range(n):
        s = 0.0
        for c in range(p):
            s += A[i, c] * theta[c]
        out[i] = s


@numba.njit(**_JIT_LA)
def _cholesky(R, Lc):
    """Lower Cholesky factor of R into Lc; False if R is not positive definite."""
    p = R.shape[0]
    for j in range(p):
        s = R[j, j]
        for k in range(j):
            s -= Lc[j, k] * Lc[j, k]
        if not s > 0.0 or not math.isfinite(s):
            return False
        d = math.sqrt(s)
        Lc[j, j] = d
        for i in range(j + 1, p):
            t = R[i, j]
            for k in range(j):
                t -= Lc[i, k] * Lc[j, k]
            Lc[i, j] = t / d
        for i in range(j):
            Lc[i, j] = 0.0
    return True


@numba.njit(**_JIT_LA)
def _solve_chol(Lc, b, x):
    """x = (Lc Lcᵀ)⁻¹ b (x may not alias b)."""
    p = Lc.shape[0]
    for i in range(p):
        s = b[i]
        for k in range(i):
            s -= Lc[i, k] * x[k]
        x[i] = s / Lc[i, i]
    for i in range(p - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, p):
            s -= Lc[k, i] * x[k]
        x[i] = s / Lc[i, i]


@numba.njit(**_JIT_LA)
def rls_step(R, b, A, y, w, lam, lam0, theta0, R_new, b_new, Lc, theta):
    """One regularised-forgetting update into ``R_new``, ``b_new``, ``Lc``, ``theta``.

    R, b are only read: the caller swaps the buffers when this returns True (a failed
    factorisation, impossible in exact arithmetic since R ≥ Λ₀ > 0, leaves the model as it
    was). ``w`` (n,): per-joint weights; ``lam0`` (p,): the diagonal prior precision Λ₀.
    Only the lower triangle of R_new is formed and factorised; the upper one is mirrored."""
    n, p = A.shape
    c = 1.0 - lam
    for i in range(p):
        for j in range(i + 1):
            R_new[i, j] = lam * R[i, j]
        R_new[i, i] += c * lam0[i]
        b_new[i] = lam * b[i] + c * lam0[i] * theta0[i]
    for r in range(n):
        wr = w[r]
        yr = wr * y[r]
        for i in range(p):
            a = A[r, i]
            if a == 0.0:
                continue
            b_new[i] += a * yr
            aw = a * wr
            for j in range(i + 1):
                R_new[i, j] += aw * A[r, j]
    for i in range(p):
        for j in range(i):
            R_new[j, i] = R_new[i, j]
    if not _cholesky(R_new, Lc):
        return False
    _solve_chol(Lc, b_new, theta)
    return True


@numba.njit(**_JIT_LA)
def predictive_var(Lc, A, z, out):
    """out[j] = A[j] R⁻¹ A[j]ᵀ (the parameters' contribution to the variance of τ̂ⱼ, in units
    of the noise variance 1/wⱼ); z (p,) scratch."""
    n, p = A.shape
    for r in range(n):
        for i in range(p):
            s = A[r, i]
            for k in range(i):
                s -= Lc[i, k] * z[k]
            z[i] = s / Lc[i, i]
        s = 0.0
        for i in range(p):
            s += z[i] * z[i]
        out[r] = s


@numba.njit(**_JIT)
def _pseudo_inertia(th, o, J):
    """The 4×4 pseudo-inertia J = [[½tr(I)·1 − I, h], [hᵀ, m]] of the body whose 10 dynamic
    parameters (m, h_x, h_y, h_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz; I about the joint
    frame's origin, h = m·c) start at th[o]."""
    m = th[o]
    ixx, ixy, iyy, ixz, iyz, izz = th[o + 4], th[o + 5], th[o + 6], th[o + 7], th[o + 8], \
        th[o + 9]
    t = 0.5 * (ixx + iyy + izz)
    J[0, 0] = t - ixx
    J[1, 1] = t - iyy
    J[2, 2] = t - izz
    J[0, 1] = J[1, 0] = -ixy
    J[0, 2] = J[2, 0] = -ixz
    J[1, 2] = J[2, 1] = -iyz
    for i in range(3):
        J[i, 3] = J[3, i] = th[o + 1 + i]
    J[3, 3] = m


@numba.njit(cache=True, nogil=True)
def consistency(theta, n_bodies, out):
    """Per body: out[i] = (mass, smallest eigenvalue of the inertia about the centre of mass,
    smallest eigenvalue of the pseudo-inertia). The body is physically consistent when all
    three are positive (the last also gives the triangle inequalities of the principal
    moments)."""
    J = np.empty((4, 4))
    Ic = np.empty((3, 3))
    for b in range(n_bodies):
        o = 10 * b
        m = theta[o]
        _pseudo_inertia(theta, o, J)
        ev = np.linalg.eigvalsh(J)
        out[b, 0] = m
        out[b, 2] = ev[0]
        if m > 0.0:
            c0, c1, c2 = theta[o + 1] / m, theta[o + 2] / m, theta[o + 3] / m
            cc = c0 * c0 + c1 * c1 + c2 * c2
            c = (c0, c1, c2)
            Io = ((theta[o + 4], theta[o + 5], theta[o + 7]),
                  (theta[o + 5], theta[o + 6], theta[o + 8]),
                  (theta[o + 7], theta[o + 8], theta[o + 9]))
            for i in range(3):
                for j in range(3):
                    Ic[i, j] = Io[i][j] - m * ((cc if i == j else 0.0) - c[i] * c[j])
            out[b, 1] = np.linalg.eigvalsh(Ic)[0]
        else:
            out[b, 1] = -np.inf


@numba.njit(cache=True, nogil=True)
def project_consistent(theta, n_bodies, eps, out):
    """out = θ with every body's pseudo-inertia J projected (Frobenius norm) onto
    {J ⪰ eps_b·1}: eigenvalues below eps_b = eps·max(|eig(J)|, 1e-12) raised to it (so
    mass > 0 and the inertia about the centre of mass positive definite); joint-basis
    parameters unchanged. A body that is already consistent is copied exactly."""
    out[:] = theta
    J = np.empty((4, 4))
    for b in range(n_bodies):
        o = 10 * b
        _pseudo_inertia(theta, o, J)
        ev, V = np.linalg.eigh(J)
        floor = eps * max(abs(ev[0]), abs(ev[3]), 1e-12)
        if ev[0] >= floor:
            continue
        for i in range(4):
            if ev[i] < floor:
                ev[i] = floor
        Jp = (V * ev) @ V.T
        tr = Jp[0, 0] + Jp[1, 1] + Jp[2, 2]  # I = tr(Σ)·1 − Σ
        out[o] = Jp[3, 3]
        out[o + 1], out[o + 2], out[o + 3] = Jp[0, 3], Jp[1, 3], Jp[2, 3]
        out[o + 4] = tr - Jp[0, 0]
        out[o + 5] = -Jp[0, 1]
        out[o + 6] = tr - Jp[1, 1]
        out[o + 7] = -Jp[0, 2]
        out[o + 8] = -Jp[1, 2]
        out[o + 9] = tr - Jp[2, 2]


@numba.njit(**_JIT)
def box_query_one(x, lo, hi, fade, xc):
    """One query point of the residual learner (``residual_outside``): xc (k,) is x
    clipped into the box [lo, hi] (k,); returns the gate, 1, or with ``fade``
    exp(−½‖d‖²), dⱼ = (xⱼ − xcⱼ)/(¼(hiⱼ − loⱼ)) (a zero width taken as 1e-12)."""
    s = 0.0
    for j in range(x.shape[0]):
        v = x[j]
        c = lo[j] if v < lo[j] else (hi[j] if v > hi[j] else v)
        xc[j] = c
        if fade and c != v:
            w = 0.25 * (hi[j] - lo[j])
            d = (v - c) / (w if w > 1e-12 else 1e-12)
            s += d * d
    return math.exp(-0.5 * s)


@numba.njit(**_JIT)
def box_query(X, lo, hi, fade, Xc, gate):
    """:func:`box_query_one` for every row of X (N, k): Xc (N, k), gate (N,)."""
    for i in range(X.shape[0]):
        gate[i] = box_query_one(X[i], lo, hi, fade, Xc[i])


@numba.njit(**_JIT)
def all_finite(x):
    """True if every entry of the vector x is finite (no NaN, no ±inf)."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True
