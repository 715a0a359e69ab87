"""Flat memory layout of a network's state, shared by Python and the numba kernels.

All learned state of a network lives in a handful of preallocated float64
arrays, so that one call into compiled code passes few arguments (each array
crossing the Python/numba boundary costs a fraction of a microsecond) and no
per-sample allocation happens:

``G`` (n_out, K, 2n [+ 2 + 2·max_neighbours])
    The hot data of the activation pass: centre ``c`` and diagonal of ``D`` of
    every receptive field (RF), contiguous, so that scanning all RFs streams
    through memory; with neighbour search also each RF's neighbour list.
``F`` (n_out, K, stride)
    Everything else of one RF, one row each. Which fields a row has depends on
    the local-model type (PLS for LWPR, full recursive least squares for RFWR)
    and the recurrence order ``m`` (RLWPR); the offsets of every field are in
    the integer array ``lay``.
``S`` (n_out, ns)
    Per-output ("sub-model") counters and the recurrent history.
``prm``
    The numeric parameters, followed by init_D, init_M, init_alpha (n*n each),
    norm_in (n) and norm_out (n_out).

``K`` is the capacity (RFs per output); it grows by doubling (``grow``) in
Python, between kernel calls. Offsets and sizes are computed here only.
"""

from __future__ import annotations

import numpy as np

# ---- scalar fields at the start of every F row (fixed offsets) ---------------------------
F_BETA0 = 0  # weighted mean of the target (PLS) / intercept at c (RLS)
F_SUM_E2 = 1  # Σ w e_fit² (forgetting-discounted)
F_SSP = 2  # statistic for the confidence bound
F_TRUST = 3  # 1.0 once n_data[0] > 2n
F_NREG = 4  # number of PLS projections R (1 for RLS)
F_W = 5  # activation at the last evaluation (0 when below the update cut-off)
F_LAST = 6  # time step at which the recurrent state rho was last advanced
F_TR = 7  # regulariser: Σ λ_rec^k w ||rho||²
F_SW = 8  # regulariser: Σ λ_rec^k w
F_REGI = 9  # regulariser: next unit vector in the cyclic schedule
F_NSEEN = 10  # undiscounted number of updates of this RF
F_SSE_FF = 11  # recurrence gate: Σ λ_rec^k w (y − f(x))², error of the feed-forward part
F_SSE_REC = 12  # recurrence gate: Σ λ_rec^k w e_rec², error with the recurrent term
F_GATE = 13  # 1.0 while the recurrent term is used (F_SSE_REC < F_SSE_FF), else 0.0
N_SCALARS = 14

# ---- indices into the layout array `lay` -------------------------------------------------
(
    L_N,
    L_NOUT,
    L_M,  # recurrence order (0: not recurrent)
    L_LM,  # local model type: 0 PLS (LWPR), 1 RLS (RFWR)
    L_STRIDE,
    L_MEAN_X,
    L_VAR_X,
    L_BETA,
    L_SSS2,
    L_SSYRES,
    L_H,
    L_R,
    L_SUM_W,
    L_N_DATA,
    L_LAMBDA,
    L_SUM_ECV2,
    L_MM,  # M (n*n)
    L_DD,  # D (n*n)
    L_ALPHA,
    L_B,
    L_HM,  # meta-learning trace h
    L_U,  # PLS: projection directions, row i = u_i (n*n)
    L_P,  # PLS: loadings, row i = p_i
    L_SXY,  # PLS: SXresYres, row i
    L_SSX,  # PLS: SSXres, row i
    L_PF,  # RLS: inverse covariance ((n+1)^2)
    L_BF,  # RLS: coefficients on [x - c; 1] (n+1)
    L_HF,  # RLS: trace H (n+1)
    L_RF,  # RLS: trace R ((n+1)^2)
    L_BREC,  # recurrent weights (m)
    L_PREC,  # their RLS matrix (m*m)
    L_RHO,  # recurrent state (m)
    L_GW,  # width of a G row: 2n, plus the neighbour fields with lookup="neighbours"
    L_G_VISIT,  # G row: id of the last neighbour search that evaluated this RF
    L_G_NNB,  # G row: number of neighbours in the list
    L_NB,  # G row: neighbour indices (max_neighbours)
    L_NBW,  # G row: neighbour link strengths (max_neighbours)
    L_NB_MAX,  # max_neighbours (0 without neighbour search)
    L_S_NS,  # size of an S row
    L_WS,  # size of the workspace
    # offsets of the scratch vectors in the workspace ws
    W_ZR,  # residual inputs z_1..z_{R+1} ((n+1)*n)
    W_SOLD,  # projections with the old parameters (n)
    W_SNEW,  # projections with the new parameters (n)
    W_EV,  # cumulative leave-one-out errors (n)
    W_TAU,  # targets of the projections (n)
    W_XN,  # normalised input (n)
    W_DX,  # x - c (n)
    W_MDX,  # M (x - c) (n)
    W_V1,
    W_V2,
    W_V3,
    W_V4,
    W_V5,
    W_DJ,  # dJ/dM (n*n)
    W_DW,  # dw/dM (n*n)
    W_D2,  # d²J/dM² (n*n)
    W_XT,  # RLS: [x - c; 1] (n+1)
    W_PX,  # RLS: P x̃ (n+1)
    W_RHO,  # recurrent scratch (2m)
    L_MRHO,  # recurrence: weighted mean of rho (m)
    L_GRHO,  # recurrence: regression of rho on the PLS projections s (RLS: on [x - c; 1]),
    # [r, i] at r*m + i ((n+1)*m)
    L_SRHO,  # recurrence: its statistics Σλ w s_r rho_res,r (n*m)
    N_LAYOUT,
) = range(63)

# ---- fields of an S row (per output) -----------------------------------------------------
S_NUM_RFS = 0
S_N_PRUNED = 1
S_STEP = 2  # time step (recurrent models), advanced by update and predict_one
S_N_UPDATES = 3
S_N_HIST = 4  # how many entries of the network-output history are valid
S_PREV_WIN = 5  # neighbour search: the most active RF of the previous step (-1: none)
S_SEARCH = 6  # neighbour search: id of the last search
S_HIST = 7  # network-output history (m), then target history (m)

# ---- parameter vector `prm` ----------------------------------------------------------------
(
    P_KERNEL,  # 0 Gaussian, 1 bisquare
    P_DIAG,
    P_UPDATE_D,
    P_META,
    P_META_RATE,
    P_PENALTY,
    P_W_GEN,
    P_W_PRUNE,
    P_ADD_THRESHOLD,
    P_INIT_LAMBDA,
    P_FINAL_LAMBDA,
    P_TAU_LAMBDA,
    P_INIT_S2,
    P_W_CUTOFF,  # update cut-off on w (0.001)
    P_PRUNE_MODE,  # 0: delete the narrower RF (larger trace D), 1: the wider one (C library)
    P_MAX_RFS,  # 0: no cap
    P_RLS_P0,  # RFWR: initial P = p0 * I
    P_ADD_PROJ,  # 1: projections may be added (LWPR §5)
    P_REC_MODE,  # 0 local, 1 global
    P_LAMBDA_REC,
    P_ALPHA_REG,
    P_P0_REC,
    P_REG_SCHEDULE,  # 0: all unit vectors every step, 1: one per step in turn
    P_TEACHER,
    P_PREC_MAX,  # numerical guard on the largest diagonal element of P_rec
    P_REC_GAIN_MAX,  # stability guard: sum |beta_rec| <= this (<= 0 disables)
    P_W_OWN,  # local recurrence: minimum activation for an RF to keep its own history
    P_LOOKUP,  # 0: full scan of every RF, 1: neighbour search (rlwpr.md §4)
    P_NB_MARGIN,  # neighbour search widens from RFs with q < qc + margin·qc (0: active only)
    P_REC_NONNEG,  # 1: recurrent weights are kept >= 0
    P_REC_GATE,  # recurrence gate: open iff SSE_rec < (1 − this)·SSE_ff; < 0: always open
    P_TMPL_NREG,  # 1: an RF made from a template takes its number of projections (C library)
    N_PARAMS,
) = range(33)

LM_PLS = 0
LM_RLS = 1


def make_layout(n: int, n_out: int, m: int, lm: int, nb_max: int = 0) -> np.ndarray:
    """Offsets of every field of an F row and of a G row, and the S row / workspace sizes.

    nb_max > 0 (neighbour search) widens every G row by the neighbour fields:
    they are read for many RFs per step, so they live with the other hot data
    (an F row is kilobytes long: one access per RF would be a cache miss).
    """
    lay = np.zeros(N_LAYOUT, dtype=np.int64)
    lay[L_NB_MAX] = nb_max
    lay[L_G_VISIT] = 2 * n
    lay[L_G_NNB] = 2 * n + 1
    lay[L_NB] = 2 * n + 2
    lay[L_NBW] = 2 * n + 2 + nb_max
    lay[L_GW] = 2 * n + (2 + 2 * nb_max if nb_max > 0 else 0)
    lay[L_N], lay[L_NOUT], lay[L_M], lay[L_LM] = n, n_out, m, lm
    off = N_SCALARS

    def take(slot: int, size: int) -> None:
        nonlocal off
        lay[slot] = off
        off += size

    for slot in (L_MEAN_X, L_VAR_X, L_BETA, L_SSS2, L_SSYRES, L_H, L_R, L_SUM_W, L_N_DATA,
                 L_LAMBDA, L_SUM_ECV2):
        take(slot, n)
    for slot in (L_MM, L_DD, L_ALPHA, L_B, L_HM):
        take(slot, n * n)
    if lm == LM_PLS:
        for slot in (L_U, L_P, L_SXY, L_SSX):
            take(slot, n * n)
    else:
        n1 = n + 1
        take(L_PF, n1 * n1)
        take(L_BF, n1)
        take(L_HF, n1)
        take(L_RF, n1 * n1)
    take(L_BREC, m)
    take(L_PREC, m * m)
    take(L_RHO, m)
    take(L_MRHO, m)
    take(L_GRHO, (n + 1) * m)
    take(L_SRHO, n * m)
    lay[L_STRIDE] = off
    lay[L_S_NS] = S_HIST + 2 * m
    off = 0
    sizes = {W_ZR: (n + 1) * n, W_DJ: n * n, W_DW: n * n, W_D2: n * n, W_XT: n + 1,
             W_PX: n + 1, W_RHO: 2 * m + 1}
    for slot in range(W_ZR, W_RHO + 1):
        lay[slot] = off
        off += sizes.get(slot, n)
    lay[L_WS] = off + 8
    return lay
