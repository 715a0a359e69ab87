"""Compile options, the layout inside the kernels, status codes and overflow guards.

Every kernel module decorates with :data:`jit` (``numba.njit`` with the
package-keyed cache of :mod:`._cache`) and one of the option sets below.
"""

from __future__ import annotations

from pathlib import Path

from numba import types
from numba.core.cpu import CPUTargetOptions
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic, overload

from .. import _layout
from ._cache import package_jit

# the cache of every kernel is valid while no file of this package and no layout changed
_SOURCES = [*sorted(Path(__file__).parent.glob("*.py")), Path(_layout.__file__)]
jit = package_jit(_SOURCES)

# No reference counting. The kernels never allocate and never return an array: every
# array they touch belongs to a Python object that outlives the call, so numba's runtime
# (NRT) has nothing to manage. With NRT on, every array view (``row = F[j, k]``) and every
# array handed to an inlined helper costs two atomic reference-count updates, which
# numba's pruning pass cannot remove across branches (numba issue #2350); in prediction
# that was ~60-100 ns per active RF, more than the arithmetic (docs/architecture.md,
# "Reference counting"). A kernel that needs NRT (it allocates) fails to compile with
# "NRT required but not enabled"; the two that allocate use _JIT_ALLOC. ``_nrt`` is an
# option of numba's CPU target (numba >= 0.59 has it); without it, kernels keep NRT.
_NO_NRT = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}
_JIT_ALLOC = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
_JIT = {**_JIT_ALLOC, **_NO_NRT}
# Small per-RF helpers (a few loops over n, called in the loops over RFs of prediction
# and of the activation pass) are inlined into their callers at numba's IR level:
# measured, an out-of-line call there costs ~1.4-1.8x in prediction, and inlining also
# gives a helper its caller's fastmath flags (the scan's squared distances).
_HOT = {**_JIT, "inline": "always"}
# The large steps of an RF update (the local model's fit and metric terms, the metric
# step, the recurrent pre-fit) are inlined into one out-of-line function per active RF,
# ``update._rf_learn``: one call per RF instead of three to five, each of which passed
# five or six array structs and returned a tuple (update 0.87x as long on the 2-D cross).
# Each step has one call site, so its IR is copied once; inlining them further, into the
# loop over RFs itself, was 0.84x but +40 % cold compile, this +6 %
# (docs/architecture.md, "Inlining and reference counting").
_STEP = _HOT
# the activation scan may reassociate its sums (vectorised squared distances):
# no nnan/ninf, so comparisons with NaN/inf keep their meaning
_SCAN = {**_JIT, "fastmath": {"reassoc", "contract"}}

# The Layout NamedTuple of an int64 `lay`, generated from rlwpr._layout's table. Every
# compiled function that is not inlined takes `lay` and builds its own L (a Layout is
# never passed to a call): LLVM then sees the derived relations (the diagonal of D follows
# the centre in G; passed in, the 18-input scan was 1.6x slower), a call passes one array
# instead of 71 integers, and it inlines this small function, so each caller loads only the
# fields it reads. Not inlined at numba's IR level (that was 9 s of the cold compile), and
# not cached itself (generated source has no file); the kernels that call it are.
_layout_of = jit(**{**_JIT, "cache": False})(_layout.layout_of)


def as_layout(lay):  # type: ignore[no-untyped-def]
    """The kernels' named layout ``L`` (rlwpr._layout.Layout) of ``lay``: built from the
    int64 array (at the top of every compiled function that is not inlined), passed
    through when it already is one (the slopes' helpers). Jitted code
    only (the overload below); Python uses ``rlwpr._layout.layout_of``."""
    return _layout.layout_of(lay)


@overload(as_layout, inline="always")
def _as_layout(lay):  # type: ignore[no-untyped-def]
    if isinstance(lay, types.Array):
        return lambda lay: _layout_of(lay)
    return lambda lay: lay


# status codes returned to Python
OK = 0
BAD_X = -1
BAD_Y = -2
BIG_X = -3
BIG_Y = -4
# the fast entry points (update_fast, predict_fast): a vector of another length, or not
# contiguous; nothing was read or changed, and the caller takes the validating path
NOT_FAST = -9


@intrinsic
def as_contiguous(typingctx, a):  # type: ignore[no-untyped-def]
    """A 1-D array of any layout, typed as C-contiguous (the same array: no copy).

    For the fast entry points, which take their vectors with any stride (so that the
    caller need not check contiguity in Python) and call the kernels compiled for
    contiguous ones only after checking the stride themselves."""
    if not (isinstance(a, types.Array) and a.ndim == 1):
        return None
    ret = a.copy(layout="C")

    def codegen(context, builder, sig, args):  # the array structs are the same
        return impl_ret_borrowed(context, builder, ret, args[0])

    return ret(a), codegen


@jit(**_HOT)
def contiguous_of(a, size):
    """True if the 1-D array a has ``size`` elements, one after the other, aligned."""
    return (a.shape[0] == size and (size == 1 or a.strides[0] == a.itemsize)
            and a.ctypes.data % a.itemsize == 0)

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
