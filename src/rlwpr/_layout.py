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

from collections import namedtuple
from typing import Any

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


# ---- the declarative table ---------------------------------------------------------------
# Every slot of `lay`, in slot order (that order is part of the model file format): its name
# inside the kernels (``L.<name>``, see `Layout`), the region it is allocated in and its size
# as a function of (n inputs, m recurrence order, nb max_neighbours).
#   "meta": a value, not an offset (set by make_layout)
#   "F", "F:pls", "F:rls": a field of an F row (all local models / PLS only / RLS only),
#       allocated after the N_SCALARS fixed scalars in table order
#   "G": a neighbour field of a G row, allocated after the 2n hot fields (centre, diag D)
#   "W": a scratch vector of the workspace ws, allocated from 0 in table order


def _n(n: int, m: int, nb: int) -> int:
    return n


def _nn(n: int, m: int, nb: int) -> int:
    return n * n


def _n1(n: int, m: int, nb: int) -> int:
    return n + 1


def _n1n1(n: int, m: int, nb: int) -> int:
    return (n + 1) * (n + 1)


def _n1n(n: int, m: int, nb: int) -> int:
    return (n + 1) * n


def _m(n: int, m: int, nb: int) -> int:
    return m


def _mm(n: int, m: int, nb: int) -> int:
    return m * m


def _n1m(n: int, m: int, nb: int) -> int:
    return (n + 1) * m


def _nm(n: int, m: int, nb: int) -> int:
    return n * m


def _one(n: int, m: int, nb: int) -> int:
    return 1


def _nb(n: int, m: int, nb: int) -> int:
    return nb


def _m2(n: int, m: int, nb: int) -> int:
    return 2 * m + 1


META, F_ALL, F_PLS, F_RLS, G_NB, WS = "meta", "F", "F:pls", "F:rls", "G", "W"

LAYOUT_TABLE: tuple[tuple[int, str, str, Any], ...] = (
    (L_N, "n", META, None),
    (L_NOUT, "n_out", META, None),
    (L_M, "m", META, None),
    (L_LM, "lm", META, None),
    (L_STRIDE, "stride", META, None),
    (L_MEAN_X, "mean_x", F_ALL, _n),
    (L_VAR_X, "var_x", F_ALL, _n),
    (L_BETA, "beta", F_ALL, _n),
    (L_SSS2, "ss_s2", F_ALL, _n),
    (L_SSYRES, "ss_yres", F_ALL, _n),
    (L_H, "h", F_ALL, _n),
    (L_R, "r", F_ALL, _n),
    (L_SUM_W, "sum_w", F_ALL, _n),
    (L_N_DATA, "n_data", F_ALL, _n),
    (L_LAMBDA, "lam", F_ALL, _n),
    (L_SUM_ECV2, "sum_ecv2", F_ALL, _n),
    (L_MM, "M", F_ALL, _nn),
    (L_DD, "D", F_ALL, _nn),
    (L_ALPHA, "alpha", F_ALL, _nn),
    (L_B, "b", F_ALL, _nn),
    (L_HM, "h_meta", F_ALL, _nn),
    (L_U, "u", F_PLS, _nn),
    (L_P, "p", F_PLS, _nn),
    (L_SXY, "sxy", F_PLS, _nn),
    (L_SSX, "ssx", F_PLS, _nn),
    (L_PF, "P_rls", F_RLS, _n1n1),
    (L_BF, "b_rls", F_RLS, _n1),
    (L_HF, "h_rls", F_RLS, _n1),
    (L_RF, "r_rls", F_RLS, _n1n1),
    (L_BREC, "b_rec", F_ALL, _m),
    (L_PREC, "P_rec", F_ALL, _mm),
    (L_RHO, "rho", F_ALL, _m),
    (L_GW, "g_width", META, None),
    (L_G_VISIT, "g_visit", G_NB, _one),
    (L_G_NNB, "g_nnb", G_NB, _one),
    (L_NB, "g_nb", G_NB, _nb),
    (L_NBW, "g_nbw", G_NB, _nb),
    (L_NB_MAX, "nb_max", META, None),
    (L_S_NS, "s_size", META, None),
    (L_WS, "ws_size", META, None),
    (W_ZR, "w_zr", WS, _n1n),
    (W_SOLD, "w_s_old", WS, _n),
    (W_SNEW, "w_s_new", WS, _n),
    (W_EV, "w_ev", WS, _n),
    (W_TAU, "w_tau", WS, _n),
    (W_XN, "w_xn", WS, _n),
    (W_DX, "w_dx", WS, _n),
    (W_MDX, "w_mdx", WS, _n),
    (W_V1, "w_v1", WS, _n),
    (W_V2, "w_v2", WS, _n),
    (W_V3, "w_v3", WS, _n),
    (W_V4, "w_v4", WS, _n),
    (W_V5, "w_v5", WS, _n),
    (W_DJ, "w_dj", WS, _nn),
    (W_DW, "w_dw", WS, _nn),
    (W_D2, "w_d2", WS, _nn),
    (W_XT, "w_xt", WS, _n1),
    (W_PX, "w_px", WS, _n1),
    (W_RHO, "w_rho", WS, _m2),
    (L_MRHO, "mu_rho", F_ALL, _m),
    (L_GRHO, "gamma_rho", F_ALL, _n1m),
    (L_SRHO, "s_rho", F_ALL, _nm),
)

# the tail of `prm` after the N_PARAMS scalars: (name, size as (c_nn, c_n, c_out), i.e.
# c_nn·n² + c_n·n + c_out·n_out)
PRM_TAIL: tuple[tuple[str, tuple[int, int, int]], ...] = (
    ("init_d", (1, 0, 0)),  # initial D (n×n, normalised units)
    ("init_m", (1, 0, 0)),  # its Cholesky factor M
    ("init_alpha", (1, 0, 0)),  # initial learning rates of M
    ("norm_in", (0, 1, 0)),  # input normalisation (n)
    ("norm_out", (0, 0, 1)),  # output normalisation (n_out)
)

# offsets the kernels need besides the table's: the diagonal of D in a G row (after the
# centre), the target history in an S row (after the output history), the size of prm
_DERIVED: tuple[tuple[str, str], ...] = (
    ("g_diag", "n"),
    ("s_hist", str(S_HIST)),
    ("s_targets", f"{S_HIST} + m"),
)

assert tuple(r[0] for r in LAYOUT_TABLE) == tuple(range(N_LAYOUT)), "table out of slot order"

#: the F region of each local model's own fields
LM_REGIONS: dict[int, str] = {LM_PLS: F_PLS, LM_RLS: F_RLS}


def _tail_offsets(n: int, n_out: int) -> dict[str, int]:
    off, out = N_PARAMS, {}
    for name, (a, b, c) in PRM_TAIL:
        out[name] = off
        off += a * n * n + b * n + c * n_out
    out["prm_size"] = off
    return out


def prm_size(n: int, n_out: int) -> int:
    """Length of the parameter vector of a network with n inputs and n_out outputs."""
    return _tail_offsets(n, n_out)["prm_size"]


def prm_slice(name: str, n: int, n_out: int) -> slice:
    """Where the tail field ``name`` (see PRM_TAIL) lies in ``prm``."""
    off = _tail_offsets(n, n_out)
    sizes = {k: a * n * n + b * n + c * n_out for k, (a, b, c) in PRM_TAIL}
    if name not in sizes:
        raise KeyError(f"no prm tail field {name!r}; there are {sorted(sizes)}")
    return slice(off[name], off[name] + sizes[name])


def make_layout(n: int, n_out: int, m: int, lm: int, nb_max: int = 0) -> np.ndarray:
    """Offsets of every field of an F row and of a G row, and the S row / workspace sizes,
    allocated from LAYOUT_TABLE.

    nb_max > 0 (neighbour search) widens every G row by the neighbour fields:
    they are read for many RFs per step, so they live with the other hot data
    (an F row is kilobytes long: one access per RF would be a cache miss).
    """
    lay = np.zeros(N_LAYOUT, dtype=np.int64)
    lay[L_N], lay[L_NOUT], lay[L_M], lay[L_LM], lay[L_NB_MAX] = n, n_out, m, lm, nb_max
    if lm not in LM_REGIONS:
        raise ValueError(f"unknown local-model id {lm}")
    own = LM_REGIONS[lm]
    nxt = {F_ALL: N_SCALARS, G_NB: 2 * n, WS: 0}
    for slot, _, region, size in LAYOUT_TABLE:
        if region == META or (region.startswith("F:") and region != own):
            continue
        key = F_ALL if region in (F_PLS, F_RLS) else region
        lay[slot] = nxt[key]
        nxt[key] += size(n, m, nb_max)
    lay[L_STRIDE] = nxt[F_ALL]
    lay[L_GW] = nxt[G_NB] if nb_max > 0 else 2 * n
    lay[L_S_NS] = S_HIST + 2 * m
    lay[L_WS] = nxt[WS] + 8
    return lay


# ---- the layout inside the kernels -------------------------------------------------------
# `lay` crosses the Python/numba boundary as an int64 array (a large tuple argument costs
# microseconds per call); every jitted entry point turns it into this NamedTuple once
# (`as_layout`), and helpers read named offsets: row[L.n_data + i].
LAYOUT_FIELDS: tuple[str, ...] = (tuple(r[1] for r in LAYOUT_TABLE)
                                  + tuple(name for name, _ in PRM_TAIL) + ("prm_size",)
                                  + tuple(name for name, _ in _DERIVED))
Layout = namedtuple("Layout", LAYOUT_FIELDS)  # type: ignore[misc]


def _layout_source() -> str:
    """Source of `layout_of`: generated from the tables, so that it cannot disagree."""
    args = [f"lay[{slot}]" for slot, *_ in LAYOUT_TABLE]
    c_nn = c_n = c_out = 0
    for _, (a, b, c) in PRM_TAIL:
        args.append(f"{N_PARAMS} + {c_nn} * n * n + {c_n} * n + {c_out} * n_out")
        c_nn, c_n, c_out = c_nn + a, c_n + b, c_out + c
    args.append(f"{N_PARAMS} + {c_nn} * n * n + {c_n} * n + {c_out} * n_out")
    args += [expr for _, expr in _DERIVED]
    body = ",\n        ".join(args)
    return (f"def layout_of(lay):\n    n = lay[{L_N}]\n    n_out = lay[{L_NOUT}]\n"
            f"    m = lay[{L_M}]\n    return Layout(\n        {body})\n")


LAYOUT_SOURCE = _layout_source()
_ns: dict[str, Any] = {"Layout": Layout}
exec(compile(LAYOUT_SOURCE, "<rlwpr._layout.layout_of>", "exec"), _ns)
layout_of = _ns["layout_of"]
layout_of.__doc__ = """The Layout of the int64 array ``lay`` (plain Python; the kernels use their
jitted copy via ``rlwpr._kernels._config.as_layout``)."""
