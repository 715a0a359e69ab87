"""The parameter vector ``prm``: offsets of its tail (init_D, init_M, init_alpha, norm_in,
norm_out) and input normalisation.
"""

from __future__ import annotations

import math

from numba import njit

from .._layout import N_PARAMS
from ._config import _JIT


@njit(**_JIT)
def _prm_off_init_d(n):
    return N_PARAMS


@njit(**_JIT)
def _prm_off_norm_in(n):
    return N_PARAMS + 3 * n * n


@njit(**_JIT)
def _normalise_x(x, prm, n, out):
    """out = x / norm_in; returns False if x has a NaN or inf (out then undefined)."""
    o = _prm_off_norm_in(n)
    for i in range(n):
        v = x[i]
        if not math.isfinite(v):
            return False
        out[i] = v / prm[o + i]
    return True
