"""Input normalisation with the ``norm_in`` tail of the parameter vector ``prm``."""

from __future__ import annotations

import math

from ._config import _HOT, jit


@jit(**_HOT)
def _normalise_x(x, prm, L, out):
    """out = x / norm_in; returns False if x has a NaN or inf (out then undefined)."""
    for i in range(L.n):
        v = x[i]
        if not math.isfinite(v):
            return False
        out[i] = v / prm[L.norm_in + i]
    return True
