"""The local-model registry: one dispatcher per step of an RF update or prediction,
on the local-model id ``L.lm`` (rlwpr._layout: LM_PLS for LWPR, LM_RLS for RFWR).

The update, prediction, Jacobian, RF constructor and recurrence call these and
nothing model-specific; each local model's arithmetic is in its own module
(:mod:`.pls`, :mod:`.rls`). An id not in the registry raises ``ValueError``.
Adding a local model: its module, one branch per dispatcher here, its fields in
rlwpr._layout's table (docs/architecture.md).
"""

from __future__ import annotations

from .._layout import LM_PLS, LM_RLS
from ._config import _HOT, _STEP, as_layout, jit
from .pls import (
    _pls_add_projection,
    _pls_conf_index,
    _pls_dm_terms,
    _pls_fit,
    _pls_init,
    _pls_predict,
    _pls_rec_after_fit,
    _pls_rec_gamma,
    _pls_rec_regressors,
    _pls_slope_intercept,
    _pls_traces,
    _rec_mature,
)
from .rls import (
    _rec_stats_rls,
    _rls_bound,
    _rls_dm_terms,
    _rls_fit,
    _rls_init,
    _rls_predict,
    _rls_rec_gamma,
    _rls_rec_regressors,
    _rls_slope_intercept,
    _rls_traces,
)


@jit(**_HOT)
def _unknown_lm():
    raise ValueError("unknown local-model id in the layout (the L_LM slot)")


@jit(**_STEP)
def lm_fit(row, g, lay, prm, x, y, w, n, ws):
    """Learn (x, y) with weight w: (fitted value, e_cv, e_fit) (lwpr.md §4a-4d, §8)."""
    L = as_layout(lay)
    if L.lm == LM_PLS:
        return _pls_fit(row, L, prm, x, y, w, n, ws)
    if L.lm == LM_RLS:
        r = _rls_fit(row, g, L, x, y, w, n, ws)
        _rls_bound(row, L, n)
        return r
    _unknown_lm()
    return 0.0, 0.0, 0.0


@jit(**_STEP)
def lm_dm_terms(row, lay, w, e_cv, e_fit, want_second, ws):
    """The local model's part of the metric gradient (§6): (ok, h, W, E, dJ1/dw, d²J1/dw²)."""
    L = as_layout(lay)
    if L.lm == LM_PLS:
        return _pls_dm_terms(row, L, w, e_cv, e_fit, want_second, ws)
    if L.lm == LM_RLS:
        return _rls_dm_terms(row, L, w, e_cv, e_fit, want_second, ws)
    _unknown_lm()
    return False, 0.0, 0.0, 0.0, 0.0, 0.0


@jit(**_HOT)
def lm_traces(row, L, w, e_cv, h, T, ws):
    """The memory traces of the leave-one-out gradient (§6)."""
    if L.lm == LM_PLS:
        _pls_traces(row, L, w, e_cv, h, T, ws)
    elif L.lm == LM_RLS:
        _rls_traces(row, L, w, e_cv, h, T, ws)
    else:
        _unknown_lm()


@jit(**_HOT)
def lm_grow(row, L, prm, n):
    """Structural growth after an update (PLS: add a projection, §5; RLS: none)."""
    if L.lm == LM_PLS:
        _pls_add_projection(row, L, prm, n)


@jit(**_HOT)
def lm_predict(row, g, L, x, n, R, want_conf, ws, z, zres, s):
    """(ŷ_k, confidence term, number and ws offset of the regressors the recurrent
    term is residualised on) at x (§7). z, zres, s: views of ws (see _pls_predict)."""
    if L.lm == LM_PLS:
        yk, ssum = _pls_predict(row, L, x, n, R, z, zres, s)
        return yk, ssum, _rec_mature(row, R), L.w_s_new
    if L.lm == LM_RLS:
        yk, ssum = _rls_predict(row, g, L, x, n, want_conf, ws)
        return yk, ssum, n + 1, L.w_xt
    _unknown_lm()
    return 0.0, 0.0, 0, 0


@jit(**_HOT)
def lm_conf_index(row, L, R, n):
    """The statistics slot the confidence bound uses."""
    if L.lm == LM_PLS:
        return _pls_conf_index(row, L, R, n)
    return R - 1


@jit(**_HOT)
def lm_rec_regressors(row, g, L, x, n, ws):
    """(f_old(x), number, ws offset) of the regressors of the recurrent residualisation."""
    if L.lm == LM_PLS:
        return _pls_rec_regressors(row, L, x, n, ws)
    if L.lm == LM_RLS:
        return _rls_rec_regressors(row, g, L, x, n, ws)
    _unknown_lm()
    return 0.0, 0, 0


@jit(**_STEP)
def lm_rec_after_fit(row, lay, m, Rr, w, n, ws):
    """After the fit: update μ_ρ, Γ; (number, ws offset) of the regressors of the
    recurrent term."""
    L = as_layout(lay)
    if L.lm == LM_PLS:
        return _pls_rec_after_fit(row, L, m, Rr, w, n, ws)
    if L.lm == LM_RLS:
        _rec_stats_rls(row, L, m, n, w, ws)
        return Rr, L.w_xt
    _unknown_lm()
    return 0, 0


@jit(**_HOT)
def lm_slope_intercept(row, g, L, n, slope):
    """The local model as ŷ_k(x) = a0 + aᵀx in normalised input space (lwpr.md §7):
    writes a to ``slope``, returns a0."""
    if L.lm == LM_PLS:
        return _pls_slope_intercept(row, L, n, slope)
    if L.lm == LM_RLS:
        return _rls_slope_intercept(row, g, L, n, slope)
    _unknown_lm()
    return 0.0


@jit(**_HOT)
def lm_rec_gamma(row, g, L, n, m, i, tmp, gi):
    """Γ_i in input space: slope into tmp, gi updated by its intercept part."""
    if L.lm == LM_PLS:
        return _pls_rec_gamma(row, L, n, m, i, tmp, gi)
    if L.lm == LM_RLS:
        return _rls_rec_gamma(row, g, L, n, m, i, tmp, gi)
    _unknown_lm()
    return 0.0


@jit(**_HOT)
def lm_init(row, L, prm, n, R, beta0):
    """A new RF's local model (before the shared initial statistics): returns how many
    statistics slots take them."""
    if L.lm == LM_PLS:
        return _pls_init(row, L, prm, n, R)
    if L.lm == LM_RLS:
        return _rls_init(row, L, prm, n, beta0)
    _unknown_lm()
    return 0
