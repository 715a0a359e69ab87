"""Compile options, status codes and overflow guards shared by every kernel module."""

from __future__ import annotations

_JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


# per-RF helpers are inlined into their callers: a call that passes arrays costs
# reference counting on each of them, which dominated the cost of an RF update
_HOT = {**_JIT, "inline": "always"}


# the activation scan may reassociate its sums (vectorised squared distances):
# no nnan/ninf, so comparisons with NaN/inf keep their meaning
_SCAN = {**_JIT, "fastmath": {"reassoc", "contract"}}


# status codes returned to Python
OK = 0


BAD_X = -1


BAD_Y = -2


BIG_X = -3


BIG_Y = -4


# Overflow guards (documented in docs/robustness.md). A sample whose normalised
# input or target exceeds VALUE_MAX in magnitude is refused (BIG_X / BIG_Y,
# nothing changed): the learning statistics hold products of up to about eight
# such values, which stay finite below 1e300 only for values below ~1e20.
VALUE_MAX = 1e20


# Every element of an RF's distance-metric factor M is kept within ±M_MAX
# (D = MᵀM ≤ M_MAX² on normalised inputs: an RF at least 1e-10 normalised units
# wide); the gradient step of §6 otherwise grows M without bound on data that
# an RF can fit ever more narrowly (many epochs on a small data set).
M_MAX = 1e10


# The inverse covariance P of an RFWR local model grows by 1/λ per update along
# directions the data do not excite; it is rescaled when its largest diagonal
# element exceeds RLS_P_MAX (far above any value learning produces; an overflow
# guard only, as p_max is for the recurrent weights).
RLS_P_MAX = 1e100
