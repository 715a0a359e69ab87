"""The Python face of a locally weighted network: parameters, validation, state.

:class:`Network` holds what LWPR, RFWR and RLWPR have in common: the
parameters of ``lwpr.md`` §3 (validated through the table of :mod:`rlwpr._params`),
input/output normalisation, the flat state arrays of :mod:`rlwpr._layout` (grown by
doubling), validation of every input before the compiled kernels see it, counts, read
access to the receptive fields, and the state that :mod:`rlwpr.io` saves. The learning
rule itself is in :mod:`rlwpr._kernels`; ``save``, ``rules`` and ``to_fis`` come from
:mod:`rlwpr._mixins` (the modules they call import this one).
"""

from __future__ import annotations

import copy
import math
import numbers
import os
import threading
import weakref
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any, ClassVar

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _kernels as K
from . import _layout as L
from . import _params as P
from ._kernels.weights import KERNEL_IDS

Array = NDArray[np.float64]

#: Parameters common to every network, with the reference library's defaults (lwpr.md §3);
#: their types and ranges are the table :data:`rlwpr._params.BASE`.
BASE_DEFAULTS: dict[str, Any] = P.defaults(P.BASE)

_KERNELS = KERNEL_IDS  # the kernel registry's name↔id map
_PRUNE_RULES = {"narrower": 0, "wider": 1}
_LOOKUPS = {"full": 0, "neighbours": 1}


def _bad(msg: str) -> ValueError:
    return ValueError(msg)


#: A read-only batch of at least this many rows per thread is split over threads
#: (Network._predict_rows; numba.get_num_threads() of them at most).
ROWS_PER_THREAD = 2048
#: The outputs of a call run in parallel threads (Network._output_threads: a recurrent
#: trajectory, RLWPR's sample order) when its steps × the RFs of all outputs reach this:
#: below it starting the threads (~0.5 ms) costs more than they save (a 100-row
#: trajectory of a 72-RF network: 0.20 ms in one thread, 0.67 ms in two).
OUTPUT_THREADS_MIN_WORK = 200_000


def run_in_threads(fn: Any, items: list[Any], threads: int) -> None:
    """``fn(item)`` for every item on up to ``threads`` Python threads, the items taken in
    order as threads become free; the first exception is raised after all have run. For
    compiled kernels that release the GIL (docs/architecture.md: not numba's ``prange``,
    whose OpenMP layer breaks a later fork)."""
    with ThreadPoolExecutor(max_workers=max(1, min(threads, len(items)))) as ex:
        for f in [ex.submit(fn, it) for it in items]:
            f.result()

# The fast path (docs/architecture.md, "Where the microseconds go"): the control loop's
# call — float64 vectors — is checked with a few attribute reads (type, dtype, ndim; `out`
# writeable) and handed to the compiled entry points of K.update_fast / K.predict_fast
# for the state's exact types, skipping numba's per-call type dispatch. Those check the
# vectors' lengths and strides themselves (K.NOT_FAST, nothing read or changed: the
# caller then takes the validating path), then run K.update / K.predict_one. Every other
# input takes the validating path, unchanged.
_ND = np.ndarray
_F64 = np.dtype(np.float64)
_C = "c"  # the default conf_form (an identity check on the hot path; any other is checked)
_empty = np.empty
# the fast path's entry points, in this order, and the module global that holds each
_ENTRY_NAMES = ("update_fast", "predict_fast", "predict_one", "predict_plain")
_ENTRY_GLOBALS = ("_update_entry", "_predict_entry", "_one_entry", "_plain_entry")
_ONE: dict[int, Any] = {}  # the entry points compiled so far, by index


def _compiled(i: int) -> Any:
    """The compiled entry point (CPython-callable, no type dispatch) of K.<_ENTRY_NAMES[i]>
    for C-contiguous float64 state, int64 ``lay`` and float64 vectors (of any stride but
    for predict_one), compiled on first use and alone (a first update compiles no
    prediction), and bound to its global in _ENTRY_GLOBALS. Only called with arguments of
    exactly these types (``Network._plain``)."""
    if i not in _ONE:
        from numba import types as T

        a1, a2, a3 = T.float64[::1], T.float64[:, ::1], T.float64[:, :, ::1]
        v = T.float64[:]  # any stride: the fast kernels check it
        state = (a3, a3, a2, a1, T.int64[::1], a1)
        sig = {"update_fast": (*state, v, v, v),
               "predict_fast": (*state, v, T.float64, T.int64, v, a1),
               "predict_one": (*state, a1, T.float64, T.boolean, T.int64, a1, a1),
               "predict_plain": (*state, v, T.float64, v)}[_ENTRY_NAMES[i]]
        _ONE[i] = getattr(K, _ENTRY_NAMES[i]).compile(sig)
        globals()[_ENTRY_GLOBALS[i]] = _ONE[i]
    return _ONE[i]


def _entry_points() -> list[Any]:
    """Every entry point of _ENTRY_NAMES, compiled, in that order (warm-up, benchmarks)."""
    return [_compiled(i) for i in range(len(_ENTRY_NAMES))]


def _first_call(i: int) -> Any:
    """The stub a global of _ENTRY_GLOBALS holds until entry point i is first used."""

    def first(*args: Any) -> int:
        return _compiled(i)(*args)

    return first


# one global read on the hot path: the compiled entry points once first used
_update_entry: Any = _first_call(0)
_predict_entry: Any = _first_call(1)
_one_entry: Any = _first_call(2)
_plain_entry: Any = _first_call(3)


#: predict(conf_form=...): the kernels' confidence code (lwpr.md §7)
CONF_FORMS = {"c": 1, "two_pass": 2}


def conf_code(return_conf: Any, conf_form: Any) -> Any:
    """``return_conf`` as the kernels' code: False (no confidence), True (the C
    library's formula) or 2 (the two-pass form); ValueError on an unknown form."""
    if conf_form == "c" and type(conf_form) is str:
        return return_conf
    if type(conf_form) is not str or conf_form not in CONF_FORMS:
        raise _bad(f"conf_form must be one of {sorted(CONF_FORMS)}, got {conf_form!r}")
    return CONF_FORMS[conf_form] if return_conf else False


def _want(return_conf: Any) -> int:
    """The kernels' code of an internal ``return_conf`` (a truth value, or 2)."""
    return 2 if type(return_conf) is int and return_conf == 2 else 1 if return_conf else 0


def _canonical(*arrays: np.ndarray) -> bool:
    """Every array a writable C-contiguous ndarray of float64 (the last: int64)."""
    *fl, lay = arrays
    return all(type(a) is _ND and a.dtype == _F64 and a.flags.c_contiguous
               and a.flags.writeable for a in fl) and type(lay) is _ND \
        and lay.dtype == np.int64 and lay.flags.c_contiguous


class _Scratch(threading.local):
    """Per-thread scratch of the read-only kernels (prediction, Jacobian): one per
    model and thread, so that predictions from several threads never share
    memory. ``sc`` = (the F array it was sized for, workspace, confidence
    buffer): one attribute read on the hot path; the F reference (not its
    capacity, nor its id, which may be reused) tells that the arrays grew."""

    sc: tuple[Any, Any, Any] = (None, None, None)


class _Writer:
    """``with net._writer:`` — exclusive access for a call that changes the state.

    Holds the model's re-entrant lock and keeps the state version ``_ver`` odd
    while the outermost such call runs, so that a concurrent read-only call
    can tell that it may have seen a half-updated state (and then repeats its
    work under the lock; see :class:`Network`, "Threads")."""

    __slots__ = ("_net",)

    def __init__(self, net: Network) -> None:
        self._net = net

    def __enter__(self) -> None:
        net = self._net
        net._lock.acquire()
        net._depth += 1
        if net._depth == 1:
            net._ver += 1

    def __exit__(self, *exc: object) -> None:
        net = self._net
        net._depth -= 1
        if net._depth == 0:
            net._ver += 1
        net._lock.release()


# ---------------------------------------------------------------------------- fork
# os.fork() copies only the calling thread: a model's lock held by another thread at that
# moment (an update in progress) would stay held for ever in the child, and its state be
# half-updated. Before a fork, the forking thread therefore takes every live model's lock
# (waiting for updates in progress to finish; models in id order, so two forking threads
# cannot deadlock), releases them in the parent afterwards, and gives the child fresh
# locks (and scratch). Applies to os.fork and to multiprocessing's "fork" context.
_LIVE: weakref.WeakSet[Any] = weakref.WeakSet()
_LIVE_LOCK = threading.Lock()
_FORK_HELD: list[Any] = []


def fork_safe(obj: Any) -> None:
    """Track ``obj`` (an object with a re-entrant ``_lock`` and an ``_init_sync()`` that
    makes fresh locks) so that forking never copies its lock held (see above)."""
    with _LIVE_LOCK:
        _LIVE.add(obj)


def _before_fork() -> None:
    _LIVE_LOCK.acquire()
    held = sorted(_LIVE, key=id)
    for obj in held:
        obj._lock.acquire()
    _FORK_HELD[:] = held


def _after_fork_parent() -> None:
    for obj in reversed(_FORK_HELD):
        obj._lock.release()
    _FORK_HELD.clear()
    _LIVE_LOCK.release()


def _after_fork_child() -> None:
    global _LIVE_LOCK
    _LIVE_LOCK = threading.Lock()
    for obj in _FORK_HELD:
        obj._init_sync()
    _FORK_HELD.clear()


if hasattr(os, "register_at_fork"):  # POSIX
    os.register_at_fork(before=_before_fork, after_in_parent=_after_fork_parent,
                        after_in_child=_after_fork_child)


def _as_batch(a: ArrayLike, size: int, name: str) -> np.ndarray:
    """A batch of samples (N, size) as a C-contiguous float64 array: (N,) is taken as
    (N, 1) when size is 1; empty, wrong-shaped or non-finite input → ValueError
    naming ``name`` (and the first bad row)."""
    arr = _as_float_array(a, name)
    if arr.ndim == 1 and size == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2 or arr.shape[1] != size:
        raise _bad(f"{name} must have shape (N, {size}), got {arr.shape}")
    if arr.shape[0] == 0:
        raise _bad(f"{name} is empty (0 samples)")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise _bad(f"{name} contains NaN or inf (first in row {int(np.argmax(bad))})")
    return _kernel_ready(arr)


def _feature_names(X: Any) -> np.ndarray | None:
    """The column names of a table (a pandas DataFrame: string names only), else None."""
    cols = getattr(X, "columns", None)
    if cols is None or isinstance(X, np.ndarray):
        return None
    names = [c for c in cols]
    return np.asarray(names, dtype=object) if all(isinstance(c, str) for c in names) else None


def _kernel_ready(arr: np.ndarray) -> np.ndarray:
    """``arr`` as the kernels are compiled for: C-contiguous, aligned and writable
    float64 (a read-only or strided array would make numba compile, and cache, a new
    specialisation: 8.5 s on the first call). A copy only when needed."""
    if arr.flags.carray:
        return arr
    return np.array(arr, dtype=np.float64, order="C", copy=True)


def _as_float_array(a: ArrayLike, name: str) -> np.ndarray:
    """Convert to a float64 array, raising TypeError on non-numeric data (and ValueError
    on a masked array with masked entries: the kernels would read the values beneath)."""
    if isinstance(a, np.ma.MaskedArray):
        if np.ma.getmaskarray(a).any():
            raise _bad(f"{name} is a masked array with masked entries: fill or drop them "
                       "first (the values beneath the mask would be learned)")
        a = np.ma.getdata(a)
    if isinstance(a, np.ndarray):
        if a.dtype.kind not in "fiub":
            raise TypeError(f"{name} must be numeric, got an array of dtype {a.dtype}")
        return np.asarray(a, dtype=np.float64)
    if isinstance(a, str | bytes):
        raise TypeError(f"{name} must be numeric, got {type(a).__name__}")
    try:
        arr = np.asarray(a)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array: {exc}") from None
    if arr.dtype.kind not in "fiub":
        raise TypeError(f"{name} must be numeric, got data of dtype {arr.dtype}")
    return arr.astype(np.float64)


def _square_param(value: Any, n: int, name: str, positive_definite: bool) -> Array:
    """init_D / init_alpha: a scalar (times I or every element), a vector (diagonal) or n×n."""
    a = _as_float_array(value, name)
    if a.ndim == 0:
        out = np.eye(n) * float(a) if positive_definite else np.full((n, n), float(a))
    elif a.shape == (n,):
        out = np.diag(a) if positive_definite else np.tile(a, (n, 1))
    elif a.shape == (n, n):
        out = a.copy()
    else:
        raise _bad(f"{name} must be a scalar, a vector of {n} or an {n}x{n} matrix; got {a.shape}")
    if not np.all(np.isfinite(out)):
        raise _bad(f"{name} must be finite")
    if positive_definite:
        if not np.allclose(out, out.T):
            raise _bad(f"{name} must be symmetric")
        if np.linalg.eigvalsh(out).min() <= 0:
            raise _bad(f"{name} must be positive definite")
    elif np.any(out <= 0):
        raise _bad(f"{name} must be positive")
    return out


class Network:
    """Base class of LWPR, RFWR and RLWPR (not used directly).

    Parameters are those of ``lwpr.md`` §3 (see the README's parameter guide);
    ``norm_in`` / ``norm_out`` divide inputs / outputs before learning (None:
    ones, or estimated from the data by :meth:`fit` before the first update).

    Threads (the concurrency contract; tested in ``tests/test_faults.py``):

    * Read-only calls — ``predict`` of LWPR/RFWR (any ``lookup``, single
      samples and batches), RLWPR ``predict_one(..., advance=False)``,
      ``jacobian``, ``receptive_fields``, ``rules``, ``save`` and the counts —
      may run from any number of threads at once: each thread has its own
      scratch space, so the results equal those of one thread.
    * Calls that change the state — ``update``, ``partial_fit``, ``fit``,
      ``set_normalisation``, ``set_lookup``, RLWPR ``reset`` /
      ``predict_one`` (advancing) / ``predict_sequence`` / ``learn_sequence``,
      ``from_rules(..., model=)`` — hold the model's lock: they run one at a
      time, in some order.
    * A read-only call that overlaps a state-changing one never sees a
      half-updated model: it detects the overlap (a version counter) and
      repeats its work under the lock, so it returns the prediction of the
      state before or after that update. No combination of calls can crash
      the interpreter (the compiled kernels bound every index they read from
      the state).
    * Running the kernels with the GIL released (``nogil``) is what lets
      predictions of several threads run in parallel.
    """

    _LM: ClassVar[int] = L.LM_PLS
    #: The parameter table (rlwpr._params) this class validates against, and its defaults.
    _PARAMETERS: ClassVar[dict[str, P.Param]] = P.BASE
    _DEFAULTS: ClassVar[dict[str, Any]] = BASE_DEFAULTS
    _INITIAL_CAPACITY: ClassVar[int] = 16

    def __init__(self, n_in: int, n_out: int = 1, **params: Any) -> None:
        if not isinstance(n_in, numbers.Integral) or isinstance(n_in, bool) or n_in < 1:
            raise _bad(f"n_in must be a positive integer, got {n_in!r}")
        if not isinstance(n_out, numbers.Integral) or isinstance(n_out, bool) or n_out < 1:
            raise _bad(f"n_out must be a positive integer, got {n_out!r}")
        P.check_names(self._PARAMETERS, params, type(self).__name__)
        self.n_in = int(n_in)
        self.n_out = int(n_out)
        self._params: dict[str, Any] = {**self._DEFAULTS, **params}
        self._prm = self._build_prm(self._params)
        self._norm_auto = (self._params["norm_in"] is None, self._params["norm_out"] is None)
        self._lay = self._make_layout(self._params["lookup"])
        cap = self._INITIAL_CAPACITY
        self._ws = np.zeros(int(self._lay[L.L_WS]) + 4 * cap)
        stride = int(self._lay[L.L_STRIDE])
        self._F = np.zeros((self.n_out, cap, stride))
        self._G = np.zeros((self.n_out, cap, int(self._lay[L.L_GW])))
        self._S = np.zeros((self.n_out, int(self._lay[L.L_S_NS])))
        self._init_sync()

    def _init_sync(self) -> None:
        """The lock, version counter and per-thread scratch (not pickled)."""
        self._lock = threading.RLock()
        self._depth = 0
        self._ver = 0
        self._writer = _Writer(self)
        self._tls = _Scratch()
        fork_safe(self)
        self._set_plain()

    def _set_plain(self) -> None:
        """``_plain``: update/predict may take the fast path (no robust target, no linear
        part, state arrays of the entry points' types); the vector shapes it checks."""
        self._shx, self._shy = (self.n_in,), (self.n_out,)
        # getattr: also on a state being unpickled (whatever it holds, the fast path is
        # only taken with state arrays of the entry points' exact types)
        arrays = [getattr(self, k, None) for k in ("_F", "_G", "_S", "_prm", "_ws", "_lay")]
        self._canon = _canonical(*arrays)  # the entry points may be called on the state
        self._plain = (not getattr(self, "_robust", 0.0) and getattr(self, "_LW", None) is None
                       and self._canon)

    def _scratch(self, F: Array) -> tuple[Array, Array]:
        """This thread's workspace for kernels on the state arrays whose F is ``F``,
        and its confidence buffer (n_out,)."""
        sc = self._tls.sc
        if sc[0] is not F:
            ws = sc[1]
            if ws is None or ws.shape[0] < int(self._lay[L.L_WS]) + 4 * F.shape[1]:
                ws = np.zeros(int(self._lay[L.L_WS]) + 4 * F.shape[1])
            sc = self._tls.sc = (F, ws, np.zeros(self.n_out))
        return sc[1], sc[2]

    # ------------------------------------------------------------------ parameters
    def _order(self) -> int:
        return 0

    def _build_prm(self, p: Mapping[str, Any]) -> Array:
        """Validate the parameters and pack them for the kernels."""
        n, n_out = self.n_in, self.n_out
        prm = np.zeros(L.prm_size(n, n_out))

        v = P.check(self._PARAMETERS, p)  # types and ranges (rlwpr._params)
        prm[L.P_LOOKUP] = _LOOKUPS[v["lookup"]]
        prm[L.P_NB_MARGIN] = v["neighbour_margin"]
        prm[L.P_KERNEL] = _KERNELS[v["kernel"]]
        prm[L.P_PRUNE_MODE] = _PRUNE_RULES[v["prune_rule"]]
        prm[L.P_DIAG] = v["diag_only"]
        prm[L.P_UPDATE_D] = v["update_D"]
        prm[L.P_META] = v["meta"]
        prm[L.P_ADD_PROJ] = v["add_projections"]
        prm[L.P_TMPL_NREG] = v["template_projections"]
        prm[L.P_META_RATE] = v["meta_rate"]
        prm[L.P_PENALTY] = v["penalty"]
        prm[L.P_W_GEN] = v["w_gen"]
        prm[L.P_W_PRUNE] = v["w_prune"]
        prm[L.P_ADD_THRESHOLD] = v["add_threshold"]
        prm[L.P_INIT_LAMBDA] = v["init_lambda"]
        prm[L.P_FINAL_LAMBDA] = v["final_lambda"]
        prm[L.P_TAU_LAMBDA] = v["tau_lambda"]
        prm[L.P_INIT_S2] = v["init_S2"]
        prm[L.P_W_CUTOFF] = v["w_cutoff"]
        prm[L.P_MAX_RFS] = 0.0 if v["max_rfs"] is None else float(v["max_rfs"])
        self._robust = 0.0 if v["robust"] is None else v["robust"]
        D = _square_param(p["init_D"], n, "init_D", True)
        if p["diag_only"] and not np.allclose(D, np.diag(np.diag(D))):
            raise _bad("init_D must be diagonal when diag_only=True")
        if np.diag(D).max() > K.M_MAX ** 2:  # |M| <= M_MAX is kept by learning and loading
            raise _bad(f"init_D must be at most {K.M_MAX ** 2:g} on its diagonal (RFs no "
                       f"narrower than 1/M_MAX = {1 / K.M_MAX:g} normalised units), got "
                       f"{np.diag(D).max():g}")
        M = np.linalg.cholesky(D).T  # upper triangular, D = MᵀM
        alpha = _square_param(p["init_alpha"], n, "init_alpha", False)
        prm[L.prm_slice("init_d", n, n_out)] = D.ravel()
        prm[L.prm_slice("init_m", n, n_out)] = M.ravel()
        prm[L.prm_slice("init_alpha", n, n_out)] = alpha.ravel()
        prm[L.prm_slice("norm_in", n, n_out)] = self._norm(p["norm_in"], n, "norm_in")
        prm[L.prm_slice("norm_out", n, n_out)] = self._norm(p["norm_out"], n_out, "norm_out")
        self._extra_prm(prm, v)
        return prm

    def _extra_prm(self, prm: Array, v: Mapping[str, Any]) -> None:
        """Hook for subclasses: pack their own parameters ``v`` (checked against the
        class's table) into ``prm``."""

    @staticmethod
    def _norm(v: Any, size: int, name: str) -> Array:
        if v is None:
            return np.ones(size)
        a = _as_float_array(v, name)
        a = np.broadcast_to(a, (size,)).copy() if a.ndim == 0 else a
        if a.shape != (size,):
            raise _bad(f"{name} must have {size} elements, got shape {a.shape}")
        if not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise _bad(f"{name} must be finite and positive")
        return a

    @property
    def params(self) -> dict[str, Any]:
        """The parameters as given (a copy); norm_in/norm_out as currently in use."""
        d = dict(self._params)
        d["norm_in"], d["norm_out"] = self.norm_in.tolist(), self.norm_out.tolist()
        return d

    @property
    def norm_in(self) -> Array:
        """Input normalisation (n_in,): inputs are divided by it before learning."""
        return self._prm[L.prm_slice("norm_in", self.n_in, self.n_out)].copy()

    @property
    def norm_out(self) -> Array:
        """Output normalisation (n_out,)."""
        return self._prm[L.prm_slice("norm_out", self.n_in, self.n_out)].copy()

    def set_normalisation(self, norm_in: ArrayLike | None = None,
                          norm_out: ArrayLike | None = None) -> None:
        """Set norm_in / norm_out; only allowed before the first update."""
        # validate both before writing either: a failing call changes nothing
        ni = None if norm_in is None else self._norm(norm_in, self.n_in, "norm_in")
        no = None if norm_out is None else self._norm(norm_out, self.n_out, "norm_out")
        with self._writer:
            if self.n_data > 0 or any(self.num_rfs):
                raise _bad("normalisation can only be changed before the first update "
                           "(or RF seeded from rules)")
            if ni is not None:
                self._prm[L.prm_slice("norm_in", self.n_in, self.n_out)] = ni
                self._params["norm_in"] = ni.tolist()
                self._norm_auto = (False, self._norm_auto[1])
            if no is not None:
                self._prm[L.prm_slice("norm_out", self.n_in, self.n_out)] = no
                self._params["norm_out"] = no.tolist()
                self._norm_auto = (self._norm_auto[0], False)

    # ------------------------------------------------------------------ validation
    def _vec(self, a: ArrayLike, size: int, name: str) -> Array:
        """One sample as a float64 vector of `size` (finiteness is checked by the kernel)."""
        if type(a) is np.ndarray and a.dtype == np.float64 and a.shape == (size,) \
                and a.flags.carray:
            return a
        arr = _as_float_array(a, name)
        if arr.ndim == 0 and size == 1:
            arr = arr.reshape(1)
        if arr.shape != (size,):
            raise _bad(f"{name} must have shape ({size},), got {arr.shape}")
        return _kernel_ready(arr)

    def _batch(self, a: ArrayLike, size: int, name: str) -> Array:
        return _as_batch(a, size, name)

    def _raise_status(self, status: int) -> None:
        if status == K.BAD_X:
            raise _bad("x contains NaN or inf; the model was not changed")
        if status == K.BAD_Y:
            raise _bad("y contains NaN or inf; the model was not changed")
        if status == K.BIG_X:
            raise _bad(f"x is too large: |x / norm_in| must be <= {K.VALUE_MAX:g} (a value "
                       "that large would overflow the learning statistics; check norm_in); "
                       "the model was not changed")
        if status == K.BIG_Y:
            raise _bad(f"y is too large: |y / norm_out| must be <= {K.VALUE_MAX:g} (a value "
                       "that large would overflow the learning statistics; check norm_out); "
                       "the model was not changed")

    def _check_range(self, X: Array, Y: Array, norm_in: Array, norm_out: Array) -> None:
        """Refuse a batch with a normalised value beyond the kernels' VALUE_MAX (before
        any of it is learned, so that a failing call changes nothing)."""
        for A, nrm, name in ((X, norm_in, "X"), (Y, norm_out, "Y")):
            big = ~(np.abs(A / nrm) <= K.VALUE_MAX).all(axis=1)
            if big.any():
                which = "norm_in" if name == "X" else "norm_out"
                raise _bad(f"{name} is too large in row {int(np.argmax(big))}: |{name} / "
                           f"{which}| must be <= {K.VALUE_MAX:g} (check {which}); the model "
                           "was not changed")

    def _make_layout(self, lookup: str) -> np.ndarray:
        nb = int(self._params["max_neighbours"]) if lookup == "neighbours" else 0
        return L.make_layout(self.n_in, self.n_out, self._order(), self._LM, nb)

    def set_lookup(self, lookup: str) -> None:
        """Switch between the full scan ("full") and neighbour search ("neighbours",
        rlwpr.md §4); switching to neighbours builds every RF's list (O(K²·n))."""
        lookup = P.BASE["lookup"].constraint.check("lookup", lookup)
        with self._writer:
            if lookup == self._params["lookup"]:
                return
            n2 = 2 * self.n_in
            lay = self._make_layout(lookup)
            G = np.zeros((self.n_out, self.capacity, int(lay[L.L_GW])))
            G[:, :, :n2] = self._G[:, :, :n2]
            self._G, self._lay = G, lay
            self._prm[L.P_LOOKUP] = _LOOKUPS[lookup]
            self._params["lookup"] = lookup
            if lookup == "neighbours":
                K.rebuild_neighbours(self._F, self._G, self._S, self._prm, self._lay)

    def set_init_S2(self, init_S2: float) -> None:
        """Change ``init_S2`` of a trained network: the value the sum Σ w s² of a new
        PLS projection starts from (``lwpr.md`` §4-5), for RFs and projections created
        from now on; the projections that exist keep their statistics.

        It is a ridge prior on each projection's regression coefficient,
        β = Σ w s y / (λⁿ·init_S2 + Σ w s²), in normalised units: 1 weighs like one
        sample of unit spread and is negligible once an RF has seen many. On-line
        adaptation along one repeated path (feedback error learning, ``rlwpr.md`` §5)
        needs it: an RF created there sees a short stretch of the path only, whose
        inputs hardly vary, and with the default 1e-10 its slopes are the ratio of
        two tiny numbers. Validated as in the constructor and saved with the model.
        """
        p = {**self._params, "init_S2": init_S2}
        self._build_prm(p)  # validates (ValueError naming init_S2), changes nothing
        with self._writer:
            self._params["init_S2"] = p["init_S2"]
            self._prm[L.P_INIT_S2] = float(p["init_S2"])

    # ------------------------------------------------------------------ capacity
    @property
    def capacity(self) -> int:
        """Allocated RF slots per output (grows by doubling)."""
        return self._F.shape[1]

    def _grow(self, cap: int | None = None) -> None:
        """Reallocate the RF arrays with room for ``cap`` RFs per output (default: twice
        the present capacity), keeping the RFs; one allocation and one copy."""
        old = self.capacity
        cap = 2 * old if cap is None else cap
        F = np.zeros((self.n_out, cap, self._F.shape[2]))
        G = np.zeros((self.n_out, cap, self._G.shape[2]))
        F[:, :old] = self._F
        G[:, :old] = self._G
        self._F, self._G = F, G
        # scratch incl. four capacity-sized lists (indices, activations, search queue,
        # visit stamps)
        self._ws = np.zeros(int(self._lay[L.L_WS]) + 4 * cap)

    def _ensure_capacity(self, count: int) -> None:
        """Grow until an output with ``count`` RFs has room for one more: the capacity
        doubled as often as needed, reached in one reallocation (a model loaded with K
        RFs per output allocates its arrays once, not log2(K) times)."""
        cap = self.capacity
        if count < cap:
            return
        while count >= cap:
            cap *= 2
        self._grow(cap)

    # ------------------------------------------------------------------ learning
    def update(self, x: ArrayLike, y: ArrayLike, out: Array | None = None) -> Array:
        """Learn one sample; returns the prediction made while learning (lwpr.md §4e).

        x: (n_in,), y: (n_out,) (a scalar when n_out == 1), in user units.
        out: optional float64 array (n_out,) to write the prediction into (and
        return) instead of a new array — a control loop then allocates nothing.
        Raises ValueError/TypeError on bad input, leaving the model unchanged.
        """
        if (self._plain and type(x) is _ND and type(y) is _ND and x.ndim == 1 and y.ndim == 1
                and (x.dtype is _F64 or x.dtype == _F64) and (y.dtype is _F64 or y.dtype == _F64)):
            # the fast path: lengths and strides (K.NOT_FAST), finiteness and range are the
            # kernel's checks; the writer protocol of _Writer, inlined
            if out is None:
                buf = _empty(self._shy)
            elif (type(out) is _ND and out.ndim == 1 and (out.dtype is _F64 or out.dtype == _F64)
                  and out.flags.writeable):
                buf = out
            else:
                return self._update(x, y, out)
            lock = self._lock
            lock.acquire()
            self._ver += 1
            try:
                r = _update_entry(self._F, self._G, self._S, self._prm, self._lay, self._ws,
                                  x, y, buf)
                if r > 0:  # an output's RF count reached the capacity
                    self._ensure_capacity(r)
            finally:
                self._ver += 1
                lock.release()
            if r >= 0:
                return buf
            if r == K.NOT_FAST:
                return self._update(x, y, out)
            self._raise_status(r)
        return self._update(x, y, out)

    def _update(self, x: ArrayLike, y: ArrayLike, out: Array | None) -> Array:
        """update() for any input: validated and converted first."""
        xv = self._vec(x, self.n_in, "x")
        yv = self._vec(y, self.n_out, "y")
        buf = np.empty(self.n_out) if out is None else self._check_out(out)
        return self._learn_one(K.update, xv, yv, buf)

    def _learn_one(self, ku: Any, x: Array, y: Array, buf: Array) -> Array:
        """K.update (``ku``: its dispatcher or entry point) of validated vectors under the
        writer protocol of _Writer (inlined: the hot path); raises on a refused sample."""
        with self._lock:
            self._ver += 1
            try:
                if self._robust:
                    y = self._robust_target(x, y)
                r = ku(self._F, self._G, self._S, self._prm, self._lay, self._ws, x, y, buf)
                if r >= self._F.shape[1]:
                    self._ensure_capacity(r)
            finally:
                self._ver += 1
        if r < 0:
            self._raise_status(r)
        return buf

    def _robust_target(self, x: Array, y: Array) -> Array:
        """Robust mode (``robust=c``): the target limited to ŷ(x) ± c·s(x), with s the
        model's one-sigma confidence at x (lwpr.md §7), or norm_out where no
        trustworthy RF is active (a new model). Bounds one sample's influence on
        every statistic; NaN/inf and range checks are left to the update."""
        if not (np.isfinite(x).all() and np.isfinite(y).all()):
            return y
        yh = np.empty(self.n_out)
        conf = np.empty(self.n_out)
        K.predict_one(self._F, self._G, self._S, self._prm, self._lay, self._ws, x,
                      float(self._prm[L.P_W_CUTOFF]), False, 1, yh, conf)
        scale = np.where(np.isfinite(conf) & (conf > 0), conf, self.norm_out)
        c = self._robust
        return np.clip(y, yh - c * scale, yh + c * scale)

    def _check_out(self, out: Any) -> Array:
        if type(out) is not np.ndarray or out.dtype != np.float64:
            raise TypeError(f"out must be a float64 numpy array, got {type(out).__name__}"
                            + (f" of dtype {out.dtype}" if isinstance(out, np.ndarray) else ""))
        if out.shape != (self.n_out,) or not out.flags.c_contiguous or not out.flags.writeable:
            raise _bad(f"out must be a writable contiguous array of shape ({self.n_out},), "
                       f"got shape {out.shape}")
        return out

    def _estimate_norms(self, X: Array, Y: Array) -> None:
        """Before the first update, set auto norms to the data's standard deviations.

        Checks first (an overflowing standard deviation, a batch whose normalised
        values exceed the kernels' VALUE_MAX) and raises ValueError having
        changed nothing."""
        with self._writer:
            ni, no = self.norm_in, self.norm_out
            fresh = self.n_data == 0 and not any(self.num_rfs)
            if fresh:
                auto_in, auto_out = self._norm_auto
                spread = self._robust_spread if self._robust else self._spread
                if auto_in:
                    ni = spread(X)
                if auto_out:
                    no = spread(Y)
                for v, name in ((ni, "X"), (no, "Y")):
                    if not np.isfinite(v).all():
                        raise _bad(f"the standard deviation of {name} overflows (values of "
                                   "1e154 or more): scale the data or give norm_in/norm_out")
            self._check_range(X, Y, ni, no)
            if fresh:
                self._prm[L.prm_slice("norm_in", self.n_in, self.n_out)] = ni
                self._prm[L.prm_slice("norm_out", self.n_in, self.n_out)] = no

    @staticmethod
    def _spread(A: Array) -> Array:
        """Standard deviation per column; 1 for a column that is constant to rounding (its
        spread at most 1e-12 of its magnitude: relative, so that data of any scale, even
        × 1e-13, is normalised by its own spread)."""
        with np.errstate(over="ignore", invalid="ignore"):
            s = A.std(axis=0)
            scale = np.abs(A).max(axis=0)
        return np.where((s > 0) & (s > 1e-12 * scale), s, 1.0)

    @staticmethod
    def _robust_spread(A: Array) -> Array:
        """Robust mode's auto normalisation: 1.4826 × the median absolute deviation
        (the standard deviation for normal data, unmoved by a few outliers)."""
        with np.errstate(over="ignore", invalid="ignore"):
            mad = 1.4826 * np.median(np.abs(A - np.median(A, axis=0)), axis=0)
        with np.errstate(over="ignore", invalid="ignore"):
            scale = np.abs(A).max(axis=0)
        return np.where((mad > 0) & (mad > 1e-12 * scale), mad, Network._spread(A))

    def partial_fit(self, X: ArrayLike, Y: ArrayLike) -> Array:
        """Learn from the rows of (X, Y) once each, in the given order; returns the
        predictions made while learning (N, n_out). (Recurrent models: the rows
        continue the current trajectory.)"""
        Xv = self._batch(X, self.n_in, "X")
        Yv = self._batch(Y, self.n_out, "Y")
        if Xv.shape[0] != Yv.shape[0]:
            raise _bad(f"X and Y have different numbers of samples ({Xv.shape[0]} != "
                       f"{Yv.shape[0]})")
        with self._writer:
            self._check_range(Xv, Yv, self.norm_in, self.norm_out)
            return self._learn_batch(Xv, Yv)

    def _learn_batch(self, X: Array, Y: Array) -> Array:
        """Update with every row of X, Y in order (validated, range-checked; the
        caller holds the writer lock); returns the predictions."""
        out = np.empty((X.shape[0], self.n_out))
        if self._robust:  # one sample at a time: each target is limited by the model so far
            for i in range(X.shape[0]):
                y = self._robust_target(X[i], Y[i])
                r = K.update(self._F, self._G, self._S, self._prm, self._lay, self._ws, X[i],
                             y, out[i])
                if r >= self.capacity:
                    self._ensure_capacity(r)
            return out
        if self._learn_outputs(X, Y, out):
            return out
        i = 0
        while i < X.shape[0]:
            i = K.update_batch(self._F, self._G, self._S, self._prm, self._lay, self._ws,
                               X, Y, i, out, self.capacity, -1)
            self._ensure_capacity(int(self._S[:, L.S_NUM_RFS].max()))
        return out

    def _learn_outputs(self, X: Array, Y: Array, out: Array) -> bool:
        """:meth:`_learn_batch` with the outputs in parallel threads (``_output_threads``:
        numba's thread count, for enough work): each output's rows are K.update_batch of
        that output alone, with a workspace of its own; the state and ``out`` are the
        serial loop's bit for bit. Python threads, not a numba ``prange`` (see
        ``run_in_threads``). False, having done nothing, when the outputs stay in this
        thread. Interrupted, the outputs may have learned different numbers of rows."""
        N = X.shape[0]
        threads = self._output_threads(N)
        if not threads:
            return False
        pos = np.zeros(self.n_out, dtype=np.int64)
        self._outputs_in_threads(
            lambda state, ws, j, i, cap: K.update_batch(*state, ws, X, Y, i, out, cap, j),
            pos, N, threads)
        return True

    def _outputs_in_threads(self, step: Any, pos: Array, end: int, threads: int) -> None:
        """Run every output j with ``pos[j] < end`` in its own Python thread (``threads`` at
        a time, the one with the most RFs first): ``pos[j] = step(state, ws, j, pos[j],
        cap)``, ``state`` the arrays (F, G, S, prm, lay), ``ws`` a workspace of output j's
        own, and the step returning early when output j's RF count reaches ``cap``; the
        arrays then grow, and the outputs left go on, until every one is at ``end``. The
        caller holds the writer lock; the steps must read no other output's state."""
        while (pos < end).any():
            cap = self.capacity
            state = (self._F, self._G, self._S, self._prm, self._lay)
            wss = np.zeros((self.n_out, self._ws.shape[0]))

            def run(j: int, state: tuple = state, wss: Array = wss, cap: int = cap) -> None:
                pos[j] = step(state, wss[j], j, int(pos[j]), cap)

            try:
                run_in_threads(run, self._largest_first(j for j in range(self.n_out)
                                                        if pos[j] < end), threads)
            finally:  # also when interrupted: no output is left at a full capacity
                self._ensure_capacity(int(self._S[:, L.S_NUM_RFS].max()))

    @staticmethod
    def _rng(seed: Any) -> np.random.Generator:
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral)
                                 or seed < 0):
            raise TypeError(f"seed must be None or a non-negative integer, got {seed!r}")
        return np.random.default_rng(seed)

    @staticmethod
    def _check_epochs(epochs: Any) -> int:
        if isinstance(epochs, bool) or not isinstance(epochs, numbers.Integral) or epochs < 1:
            raise _bad(f"epochs must be a positive integer, got {epochs!r}")
        return int(epochs)

    def fit(self, X: ArrayLike, Y: ArrayLike, epochs: int = 1, shuffle: bool = True,
            seed: int | None = 0) -> Network:
        """Learn from a data set: ``epochs`` passes, each in a seeded random order.

        Before the first update, norm_in / norm_out left as None are set to the
        data's standard deviations. Returns self.
        """
        Xv = self._batch(X, self.n_in, "X")
        Yv = self._batch(Y, self.n_out, "Y")
        if Xv.shape[0] != Yv.shape[0]:
            raise _bad(f"X and Y have different numbers of samples ({Xv.shape[0]} != "
                       f"{Yv.shape[0]})")
        epochs = self._check_epochs(epochs)
        rng = self._rng(seed)
        names = _feature_names(X)
        with self._writer:
            self._estimate_norms(Xv, Yv)
            if names is not None or self.n_data == 0:  # as scikit-learn: from the first fit
                self.feature_names_in_ = names
            for _ in range(epochs):
                if shuffle:
                    idx = rng.permutation(Xv.shape[0])
                    self._learn_batch(Xv[idx], Yv[idx])
                else:
                    self._learn_batch(Xv, Yv)
        return self

    # ------------------------------------------------------------------ prediction
    def predict(self, X: ArrayLike, cutoff: float = 0.001, return_conf: bool = False,
                out: Array | None = None, conf_form: str = "c"
                ) -> Array | tuple[Array, Array]:
        """Predict one sample (X of shape (n_in,) → (n_out,)) or a batch ((N, n_in) → (N, n_out)).

        cutoff: RFs with activation w <= cutoff are left out (lwpr.md §1); with 0,
        every RF whose w is a normal double (q < 1416.79) takes part, as in the C
        library.
        return_conf: also return the one-sigma confidence of lwpr.md §7
        (inf where no trustworthy RF is active). It is the C library's one-pass
        formula, sqrt(Σw s² + Σw ŷ_k² − (Σw) ŷ²)/Σw: on noise-free targets, where
        the RFs agree, the difference of the last two sums is rounding noise.
        conf_form: "c" (default) that formula, bit for bit; "two_pass" the same
        quantity as sqrt(Σw s² + Σw (ŷ_k − ŷ)²)/Σw, the spread summed after ŷ is
        known (no cancellation: the true small value on noise-free targets).
        out: for one sample, a float64 array (n_out,) to write the prediction into.
        """
        if conf_form is not _C:
            return_conf = conf_code(return_conf, conf_form)
        if self._plain:  # straight to the fast path (no subclass hook to pass through)
            if (return_conf is False and type(X) is _ND and X.ndim == 1 and X.dtype is _F64
                    and type(cutoff) is float):
                # the control loop's call, inlined: as _predict's fast path
                if out is None:
                    buf = _empty(self._shy)
                elif (type(out) is _ND and out.ndim == 1 and out.dtype is _F64
                      and out.flags.writeable):
                    buf = out
                else:
                    return _network_predict(self, X, cutoff, False, False, out)
                # _read_one written out (one method call less per sample: ~5 %)
                v = self._ver
                F = self._F
                sc = self._tls.sc
                if sc[0] is not F:  # this thread's first call on these arrays: its scratch
                    self._scratch(F)
                    sc = self._tls.sc
                if not (
                        _plain_entry(F, self._G, self._S, self._prm, self._lay, sc[1], X,
                                     cutoff, buf) or v & 1 or self._ver != v):
                    return buf
            return _network_predict(self, X, cutoff, return_conf, False, out)
        return self._predict(X, cutoff, return_conf, advance=False, out=out)

    def _check_cutoff(self, cutoff: float) -> float:
        if isinstance(cutoff, bool) or not isinstance(cutoff, numbers.Real) \
                or not (0.0 <= cutoff < 1.0):
            raise _bad(f"cutoff must be a number in [0, 1), got {cutoff!r}")
        return float(cutoff)

    def _predict(self, X: ArrayLike, cutoff: float, return_conf: bool, advance: bool,
                 out: Array | None = None):
        if (self._plain and type(X) is _ND and X.ndim == 1 and (X.dtype is _F64 or X.dtype == _F64)
                and type(cutoff) is float and (return_conf is False or return_conf is True)):
            # the fast path: one float64 sample; its length and stride, the cut-off's range
            # (K.NOT_FAST) and finiteness are the kernel's checks
            if out is None:
                buf = _empty(self._shy)
            elif (type(out) is _ND and out.ndim == 1 and (out.dtype is _F64 or out.dtype == _F64)
                  and out.flags.writeable):
                buf = out
            else:
                buf = self._check_out(out)  # raises
            if not advance:
                conf = self._read_one(X, cutoff, return_conf, buf)
                if conf is not None:
                    return (buf, conf.copy()) if return_conf else buf
                # K.NOT_FAST, a refused sample or an overlapping update: as below
            if out is not None:
                buf = self._check_out(out)  # a bad length or stride raises here
            want = _want(return_conf)
            if X.flags.c_contiguous and X.shape == self._shx and 0.0 <= cutoff < 1.0:
                kp = _one_entry  # the exact types of its entry point
            else:
                cutoff = self._check_cutoff(cutoff)
                X = self._vec(X, self.n_in, "x")
                kp = K.predict_one
        else:
            if not (type(X) is np.ndarray and X.dtype == np.float64
                    and X.shape == (self.n_in,) and type(cutoff) is float
                    and 0.0 <= cutoff < 1.0 and X.flags.carray):
                # (carray: a read-only or strided sample is copied by _vec; passed as it is
                # it would make numba compile a new specialisation, 8.5 s)
                cutoff = self._check_cutoff(cutoff)
                self._check_feature_names(X)
                arr = _as_float_array(X, "X")
                if arr.ndim > 1:
                    if out is not None:
                        raise _bad("out= is for a single sample; a batch returns a new array")
                    return self._predict_batch(arr, cutoff, return_conf, advance)
                X = self._vec(arr, self.n_in, "x")
            buf = np.empty(self.n_out) if out is None else self._check_out(out)
            kp = K.predict_one
            want = _want(return_conf)
        if advance:  # moves a recurrent model's time: a state change
            with self._writer:
                conf = np.empty(self.n_out)
                r = kp(self._F, self._G, self._S, self._prm, self._lay, self._ws, X, cutoff,
                       True, want, buf, conf)
        else:  # read-only: this thread's scratch, repeated under the lock if an update
            # overlapped (or to get the status of a refused sample)
            r = 0
            conf = self._read_one(X, cutoff, want, buf) if self._canon else None
            if conf is None:
                with self._lock:
                    ws, conf = self._scratch(self._F)
                    r = kp(self._F, self._G, self._S, self._prm, self._lay, ws, X, cutoff, False,
                           want, buf, conf)
        if r < 0:
            self._raise_status(r)
        return (buf, conf.copy()) if want else buf

    def _read_one(self, X: Array, cutoff: float, want: int, buf: Array) -> Array | None:
        """The read-only fast call (K.predict_fast) on this thread's scratch: its
        confidence buffer, or None when the call is to be made the validating way
        (K.NOT_FAST, a refused sample, or an update overlapped: see _predict)."""
        v = self._ver
        F = self._F
        sc = self._tls.sc
        if sc[0] is not F:
            self._scratch(F)
            sc = self._tls.sc
        if _predict_entry(F, self._G, self._S, self._prm, self._lay, sc[1], X, cutoff, want,
                          buf, sc[2]) or v & 1 or self._ver != v:
            return None
        return sc[2]

    def _check_feature_names(self, X: Any) -> None:
        """A table (pandas DataFrame) whose column names differ from those ``fit`` saw —
        e.g. the same columns reordered — is refused (positional results would be
        wrong without a sign), as scikit-learn does."""
        want = getattr(self, "feature_names_in_", None)
        if want is None:
            return
        got = _feature_names(X)
        if got is not None and list(got) != list(want):
            raise _bad(f"the feature names of X, {list(got)}, differ from those seen by fit, "
                       f"{list(want)} (same names, same order)")

    def _predict_batch(self, arr: np.ndarray, cut: float, return_conf: bool, advance: bool):
        Xv = self._batch(arr, self.n_in, "X")
        out = np.empty((Xv.shape[0], self.n_out))
        conf = np.empty((Xv.shape[0], self.n_out))
        want = _want(return_conf)
        if advance:
            with self._writer:
                if not (want == 0 and self._advance_outputs(Xv, cut, out)):
                    K.predict_batch(self._F, self._G, self._S, self._prm, self._lay, self._ws,
                                    Xv, cut, True, want, out, conf)
            return (out, conf) if return_conf else out
        v = self._ver
        self._predict_rows(Xv, cut, want, out, conf)
        if v & 1 or self._ver != v:  # an update overlapped: repeat under the lock
            with self._lock:
                self._predict_rows(Xv, cut, want, out, conf)
        return (out, conf) if return_conf else out

    def _advance_outputs(self, Xv: Array, cut: float, out: Array) -> bool:
        """A recurrent trajectory's prediction (``advance``, no confidence) with the outputs
        in parallel threads (K.predict_rows_output per output, each with its own workspace;
        the kernel releases the GIL): the one-thread result and state bit for bit, each
        output's steps reading no other output's state. False, having done nothing, with
        one output or one numba thread, or less work than ``OUTPUT_THREADS_MIN_WORK``.
        Called under the writer lock."""
        threads = self._output_threads(Xv.shape[0])
        if not threads:
            return False
        state = (self._F, self._G, self._S, self._prm, self._lay)

        def run(j: int) -> None:
            K.predict_rows_output(*state, self._ws.copy(), Xv, cut, out, j)

        run_in_threads(run, self._largest_first(range(self.n_out)), threads)
        return True

    def _output_threads(self, steps: int) -> int:
        """How many threads a call of ``steps`` steps per output may run its outputs on
        (0: run it in this thread): numba's thread count (``NUMBA_NUM_THREADS``,
        ``numba.set_num_threads``), at most one per output, and 0 below
        ``OUTPUT_THREADS_MIN_WORK`` (steps × the RFs of all outputs, counting at least
        ``10 · n_out``: a fresh network's first epoch creates its RFs as it goes, and
        with threads a 28,000-row first epoch of an 18-input, 6-output LWPR took
        4.5-7.9 s against 9.9-17.7 s)."""
        threads = min(numba.get_num_threads(), self.n_out)
        work = steps * max(int(self._S[:, L.S_NUM_RFS].sum()), 10 * self.n_out)
        return threads if threads >= 2 and work >= OUTPUT_THREADS_MIN_WORK else 0

    def _largest_first(self, outputs: Any) -> list[int]:
        """The outputs, the one with the most RFs (the longest to run) first: handed to
        threads in this order as they become free."""
        return sorted(outputs, key=lambda j: -self._S[j, L.S_NUM_RFS])

    def _predict_rows(self, Xv: Array, cut: float, want: int, out: Array, conf: Array) -> None:
        """Read-only rows of a batch (K.predict_batch). A batch of ``ROWS_PER_THREAD`` rows
        per thread or more is split into consecutive chunks, one per Python thread (up to
        ``numba.get_num_threads()``, each with its own workspace; the kernel releases the
        GIL), with the result of one call bit for bit. Python threads rather than a numba
        ``prange``: with numba's OpenMP layer a parallel kernel makes any later fork() of
        the process abort the child as soon as the child runs one too."""
        F, G, S, prm, lay = self._F, self._G, self._S, self._prm, self._lay
        ws, _ = self._scratch(F)
        N = Xv.shape[0]
        T = min(numba.get_num_threads(), N // ROWS_PER_THREAD)
        if T < 2:
            K.predict_batch(F, G, S, prm, lay, ws, Xv, cut, False, want, out, conf)
            return
        cuts = [N * c // T for c in range(T + 1)]

        def rows(c: int) -> None:
            a, b = cuts[c], cuts[c + 1]
            K.predict_batch(F, G, S, prm, lay, ws if c == 0 else ws.copy(), Xv[a:b], cut,
                            False, want, out[a:b], conf[a:b])

        run_in_threads(rows, list(range(T)), T)

    def jacobian(self, x: ArrayLike, cutoff: float = 0.001) -> Array:
        """∂ŷ/∂x at one input: (n_out, n_in), user units, from the local linear
        models and the derivative of their weights (the recurrent part, if any,
        is held fixed)."""
        cut = self._check_cutoff(cutoff)
        xv = self._vec(x, self.n_in, "x")
        out = np.empty((self.n_out, self.n_in))
        v = self._ver
        F = self._F
        ws, _ = self._scratch(F)
        r = K.jacobian(F, self._G, self._S, self._prm, self._lay, ws, xv, cut, out)
        if v & 1 or self._ver != v:
            with self._lock:
                ws, _ = self._scratch(self._F)
                r = K.jacobian(self._F, self._G, self._S, self._prm, self._lay, ws, xv, cut, out)
        if r < 0:
            self._raise_status(r)
        return out

    # ------------------------------------------------------------------ counts and RFs
    @property
    def num_rfs(self) -> list[int]:
        """Number of receptive fields of each output."""
        return [int(v) for v in self._S[:, L.S_NUM_RFS]]

    @property
    def n_pruned(self) -> list[int]:
        """Number of receptive fields pruned so far, per output."""
        return [int(v) for v in self._S[:, L.S_N_PRUNED]]

    @property
    def n_data(self) -> int:
        """Number of training samples seen (updates)."""
        return int(self._S[0, L.S_N_UPDATES])

    def _field(self, j: int, slot: int, size: int) -> Array:
        o = int(self._lay[slot])
        k = self.num_rfs[j]
        return self._F[j, :k, o:o + size].copy()

    def receptive_fields(self, output: int = 0) -> dict[str, Array]:
        """Every RF's parameters of one output, as copies.

        In user units: ``centre`` (K, n), ``D`` (K, n, n; w = exp(-½(x−c)ᵀD(x−c))
        for x in user units), ``slope`` (K, n) and ``intercept`` (K,) of the local
        linear model ŷ_k(x) = intercept + slopeᵀx (lwpr.md §7; for RLWPR this is the
        part without recurrence), ``beta0`` (K,), ``mean_x`` (K, n).
        In normalised units (inputs / norm_in, outputs / norm_out): ``M``, ``alpha``,
        ``U``, ``P`` (K, R, n: projections), ``beta`` (K, R), ``D_normalised``.
        Statistics: ``n_reg`` (K,), ``n_data`` (K,), ``n_seen`` (K,), ``sum_w``,
        ``sum_e_cv2``, ``sum_e2``, ``trustworthy`` (bool), ``w`` (last activation).
        """
        j = self._check_output(output)
        with self._lock:
            return self._receptive_fields(j)

    def _receptive_fields(self, j: int) -> dict[str, Array]:
        n, k = self.n_in, self.num_rfs[j]
        ni, no = self.norm_in, self.norm_out[j]
        F = self._F[j, :k]
        G = self._G[j, :k]
        Dn = self._field(j, L.L_DD, n * n).reshape(k, n, n)
        slope = np.zeros((k, n))
        icpt = np.zeros(k)
        if k:
            K.local_slopes(self._F[j:j + 1, :k], self._G[j:j + 1, :k], self._lay, 0, slope, icpt)
        rfs: dict[str, Array] = {
            "centre": G[:, :n] * ni,
            "D": Dn / np.outer(ni, ni),
            "D_normalised": Dn,
            "M": self._field(j, L.L_MM, n * n).reshape(k, n, n),
            "alpha": self._field(j, L.L_ALPHA, n * n).reshape(k, n, n),
            "slope": slope * no / ni,
            "intercept": icpt * no,
            "beta0": F[:, L.F_BETA0] * no,
            "mean_x": self._field(j, L.L_MEAN_X, n) * ni,
            "var_x": self._field(j, L.L_VAR_X, n) * ni ** 2,
            "n_reg": F[:, L.F_NREG].astype(int),
            "n_data": self._field(j, L.L_N_DATA, n)[:, 0],
            "n_seen": F[:, L.F_NSEEN].copy(),
            "sum_w": self._field(j, L.L_SUM_W, n)[:, 0],
            "sum_e_cv2": self._field(j, L.L_SUM_ECV2, n).copy(),
            "sum_e2": F[:, L.F_SUM_E2].copy(),
            "trustworthy": F[:, L.F_TRUST] != 0.0,
            "w": F[:, L.F_W].copy(),
        }
        self._extra_fields(j, rfs)
        return rfs

    def _extra_fields(self, j: int, rfs: dict[str, Array]) -> None:
        if self._LM == L.LM_PLS:
            n, k = self.n_in, self.num_rfs[j]
            rfs["U"] = self._field(j, L.L_U, n * n).reshape(k, n, n)
            rfs["P"] = self._field(j, L.L_P, n * n).reshape(k, n, n)
            rfs["beta"] = self._field(j, L.L_BETA, n)
            R = rfs["n_reg"]
            # expected (leave-one-out) mean squared error of each local model
            rfs["mse"] = rfs["sum_e_cv2"][np.arange(k), np.maximum(R - 1, 0)] / np.maximum(
                rfs["sum_w"], 1e-10) * self.norm_out[j] ** 2
        else:
            rfs["mse"] = rfs["sum_e_cv2"][:, 0] / np.maximum(rfs["sum_w"], 1e-10) \
                * self.norm_out[j] ** 2

    def _check_output(self, output: int) -> int:
        if isinstance(output, bool) or not isinstance(output, numbers.Integral) \
                or not 0 <= output < self.n_out:
            raise _bad(f"output must be an integer in [0, {self.n_out}), got {output!r}")
        return int(output)

    # ------------------------------------------------------------------ state
    def _state(self, copy: bool = True) -> dict[str, Array]:
        """The learned state, trimmed to the RFs in use (for saving and for tests);
        ``copy=False``: views of the arrays (the loader's check of its trial copy, which
        nothing else uses: no second copy of a big model's RFs)."""
        with self._lock:
            k = max([*self.num_rfs, 0])
            st = {"F": self._F[:, :k], "G": self._G[:, :k], "S": self._S, "prm": self._prm}
            return {n: a.copy() for n, a in st.items()} if copy else st

    _UNPICKLED: ClassVar[tuple[str, ...]] = ("_lock", "_depth", "_ver", "_writer", "_tls",
                                             "_shx", "_shy", "_plain", "_canon")

    #: Version of the pickled state (``__getstate__``); a pickle without it or with another
    #: is converted through the file loader's checks (rlwpr.io.from_pickled_state).
    _PICKLE_VERSION: ClassVar[int] = 2

    def __deepcopy__(self, memo: dict[int, Any]) -> Network:
        """A copy through :meth:`__getstate__` (which copies every array, under the lock):
        the other values are deep-copied, the arrays not a second time (the default
        protocol deep-copies the state __getstate__ returns, so every array twice)."""
        return self._copy_of(self.__getstate__(), memo)

    def _copy_of(self, state: dict[str, Any], memo: dict[int, Any] | None = None) -> Network:
        new = type(self).__new__(type(self))
        if memo is not None:
            memo[id(self)] = new
        new.__setstate__({k: v if isinstance(v, np.ndarray) else copy.deepcopy(v, memo)
                          for k, v in state.items()})
        return new

    def _copy_in_use(self, spare: int) -> Network:
        """A copy holding the RFs in use with room for ``spare`` more per output (not the
        arrays' whole capacity): the loader's trial of a big model (rlwpr.io._trial)."""
        with self._lock:
            F, G = self._F, self._G
            k = max([*self.num_rfs, 0]) + spare
            self._F, self._G = F[:, :k], G[:, :k]  # views: __getstate__ copies them
            try:
                state = self.__getstate__()
            finally:
                self._F, self._G = F, G
        return self._copy_of(state)

    def __getstate__(self) -> dict[str, Any]:
        with self._lock:  # a consistent copy, not one taken half-way through an update
            d = {k: v for k, v in self.__dict__.items() if k not in self._UNPICKLED}
            d = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in d.items()}
        d["_pickle_version"] = self._PICKLE_VERSION
        return d

    def __setstate__(self, state: dict[str, Any]) -> None:
        # pickling is supported (joblib, multiprocessing), but is not the file format
        # (see save/load). Unpickled arrays may be read-only (memory maps): copy them.
        # A pickle of another version (rlwpr 0.1 has none: its 59-entry layout and
        # shorter F rows crashed the kernels) is converted and validated as a file of
        # that version, or refused (ValueError).
        if state.get("_pickle_version") != self._PICKLE_VERSION:
            if not _PICKLE_CONVERTERS:  # pragma: no cover - rlwpr.io registers it on import
                raise ValueError(f"a pickled {type(self).__name__} of an earlier version "
                                 "needs rlwpr.io to be converted")
            state = _PICKLE_CONVERTERS[0](type(self), state).__dict__
        for k, v in state.items():
            if isinstance(v, np.ndarray) and not v.flags.writeable:
                state[k] = v.copy()
        state = {k: v for k, v in state.items()
                 if k not in self._UNPICKLED and k != "_pickle_version"}
        self.__dict__.update(state)
        self._init_sync()

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(n_in={self.n_in}, n_out={self.n_out}, "
                f"num_rfs={self.num_rfs}, n_data={self.n_data})")


#: The converter of pickles of earlier versions, ``(cls, state) -> model``
#: (:func:`rlwpr.io.from_pickled_state`, registered by rlwpr.io, which imports this module).
_PICKLE_CONVERTERS: list[Any] = []


def register_pickle_converter(fn: Any) -> None:
    """Set the function that converts (or refuses) a pickle of an earlier version."""
    _PICKLE_CONVERTERS[:] = [fn]


_network_predict = Network._predict

#: The network classes by name: what a model file's "class" (rlwpr.io) and a rule base's
#: ``kind`` (rlwpr.fuzzy) refer to. lwpr.py and recurrent.py add theirs with
#: :func:`network_class`, so that io and fuzzy can build any network without importing
#: the modules that define them (which take ``save``/``rules`` from io and fuzzy:
#: rlwpr._mixins).
NETWORK_CLASSES: dict[str, type[Network]] = {}


def network_class(cls: type[Network]) -> type[Network]:
    """Class decorator: list ``cls`` in :data:`NETWORK_CLASSES` under its name."""
    NETWORK_CLASSES[cls.__name__] = cls
    return cls


def suggest_init_D(X: ArrayLike, width: float = 0.25,
                   norm_in: ArrayLike | None = None) -> Array:
    """A data-driven first guess of init_D (lwpr.md §9).

    Gives each new RF a standard deviation of ``width`` times the spread (standard
    deviation) of each input, in the units the network sees (inputs divided by
    norm_in): ``init_D = diag(1 / (width·std_i/norm_in_i)²)``. Smaller width →
    more, narrower RFs. 0.15-0.4 is the useful range for smooth functions.
    """
    Xa = _as_float_array(X, "X")
    if Xa.ndim != 2 or Xa.shape[0] < 2:
        raise _bad("X must have shape (N, n) with N >= 2")
    if not np.isfinite(Xa).all():
        raise _bad("X contains NaN or inf")
    if isinstance(width, bool) or not isinstance(width, numbers.Real) \
            or not (math.isfinite(width) and width > 0):
        raise _bad(f"width must be a positive finite number, got {width!r}")
    s = Xa.std(axis=0)
    s = np.where(s > 1e-12, s, 1.0)
    if norm_in is not None:
        s = s / Network._norm(norm_in, Xa.shape[1], "norm_in")
    return np.diag(1.0 / (width * s) ** 2)
