"""The kernel registry: every activation kernel w(q) of the squared distance
q = (x − c)ᵀD(x − c) (lwpr.md §1), with everything the learner needs of it.

Per kernel, in one place: the value w(q), its derivatives dw/dq and d²w/dq²
(written in terms of w, as the distance-metric gradient of §6 uses them), the
cut-off (the q below which w > cut) and the reaches of the neighbour search
(rlwpr.md §4). The kernels dispatch on the integer id stored in
``prm[P_KERNEL]``; an id not in the registry raises ``ValueError`` (before any
state is changed: every step computes the cut-off first). ``KERNEL_IDS`` is
the one name↔id map (the Python side, the fuzzy view and the C library's files
use it; the ids are the C library's).

Adding a kernel: its five functions here, one branch in each dispatcher, one
entry in ``KERNEL_IDS`` (see docs/architecture.md).
"""

from __future__ import annotations

import math
import sys

from ._config import _HOT, jit

GAUSSIAN = 0
BISQUARE = 1
KERNEL_IDS: dict[str, int] = {"gaussian": GAUSSIAN, "bisquare": BISQUARE}
KERNEL_NAMES: dict[int, str] = {v: k for k, v in KERNEL_IDS.items()}

# the largest q whose exp(-q/2) is a normal double (≥ DBL_MIN ≈ 2.2e-308, q ≈ 1416.79):
# below it the activation is computed as the C library computes it (so with cutoff=0 a
# far-away RF still predicts, as in the library); beyond it exp(-q/2) is subnormal
# (slow on many CPUs) or 0 and the RF counts as inactive
_GAUSS_Q_MAX = -2.0 * math.log(sys.float_info.min)


def kernel_id(name: str) -> int:
    """The id of the kernel called ``name``; ValueError naming the known ones otherwise."""
    if name not in KERNEL_IDS:
        raise ValueError(f"kernel must be one of {sorted(KERNEL_IDS)}, got {name!r}")
    return KERNEL_IDS[name]


def kernel_name(kid: float) -> str:
    """The name of the kernel with id ``kid`` (as stored in a parameter vector)."""
    k = int(kid)
    if k != kid or k not in KERNEL_NAMES:
        raise ValueError(f"unknown kernel id {kid!r}; known: {KERNEL_NAMES}")
    return KERNEL_NAMES[k]


# ---- Gaussian: w = exp(−q/2) ---------------------------------------------------------------
@jit(**_HOT)
def _gauss_w(q):
    return math.exp(-0.5 * q) if q < _GAUSS_Q_MAX else 0.0


@jit(**_HOT)
def _gauss_dw(w):
    return -0.5 * w


@jit(**_HOT)
def _gauss_d2w(w):
    return 0.25 * w


@jit(**_HOT)
def _gauss_q_cut(cut):
    return -2.0 * math.log(cut) if cut > 0.0 else _GAUSS_Q_MAX


@jit(**_HOT)
def _gauss_reach_start(qc):
    return min(2.0 * qc, _GAUSS_Q_MAX)


@jit(**_HOT)
def _gauss_reach_pair(qc):
    return min(4.0 * qc, _GAUSS_Q_MAX)


# ---- bisquare: w = (1 − q/4)² for q < 4, else 0 --------------------------------------------
@jit(**_HOT)
def _bisq_w(q):
    if q < 4.0:
        t = 1.0 - 0.25 * q
        return t * t
    return 0.0


@jit(**_HOT)
def _bisq_dw(w):
    return -0.5 * math.sqrt(w)


@jit(**_HOT)
def _bisq_d2w(w):
    return 0.125


@jit(**_HOT)
def _bisq_q_cut(cut):
    return 4.0 * (1.0 - math.sqrt(cut))


@jit(**_HOT)
def _bisq_reach_start(qc):
    return 4.0  # the support


@jit(**_HOT)
def _bisq_reach_pair(qc):
    return 16.0  # two supports apart


# ---- dispatch on the id --------------------------------------------------------------------
@jit(**_HOT)
def _unknown(kernel):
    raise ValueError("unknown kernel id in the parameter vector (prm[P_KERNEL])")


@jit(**_HOT)
def _kernel_w(q, kernel):
    """w(q): the activation at squared distance q."""
    if kernel == GAUSSIAN:
        return _gauss_w(q)
    if kernel == BISQUARE:
        return _bisq_w(q)
    _unknown(kernel)
    return 0.0


@jit(**_HOT)
def kernel_dw_dq(w, kernel):
    """dw/dq as a function of w."""
    if kernel == GAUSSIAN:
        return _gauss_dw(w)
    if kernel == BISQUARE:
        return _bisq_dw(w)
    _unknown(kernel)
    return 0.0


@jit(**_HOT)
def kernel_d2w_dq2(w, kernel):
    """d²w/dq² as a function of w."""
    if kernel == GAUSSIAN:
        return _gauss_d2w(w)
    if kernel == BISQUARE:
        return _bisq_d2w(w)
    _unknown(kernel)
    return 0.0


@jit(**_HOT)
def _q_cut(cut, kernel):
    """The squared distance below which w > cut (w is decreasing in q)."""
    if kernel == GAUSSIAN:
        return _gauss_q_cut(cut)
    if kernel == BISQUARE:
        return _bisq_q_cut(cut)
    _unknown(kernel)
    return 0.0


@jit(**_HOT)
def kernel_reach_start(qc, kernel):
    """Neighbour search (rlwpr.md §4): the q within which the previous step's winner must
    be for a search to start from it, given the cut-off qc."""
    if kernel == GAUSSIAN:
        return _gauss_reach_start(qc)
    if kernel == BISQUARE:
        return _bisq_reach_start(qc)
    _unknown(kernel)
    return 0.0


@jit(**_HOT)
def kernel_reach_pair(qc, kernel):
    """Neighbour search: two RFs can be active at the same input when each reaches the
    other's centre within this q (equal spheres: centres closer than two cut-off radii)."""
    if kernel == GAUSSIAN:
        return _gauss_reach_pair(qc)
    if kernel == BISQUARE:
        return _bisq_reach_pair(qc)
    _unknown(kernel)
    return 0.0
