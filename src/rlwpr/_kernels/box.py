"""The input box of an RLWPR network (rlwpr.md §1c): widened by every learned input,
and the prediction's inputs clipped into it (``outside="clip"``).

``box`` is a (2, n) float64 array: row 0 the smallest, row 1 the largest value of each
network input learned from (user units); row 0 > row 1 (+inf, −inf) while nothing is
learned. Compiled so that the one-sample update and prediction pay ~0.1 µs for it
instead of the ~2-7 µs of numpy's min/max/isfinite/clip calls on short vectors.
"""

from __future__ import annotations

import math

from ._config import _JIT, jit


# widen_box keeps the GIL: RLWPR widens the box after the update, outside the writer
# lock, and each bound is a read-compare-write; holding the GIL makes one call atomic
# against any other thread's, so two concurrent writers cannot lose a widening (one
# thread's larger bound overwritten by the other's smaller one). It is ~n compares,
# cheaper than releasing and re-taking the GIL. (A reader clipping meanwhile, without
# the GIL, sees every bound either before or after its widening: both are valid.)
@jit(**{**_JIT, "nogil": False})
def widen_box(box, x):
    """Widen ``box`` to contain x (n,), any stride; x is a learned (finite) input.
    Returns 1, or 0 (nothing changed) if x is not of the box's length."""
    n = box.shape[1]
    if x.shape[0] != n:
        return 0
    for i in range(n):
        v = x[i]
        if v < box[0, i]:
            box[0, i] = v
        if v > box[1, i]:
            box[1, i] = v
    return 1


@jit(**_JIT)
def clip_to_box(x, box, out):
    """out = x clipped into ``box`` per input (x unchanged while the box is empty).
    Returns 1, or 0 (out undefined) if x or out is not of the box's length or x has a
    NaN or inf: the caller then takes the path that refuses it."""
    n = box.shape[1]
    if x.shape[0] != n or out.shape[0] != n:
        return 0
    empty = not box[0, 0] <= box[1, 0]
    for i in range(n):
        v = x[i]
        if not math.isfinite(v):
            return 0
        if not empty:
            if v < box[0, i]:
                v = box[0, i]
            elif v > box[1, i]:
                v = box[1, i]
        out[i] = v
    return 1
