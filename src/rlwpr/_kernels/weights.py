"""The activation kernels w(q) of the squared distance q (lwpr.md §1)."""

from __future__ import annotations

import math

from numba import njit

from ._config import _HOT, _JIT


@njit(**_HOT)
def _kernel_w(q, kernel):
    """Kernel value for the squared distance q (Gaussian or bisquare, §1)."""
    if kernel == 0:
        # beyond q = 1400, exp(-q/2) is subnormal or 0: slow and irrelevant
        return math.exp(-0.5 * q) if q < 1400.0 else 0.0
    if q < 4.0:
        t = 1.0 - 0.25 * q
        return t * t
    return 0.0


@njit(**_JIT)
def _q_cut(cut, kernel):
    """The squared distance below which w > cut (w is decreasing in q)."""
    if kernel == 0:
        return -2.0 * math.log(cut) if cut > 0.0 else 1400.0
    return 4.0 * (1.0 - math.sqrt(cut))
