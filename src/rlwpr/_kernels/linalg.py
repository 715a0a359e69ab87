"""Small in-place matrix helpers on an F row (RLS matrices)."""

from __future__ import annotations

from ._config import _HOT, jit


@jit(**_HOT)
def _bound_diagonal(row, off, k, bound):
    """Scale the k×k matrix row[off:off + k²] so that its largest diagonal element
    is at most ``bound`` (a numerical guard on an RLS inverse covariance)."""
    big = 0.0
    for a in range(k):
        v = row[off + a * k + a]
        if v > big:
            big = v
    if big > bound:
        f = bound / big
        for a in range(k * k):
            row[off + a] *= f


@jit(**_HOT)
def _symmetrise(row, op, m):
    """Average P with its transpose: RLS updates lose symmetry to rounding, and
    with forgetting (1/λ per step) the antisymmetric part grows without bound."""
    for a in range(m):
        for b in range(a + 1, m):
            v = 0.5 * (row[op + a * m + b] + row[op + b * m + a])
            row[op + a * m + b] = v
            row[op + b * m + a] = v


@jit(**_HOT)
def _rank_one_virtual(row, op, m, i, c, tmp):
    """P ← P − c·P e_i e_iᵀ P / (1 + c·P_ii): one virtual sample along e_i, O(m²)."""
    if c <= 0.0:
        return
    for a in range(m):
        tmp[a] = row[op + a * m + i]
    den = 1.0 + c * tmp[i]
    f = c / den
    for a in range(m):
        for b in range(m):
            row[op + a * m + b] -= f * tmp[a] * tmp[b]
