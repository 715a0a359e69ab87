"""The recurrent extension of RLWPR (rlwpr.md §1-3, docs/rlwpr-e1.md)."""

from __future__ import annotations

from .._layout import (
    F_GATE,
    F_LAST,
    F_REGI,
    F_SSE_FF,
    F_SSE_REC,
    F_SW,
    F_TR,
    P_ALPHA_REG,
    P_LAMBDA_REC,
    P_PREC_MAX,
    P_REC_GAIN_MAX,
    P_REC_GATE,
    P_REC_MODE,
    P_REC_NONNEG,
    P_REG_SCHEDULE,
    P_W_OWN,
    S_N_HIST,
    S_STEP,
)
from ._config import _HOT, _JIT, _STEP, OK, as_layout, jit
from .linalg import _bound_diagonal, _rank_one_virtual, _symmetrise
from .local_models import lm_rec_regressors


# The recurrent term of RF k (rlwpr.md §1-3 as changed by docs/rlwpr-e1.md):
#
#     ŷ_k = f_k(x) + g_k·β_recᵀ ρ̃_k,   ρ̃_k = ρ_k − μ_ρ,k − Γ_k s_k(x),
#
# f_k the LWPR local model (learns the target y itself), ρ_k the raw previous
# outputs, μ_ρ their weighted mean and Γ_k s_k(x) their regression on the RF's
# own PLS projections s_k (the same projections f_k uses). ρ̃ is the part of the
# history that the local input cannot explain, so the joint least-squares fit of
# y on [s, ρ] splits (Frisch-Waugh-Lovell) into f_k (on y) and β_rec (RLS of the
# residual y − f_k on ρ̃): the recurrent term cannot cancel the local model. The
# gate g_k is 1 only while the recurrent term lowers the RF's (forgetting-
# discounted) error below that of f_k alone; otherwise the RF is plain LWPR.
@jit(**_HOT)
def _rec_input(row, S, L, prm, j, step, teacher, buf, bo):
    """The recurrent input rho (raw outputs) of one RF at this step, into buf[bo:bo + m]
    (rlwpr.md §1): the one resolver of learning (buf = the RF's own rho, which it then
    advances), prediction and the Jacobian (a scratch buffer: nothing is stored).

    local: the RF's own last m outputs; an RF not evaluated at the previous
    step takes the network's previous outputs instead. global: always the
    network's outputs. teacher forcing: the previous targets. Entries of the
    history not yet seen since reset are 0.
    """
    m = L.m
    if teacher or prm[P_REC_MODE] != 0.0 or row[F_LAST] != step - 1.0:
        off = L.s_targets if teacher else L.s_hist
        nh = int(S[j, S_N_HIST])
        for i in range(m):
            buf[bo + i] = S[j, off + i] if i < nh else 0.0
    else:  # the RF's own history (a copy onto itself when buf is the RF's rho)
        for i in range(m):
            buf[bo + i] = row[L.rho + i]


@jit(**_HOT)
def _rec_resid(row, L, m, R, s, so, rho, ro, out, oo):
    """ρ̃ = ρ − μ_ρ − Γ s (the history's part not explained by the local input), into out[oo:].

    R: number of regressors, s[so:so + R] (the PLS projections or the RLS x̃).
    """
    omr, og = L.mu_rho, L.gamma_rho
    for i in range(m):
        v = rho[ro + i] - row[omr + i]
        for r in range(R):
            v -= row[og + r * m + i] * s[so + r]
        out[oo + i] = v


@jit(**_HOT)
def _rec_term(row, L, m, R, s, so, rho, ro):
    """g·β_recᵀρ̃ of one RF (0 while the gate is closed); the R regressors are
    s[so:so + R] (an offset, not a view: a view per RF costs reference counting)."""
    if row[F_GATE] == 0.0:
        return 0.0
    ob, omr, og = L.b_rec, L.mu_rho, L.gamma_rho
    acc = 0.0
    for i in range(m):
        v = rho[ro + i] - row[omr + i]
        for r in range(R):
            v -= row[og + r * m + i] * s[so + r]
        acc += row[ob + i] * v
    return acc


@jit(**_HOT)
def _rec_learn(row, L, prm, w, e_ff, m, R, so, ws):
    """Recurrent part of one RF update (before the local model learns y).

    e_ff = y − f_old(x): the feed-forward part's error with its old parameters; the
    R regressors of the residualisation are ws[so:so + R].
    Residualises ρ with the old μ_ρ, Γ (ρ̃ into the scratch), learns β_rec by
    the paper's RLS with forgetting and regularisation on (ρ̃, e_ff), and updates
    the gate's error sums.
    """
    ot = L.w_rho
    _rec_resid(row, L, m, R, ws, so, row, L.rho, ws, ot + m)
    ob = L.b_rec
    pred = 0.0
    for i in range(m):
        pred += row[ob + i] * ws[ot + m + i]
    e_rec = e_ff - pred
    lam = prm[P_LAMBDA_REC]
    row[F_SSE_FF] = lam * row[F_SSE_FF] + w * e_ff * e_ff
    row[F_SSE_REC] = lam * row[F_SSE_REC] + w * e_rec * e_rec
    _rec_rls(row, L, prm, w, e_rec, m, ws, ws, ot + m)
    gm = prm[P_REC_GATE]
    row[F_GATE] = 1.0 if (gm < 0.0 or row[F_SSE_REC] < (1.0 - gm) * row[F_SSE_FF]) else 0.0


@jit(**_STEP)
def _rec_prefit(row, g, lay, prm, x, y, w, n, m, ws):
    """Before the local model's update: its prediction f_old(x) with the old
    parameters, then the recurrent part's learning step (_rec_learn). Returns
    the number of regressors the residualisation uses (RLS: the n + 1 of x̃)."""
    L = as_layout(lay)
    f, R, so = lm_rec_regressors(row, g, L, x, n, ws)
    _rec_learn(row, L, prm, w, y - f, m, R, so, ws)
    return R


@jit(**_HOT)
def _rec_rls(row, lay, prm, w, e_cv, m, ws, phi, po):
    """RLS with forgetting on the recurrent weights, regressor phi[po:po+m], then
    the regulariser (rlwpr.md §2-3)."""
    L = as_layout(lay)
    ot = L.w_rho
    ob, op = L.b_rec, L.P_rec
    lam = prm[P_LAMBDA_REC]
    pr = ws[ot:ot + m]
    rr = 0.0
    for a in range(m):
        rr += phi[po + a] * phi[po + a]
    if row[F_SW] == 0.0 and rr > 0.0:
        # scale-free start (rlwpr.md §2): P_rec = p0·I was set at creation; at the RF's
        # first recurrent update it becomes p0·I / (‖ρ̃‖²/m), p0 relative to the power of
        # the RF's first recurrent input, so that β_rec learns at the same pace whatever
        # the output's normalisation (with P_rec = p0·I in absolute terms, norm_out 10×
        # too large made the prior 100× stronger and β_rec learned 100× slower)
        sc = m / rr
        for a in range(m * m):
            row[op + a] *= sc
    rpr = 0.0
    for a in range(m):
        acc = 0.0
        for b in range(m):
            acc += row[op + a * m + b] * phi[po + b]
        pr[a] = acc
        rpr += acc * phi[po + a]
    den = lam / w + rpr
    for a in range(m):
        k = pr[a] / den
        row[ob + a] += k * e_cv
    il = 1.0 / lam
    for a in range(m):
        ka = pr[a] / den
        for b in range(m):
            row[op + a * m + b] = (row[op + a * m + b] - ka * pr[b]) * il
    # regulariser: virtual data gamma_i = sqrt(alpha) * Delta * e_i (eqs. 13-16)
    alpha = prm[P_ALPHA_REG]
    row[F_TR] = lam * row[F_TR] + w * rr
    row[F_SW] = lam * row[F_SW] + w
    if alpha > 0.0 and row[F_SW] > 0.0:
        d2 = row[F_TR] / (m * row[F_SW])
        g2 = alpha * d2
        if prm[P_REG_SCHEDULE] == 0.0:
            for i in range(m):
                _rank_one_virtual(row, op, m, i, lam * w * g2, pr)
        else:
            i = int(row[F_REGI]) % m
            _rank_one_virtual(row, op, m, i, lam * w * g2 * m, pr)
            row[F_REGI] = (i + 1) % m
    _symmetrise(row, op, m)
    # numerical guard (not the regulariser): keep the largest diagonal element bounded
    _bound_diagonal(row, op, m, prm[P_PREC_MAX])
    if prm[P_REC_NONNEG] != 0.0:  # optional: no sign-alternating (oscillating) recurrence
        for a in range(m):
            if row[ob + a] < 0.0:
                row[ob + a] = 0.0
    # stability guard: sum |beta_rec| < gain_max keeps the local recurrence stable
    gmax = prm[P_REC_GAIN_MAX]
    if gmax > 0.0:
        sa = 0.0
        for a in range(m):
            sa += abs(row[ob + a])
        if sa > gmax:
            f = gmax / sa
            for a in range(m):
                row[ob + a] *= f


@jit(**_HOT)
def _rec_advance(row, L, prm, m, y_local, step, w):
    """Shift the RF's own (raw) output into its recurrent state.

    An RF whose activation w is below w_own_history keeps the output, but is
    marked as not evaluated, so that next step it takes the network's output
    as its history (its own output far from its centre is an extrapolation).
    """
    orho = L.rho
    for i in range(m - 1, 0, -1):
        row[orho + i] = row[orho + i - 1]
    row[orho] = y_local
    row[F_LAST] = step if w >= prm[P_W_OWN] else -10.0


@jit(**_JIT)
def _hist_push(S, lay, j, yhat, target):
    """Push the network output (and target) into the sub-model's history."""
    L = as_layout(lay)
    m, oy, ot = L.m, L.s_hist, L.s_targets
    for i in range(m - 1, 0, -1):
        S[j, oy + i] = S[j, oy + i - 1]
        S[j, ot + i] = S[j, ot + i - 1]
    S[j, oy] = yhat
    S[j, ot] = target
    if S[j, S_N_HIST] < m:
        S[j, S_N_HIST] += 1.0


@jit(**_HOT)
def _reset_output(S, L, j, y0):
    """reset_recurrence of output j alone (y0: that output's m previous outputs)."""
    m = L.m
    S[j, S_STEP] += 2.0
    S[j, S_N_HIST] = m
    for i in range(m):
        S[j, L.s_hist + i] = y0[i]
        S[j, L.s_targets + i] = y0[i]


@jit(**_JIT)
def reset_recurrence(S, lay, y0):
    """Start of a new trajectory: the network's previous m outputs (and
    targets) are y0 (n_out, m; normalised, most recent first), and no RF was
    evaluated at 'the previous step', so every RF takes this history."""
    L = as_layout(lay)
    for j in range(S.shape[0]):
        _reset_output(S, L, j, y0[j])
    return OK
