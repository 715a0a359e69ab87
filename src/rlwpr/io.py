"""Saving and loading networks: a versioned, code-free file format.

A model file is a ``.npz`` (a zip of ``.npy`` arrays, deflate-compressed; an
uncompressed one reads the same) holding:

``header``
    a 0-d unicode array with a JSON object: ``format`` ("rlwpr-model"),
    ``format_version`` (int), ``class`` (LWPR | RFWR | RLWPR), ``n_in``,
    ``n_out``, ``params`` (the constructor parameters as JSON values),
    ``library_version`` (the writer's rlwpr version, informative only).
``F``, ``G``, ``S``, ``prm``, ``lay``
    the state arrays of :mod:`rlwpr._layout`, trimmed to the receptive fields
    in use (float64, ``lay`` int64).

Saving is atomic (:func:`rlwpr._files.atomic_write`: a temporary file in the
same folder, fsync, ``os.replace``): an interrupted or killed save leaves the
previous file intact, concurrent saves leave one complete file.

Loading never unpickles: a file can only contain numbers and one JSON string.
It reads through :class:`rlwpr._files.NpzReader`, so a file cannot make it
block (FIFOs and other non-regular files are refused) or allocate without
bound: the header is read first (at most 1 MB of text), the memory the model
will need is computed from it and checked against the read budget (64 MB plus
256 times the file size; ``max_bytes`` overrides), and every array's declared
shape and type is checked against the header before its data are
decompressed. The loaded state is then validated: the layout, the parameter
vector equal to the one the header's parameters give (normalisation: finite,
positive, and equal to the header's when given there), every number finite,
RF counts integers consistent with the arrays, every RF's projection count in
range, its distance metric D = MᵀM symmetric positive semi-definite and mirrored
in G, neighbour lists in range. Any failure is a ``ValueError`` naming the file
and the problem (a missing file: ``FileNotFoundError``).

Versions: 1 — LWPR, RFWR, RLWPR (rlwpr 0.1.0); 2 — the recurrence gate and
history regression, template_projections (see ``_V1_*`` below and
``docs/formats.md``). A later library reads every version up to its own (an
RLWPR of version 1 is refused, saying why); a file from a newer format
version is refused with a message saying so. ``class`` "SSGPR"
(:class:`rlwpr.SSGPR`) holds ``Om``, ``Rp``, ``W``, ``B``, ``ratio``, ``st``
instead of the network arrays (read by :meth:`rlwpr.SSGPR.load`, through the
same bounded reader); ``class`` "SemiparametricDynamics"
(:class:`rlwpr.SemiparametricDynamics`) holds ``urdf`` (the URDF text), ``R``, ``b``,
``theta0``, ``prior_sd``, ``w`` and the residual learner's own model file as the bytes
``residual`` (read by :meth:`rlwpr.SemiparametricDynamics.load`); an LWPR/RFWR with
``linear=True`` adds ``LW``, ``LP``
(its global linear part, :mod:`rlwpr.linear_part`).

:func:`load` also reads the model files of the reference LWPR C library
(binary, XML, or gzip of either; recognised by their content, not by the file
name; ``max_bytes`` bounds them too) and :func:`save` writes them with ``format="lwpr-binary"`` or
``format="lwpr-xml"``; see :mod:`rlwpr.lwpr_c` and ``docs/formats.md``.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

from . import _kernels as K
from . import _layout as L
from . import lwpr_c
from ._files import NpzReader, atomic_write, check_max_bytes, read_head
from ._text import with_article
from ._version import MODEL_FORMAT, MODEL_FORMAT_VERSION, __version__
from .network import NETWORK_CLASSES, Network, register_pickle_converter
from .semiparametric import SemiparametricDynamics
from .ssgpr import SSGPR

FORMAT_NAME = MODEL_FORMAT
FORMAT_VERSION = MODEL_FORMAT_VERSION
#: Format version 1 (rlwpr 0.1.0) differs from 2 only in the state layout: 30 slots of
#: parameters (2 now follow: the recurrence gate, template_projections), 11 scalars at the
#: head of an F row (3 recurrence-gate scalars follow now), 59 layout entries. LWPR and RFWR
#: files of version 1 are converted on loading (same predictions); RLWPR ones are refused,
#: their recurrent weights having been learned by the former rule.
_V1_N_PARAMS = 30
_V1_N_SCALARS = 11
_V1_N_LAYOUT = 59
#: Values of ``format`` for :func:`save`: the project's own file, the C library's two.
SAVE_FORMATS = ("npz", "lwpr-binary", "lwpr-xml")


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, list | tuple):
        return [_jsonable(a) for a in v]
    return v


def save(model: Network, path: str | os.PathLike[str], format: str = "npz") -> None:
    """Write ``model`` to ``path``.

    format: "npz" (the default; conventionally ``*.npz``) — this module's format, for
    every model class; "lwpr-binary" / "lwpr-xml" — the reference LWPR C library's
    ``lwpr_write_binary`` / ``lwpr_write_xml`` files, for LWPR models whose parameters
    the library has (else ``ValueError`` saying which parameter is in the way).
    """
    if format not in SAVE_FORMATS:
        raise ValueError(f"format must be one of {', '.join(SAVE_FORMATS)}; got {format!r}")
    name = type(model).__name__
    if name in ("SSGPR", "SemiparametricDynamics"):
        if format != "npz":
            raise ValueError(f"{with_article(name)} is saved in the npz format only, "
                             f"not {format!r}")
        model.save(path)  # type: ignore[attr-defined]
        return
    if name not in NETWORK_CLASSES:
        raise TypeError(f"cannot save objects of type {name}")
    if format != "npz":
        lwpr_c.save(model, path, format)
        return
    with model._lock:  # one consistent state, not one half-way through an update
        header = {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "class": name,
            "n_in": model.n_in,
            "n_out": model.n_out,
            "params": {k: _jsonable(v) for k, v in model._params.items()},
            "norm_auto": list(model._norm_auto),
            "library_version": __version__,
        }
        st = model._state()
        lay = model._lay.copy()
    text = np.array(json.dumps(header))

    def write(fh: Any) -> None:  # compressed: most of an RF row is unused projections
        np.savez_compressed(fh, header=text, lay=lay, **st)

    atomic_write(path, write)


_NEED = ("header", "F", "G", "S", "prm", "lay")
#: Largest n_in / n_out / order a header may declare (a layout is O(n²) per RF).
_MAX_DIM = 100_000


def _int_field(header: dict[str, Any], key: str, lo: int, hi: int, where: str) -> int:
    v = header.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ValueError(f"{where}: header field {key!r} must be an integer in [{lo}, {hi}], "
                         f"got {v!r}")
    return v


def _expected_layout(cls: type[Network], n_in: int, n_out: int, params: dict[str, Any],
                     where: str) -> np.ndarray:
    """The layout a model of the header will have, without building it (which
    would allocate its arrays)."""
    m = 0
    lm = cls._LM
    if cls.__name__ == "RLWPR":
        order = params.get("order", 1)
        if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= _MAX_DIM:
            raise ValueError(f"{where}: invalid RLWPR order {order!r}")
        m = order
        lm = L.LM_RLS if params.get("local_model", "pls") == "rls" else L.LM_PLS
    nb = 0
    if params.get("lookup", "full") == "neighbours":
        nbm = params.get("max_neighbours", 32)
        if isinstance(nbm, bool) or not isinstance(nbm, int) or not 1 <= nbm <= 4096:
            raise ValueError(f"{where}: invalid max_neighbours {nbm!r}")
        nb = nbm
    return L.make_layout(n_in, n_out, m, lm, nb)


def load(path: str | os.PathLike[str], *, max_bytes: int | None = None) -> Network:
    """Read a model written by :func:`save`; returns an instance of the saved class.

    ``max_bytes``: the most memory (decompressed arrays and the model's own
    arrays) the file may make this call allocate; default 64 MB + 256 × the
    file size. Raises ValueError naming the problem (see the module docstring).
    A model file of the LWPR C library (binary, XML, or gzip of either) is recognised
    by its first bytes and returned as an :class:`rlwpr.LWPR` (its own size bounds,
    :mod:`rlwpr.lwpr_c`).
    """
    where = repr(os.fspath(path))
    if max_bytes is not None:
        max_bytes = check_max_bytes(max_bytes)

    def error(msg: str) -> ValueError:
        return ValueError(f"{where}: not a readable rlwpr model file: {msg}")

    # what the file is, from its first bytes (a FIFO or device is refused without being
    # opened for reading; an unreadable pseudo-file such as /proc/self/mem is an error)
    head = read_head(path, error)
    kind = lwpr_c.sniff(head)
    if kind in ("lwpr-binary", "lwpr-xml", "gzip"):
        return lwpr_c.load(path, max_bytes=max_bytes)
    if kind != "npz":
        raise error("not recognised: neither an .npz (zip) archive nor a model file of the "
                    "LWPR C library (binary, XML or gzip)" + (" (empty file)" if not head else
                                                             f"; it starts with {head[:8]!r}"))
    with NpzReader(path, "rlwpr model file", budget=max_bytes) as z:
        if "header" not in z.names:
            missing = sorted(set(_NEED) - z.names)
            raise ValueError(f"{where} is not an rlwpr model file: missing entries {missing}")
        text = z.read_text("header")
        try:
            header = json.loads(text)
        except (json.JSONDecodeError, RecursionError, ValueError) as exc:
            raise ValueError(f"corrupt model header in {where}: {type(exc).__name__}: "
                             f"{str(exc)[:200]}") from None
        if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
            fmt = header.get("format") if isinstance(header, dict) else None
            hint = " (it is an rlwpr data set)" if fmt == "rlwpr-dataset" else ""
            raise ValueError(f"{where} is not an rlwpr model file (format={fmt!r}){hint}")
        ver = header.get("format_version")
        if isinstance(ver, bool) or not isinstance(ver, int) or ver < 1:
            raise ValueError(f"invalid format_version {ver!r} in {where}")
        if ver > FORMAT_VERSION:
            raise ValueError(f"{where} has format version {ver}, newer than this "
                             f"library reads ({FORMAT_VERSION}); upgrade rlwpr")
        if header.get("class") == "SSGPR":  # another learner's arrays: its own reader
            z.close()
            return SSGPR.load(path, max_bytes=max_bytes)
        if header.get("class") == "SemiparametricDynamics":
            z.close()
            return SemiparametricDynamics.load(  # type: ignore[return-value]
                path, max_bytes=max_bytes)
        missing = sorted(set(_NEED) - z.names)
        if missing:
            raise ValueError(f"{where} is not a complete rlwpr model file: missing entries "
                             f"{missing}")
        cname = header.get("class")
        cls = NETWORK_CLASSES.get(cname) if isinstance(cname, str) else None
        if cls is None:
            raise ValueError(f"unknown model class {cname!r} in {where}")
        if ver == 1 and cname == "RLWPR":
            raise ValueError(f"{where} is an RLWPR network of file format 1 (rlwpr 0.1): its "
                             "recurrent weights were learned by the former rule, which this "
                             "version replaced (docs/rlwpr-e1.md); retrain the network")
        n_in = _int_field(header, "n_in", 1, _MAX_DIM, where)
        n_out = _int_field(header, "n_out", 1, _MAX_DIM, where)
        params = header.get("params")
        if not isinstance(params, dict):
            raise ValueError(f"{where}: header field 'params' must be an object")
        if ver == 1:  # the behaviour of 0.1: a template's RF got 2 projections
            params = {**params, "template_projections": params.get("template_projections",
                                                                   False)}
        auto = header.get("norm_auto", [False, False])
        if not (isinstance(auto, list) and len(auto) == 2
                and all(isinstance(a, bool) for a in auto)):
            raise ValueError(f"{where}: header field 'norm_auto' must be two booleans")
        lay = _expected_layout(cls, n_in, n_out, params, where)
        stride, gw, ns = int(lay[L.L_STRIDE]), int(lay[L.L_GW]), int(lay[L.L_S_NS])
        nprm = L.prm_size(n_in, n_out)
        # what the file holds (version 1: fewer parameter slots and F scalars)
        f_stride = stride - (L.N_SCALARS - _V1_N_SCALARS) if ver == 1 else stride
        f_nprm = nprm - (L.N_PARAMS - _V1_N_PARAMS) if ver == 1 else nprm
        f_nlay = _V1_N_LAYOUT if ver == 1 else L.N_LAYOUT
        fshape, _ = z.info("F")
        if len(fshape) != 3 or fshape[0] != n_out or fshape[2] != f_stride:
            raise ValueError(f"state arrays in {where} have unexpected shapes: F is {fshape}, "
                             f"expected ({n_out}, K, {f_stride}) for a {cname}({n_in}, "
                             f"{n_out}) of file format {ver}")
        k = fshape[1]
        cap = cls._INITIAL_CAPACITY
        while cap <= k:
            cap *= 2
        # what loading allocates: the arrays read, then the model (capacity > k)
        need = 8 * (n_out * k * (stride + gw) + n_out * cap * (stride + gw) + n_out * ns
                    + 4 * nprm + int(lay[L.L_WS]) + 8 * cap)
        if need > z.budget:
            raise ValueError(f"{where}: {with_article(cname)}({n_in}, {n_out}) with {k} RFs "
                             "per output "
                             f"needs {need} bytes, more than the {z.budget} allowed for a file "
                             f"of {z.size} bytes (pass max_bytes= to allow more)")
        arrays = {
            "lay": z.read("lay", np.int64, (f_nlay,)),
            "F": z.read("F", np.float64, (n_out, k, f_stride)),
            "G": z.read("G", np.float64, (n_out, k, gw)),
            "S": z.read("S", np.float64, (n_out, ns)),
            "prm": z.read("prm", np.float64, (f_nprm,)),
        }
        # LWPR(linear=True): the global linear part (shapes checked by the model)
        extra = {k: z.read(k, np.float64, (None, None)) for k in ("LW", "LP") if k in z.names}
        # RLWPR: the box of the network inputs learned from (checked by the model)
        extra.update({k: z.read(k, np.float64, (None,)) for k in ("box_lo", "box_hi")
                      if k in z.names})
        # RLWPR: the guard's last verdict per output (recurrence_kept_; checked by the model)
        if "recurrence_kept" in z.names:
            extra["recurrence_kept"] = z.read("recurrence_kept", np.float64, (None,))
    return _assemble(cls, n_in, n_out, params, auto, arrays, extra, lay, ver, where)


def _assemble(cls: type[Network], n_in: int, n_out: int, params: dict[str, Any],
              auto: list[bool], arrays: dict[str, np.ndarray], extra: dict[str, np.ndarray],
              lay: np.ndarray, ver: int, where: str) -> Network:
    """A model of ``cls`` from state arrays trimmed to the RFs in use (``lay``: the layout
    of this version the header gives; ``ver`` 1: the arrays of rlwpr 0.1, converted),
    validated (:func:`_validate_state`) before anything is set."""
    cname = cls.__name__
    k = arrays["F"].shape[1]
    if ver == 1:
        _upgrade_v1(arrays, lay, where)
    if not np.array_equal(arrays["lay"], lay):
        raise ValueError(f"state layout in {where} does not match a "
                         f"{cname}({n_in}, {n_out}) of this version")
    try:
        n_arg = n_in
        if cname == "RLWPR":  # n_in counts the input-history differences (rlwpr.md §1b)
            taps = params.get("input_history") or ()
            n_arg = n_in - (len(taps) if isinstance(taps, (list, tuple)) else 0)
        model = cls(n_arg, n_out, **params)
    except (KeyError, TypeError, ValueError, OverflowError, np.linalg.LinAlgError) as exc:
        raise ValueError(f"invalid parameters in {where}: {exc}") from None
    if not np.array_equal(model._lay, lay):
        raise ValueError(f"state layout in {where} does not match its parameters")
    if ver == 1:  # the parameter slots version 1 did not have, from the header's parameters
        prm = arrays["prm"]
        if prm.shape != (model._prm.size - (L.N_PARAMS - _V1_N_PARAMS),):
            raise ValueError(f"parameter vector in {where} is not that of file format 1")
        arrays["prm"] = np.concatenate([prm[:_V1_N_PARAMS],
                                        model._prm[_V1_N_PARAMS:L.N_PARAMS],
                                        prm[_V1_N_PARAMS:]])
    for name, want in (("G", model._G.shape[2]), ("S", model._S.shape[1])):
        a = arrays[name]
        if a.ndim != (3 if name == "G" else 2) or a.shape[-1] != want or a.shape[0] != n_out:
            raise ValueError(f"state array {name} in {where} has an unexpected shape "
                             f"{a.shape}")
    if arrays["G"].shape[1] != k or arrays["prm"].shape != model._prm.shape:
        raise ValueError(f"state arrays in {where} have inconsistent shapes")
    _validate_state(model, arrays, where)
    model._ensure_capacity(k)
    model._F[:, :k] = arrays["F"]
    model._G[:, :k] = arrays["G"]
    model._S[:] = arrays["S"]
    model._prm[:] = arrays["prm"]
    arrays.clear()  # the arrays read are copied in: free them before the trial (big models)
    model._norm_auto = (bool(auto[0]), bool(auto[1]))
    if hasattr(model, "_set_extra_state"):
        model._set_extra_state(extra, where)
    elif extra:
        raise ValueError(f"{where} has entries {sorted(extra)} a {cname} does not have")
    _trial(model, where)
    return model


#: Largest magnitude a loaded state value may have: learning keeps normalised values
#: below VALUE_MAX (1e20) and the statistics products of a few of them; 1e300 in an F
#: entry (a mutated file) predicted ±inf.
VALUE_BOUND = 1e200
#: Smallest normal double: a divisor below it (a subnormal sum_w) is a division by ~0.
_TINY = float(np.finfo(np.float64).tiny)
#: RF centres at which a loaded model is tried (see _trial).
_TRIAL_POINTS = 8


def _trial(model: Network, where: str) -> None:
    """The loader's promise is a ValueError or a model that predicts and learns with a
    finite state: checked by predicting at the first RF centres of every output and
    learning 4 of those samples (their own predictions as targets) on a copy. A state
    that passes every range check and still turns non-finite (or refuses to learn) is
    refused here, naming the step."""
    n = int(getattr(model, "n_in_raw", model.n_in))  # RLWPR: without its input history
    pts = [(model._G[j, k, :model.n_in] * model.norm_in)[:n]
           for j in range(model.n_out) for k in range(min(model.num_rfs[j], _TRIAL_POINTS))]
    if not pts:
        return
    # a copy of the RFs in use only, with room for the RFs its 4 updates may make (not the
    # arrays' whole capacity: loading a model with a 3.9 GB F array peaked at 12.2 GB with
    # a deepcopy here, 4.8 GB with this)
    trial = model._copy_in_use(spare=5)
    recurrent = hasattr(trial, "predict_one")
    try:
        with np.errstate(all="ignore"):
            preds = []
            for x in pts:
                p = trial.predict_one(x, advance=False) if recurrent else trial.predict(x)
                if not np.isfinite(p).all():
                    raise ValueError("a prediction at an RF centre is not finite")
                preds.append(np.asarray(p, dtype=np.float64).reshape(-1))
            for x, p in list(zip(pts, preds, strict=True))[:4]:
                trial.update(x, p)
            st = trial._state(copy=False)
            if not all(np.isfinite(a).all() for a in st.values()):
                raise ValueError("learning one sample makes the state non-finite")
    except (ValueError, FloatingPointError, ZeroDivisionError) as exc:
        raise ValueError(f"the state in {where} does not predict and learn: {exc}") from None


def from_pickled_state(cls: type[Network], state: dict[str, Any]) -> Network:
    """A model from the ``__dict__`` of a pickled network of an earlier version (rlwpr
    0.1: the state layout of file format 1, no linear part), converted and validated as
    a file of that version would be (``ValueError`` saying why not: an RLWPR of 0.1 is
    refused, as its file would be)."""
    where = f"a pickled {cls.__name__}"
    try:
        n_in, n_out, params = state["n_in"], state["n_out"], dict(state["_params"])
        lay_old = np.asarray(state["_lay"], dtype=np.int64)
        F, G, S = (np.asarray(state[k], dtype=np.float64) for k in ("_F", "_G", "_S"))
        prm = np.asarray(state["_prm"], dtype=np.float64)
        auto = list(state.get("_norm_auto", (False, False)))
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{where} of an unknown version: {type(exc).__name__}: {exc}") \
            from None
    if lay_old.shape == (_V1_N_LAYOUT,):
        ver = 1
    elif lay_old.shape == (L.N_LAYOUT,):
        ver = 2
    else:
        raise ValueError(f"{where} has a state layout of {lay_old.size} entries, of no "
                         "version this library knows")
    if ver == 1 and cls.__name__ == "RLWPR":
        raise ValueError(f"{where} is from rlwpr 0.1: its recurrent weights were learned by "
                         "the former rule, which this version replaced (docs/rlwpr-e1.md); "
                         "retrain the network")
    if ver == 1:
        params.setdefault("template_projections", False)
    if not isinstance(n_in, int) or not isinstance(n_out, int) or F.ndim != 3 or S.ndim != 2:
        raise ValueError(f"{where} has state arrays of unexpected shapes")
    counts = S[:, L.S_NUM_RFS]
    if not np.all((counts >= 0) & (counts <= F.shape[1]) & (counts == np.round(counts))):
        raise ValueError(f"{where} has inconsistent RF counts")
    k = int(counts.max()) if counts.size else 0
    lay = _expected_layout(cls, n_in, n_out, params, where)
    arrays = {"lay": lay_old, "F": F[:, :k].copy(), "G": G[:, :k].copy(), "S": S.copy(),
              "prm": prm.copy()}
    extra = {name: np.asarray(state[attr], dtype=np.float64)
             for name, attr in (("LW", "_LW"), ("LP", "_LP")) if state.get(attr) is not None}
    return _assemble(cls, n_in, n_out, params, auto, arrays, extra, lay, ver, where)


def _upgrade_v1(arrays: dict[str, np.ndarray], lay: np.ndarray, where: str) -> None:
    """Version 1 → 2, in place, for LWPR/RFWR: the F rows get the three (unused without
    recurrence) gate scalars after the first 11, every later field moving by 3 — which is
    all that changed in their layout; the layout itself is then this version's."""
    old = arrays["lay"]
    dn = L.N_SCALARS - _V1_N_SCALARS
    if int(old[L.L_STRIDE]) + dn != int(lay[L.L_STRIDE]) or not np.array_equal(old[:4],
                                                                                  lay[:4]):
        raise ValueError(f"state layout in {where} is not that of file format 1")
    F = arrays["F"]
    arrays["F"] = np.concatenate([F[..., :_V1_N_SCALARS],
                                  np.zeros((*F.shape[:2], dn)), F[..., _V1_N_SCALARS:]],
                                 axis=2)
    arrays["lay"] = lay.copy()


def _validate_state(model: Network, arrays: dict[str, np.ndarray], where: str) -> None:
    """Refuse a state that the header's parameters cannot have produced, or that
    the kernels cannot run on (see the module docstring)."""
    F, G, S, prm = arrays["F"], arrays["G"], arrays["S"], arrays["prm"]
    n, n_out, k = model.n_in, model.n_out, F.shape[1]
    for name, a in (("F", F), ("G", G), ("S", S), ("prm", prm)):
        if not np.isfinite(a).all():
            raise ValueError(f"state array {name} in {where} has NaN or inf")
        # ranges, not only finiteness: a value near the overflow bound makes the first
        # prediction or update overflow. (Tiny and subnormal values are legitimate: learning
        # produces them, e.g. in M; divisors are checked below, the rest by _trial.)
        big = np.abs(a).max() if a.size else 0.0
        if big > VALUE_BOUND:
            raise ValueError(f"state array {name} in {where} has a value of {big:.3g}, beyond "
                             f"the {VALUE_BOUND:g} a model's state can reach")
    o = L.prm_slice("norm_in", n, model.n_out).start  # the parameters before the normalisation
    # init_M may be the factor a C library file held (to_lwpr keeps its bits): a Cholesky
    # factor of init_D to that file's precision (XML: 7 digits), not necessarily ours
    im = L.prm_slice("init_m", n, model.n_out)
    same = np.isclose(prm[:o], model._prm[:o], rtol=1e-12, atol=0.0)
    same[im] = True
    if not same.all():
        raise ValueError(f"the parameter vector in {where} differs from the header's "
                         f"parameters (first at index {int(np.argmax(~same))})")
    M0 = prm[im].reshape(n, n)
    D0 = model._prm[L.prm_slice("init_d", n, model.n_out)].reshape(n, n)
    if np.any(np.tril(M0, -1) != 0.0) or not np.all(np.diag(M0) > 0) or not np.allclose(
            M0.T @ M0, D0, rtol=0.0, atol=1e-4 * np.abs(D0).max()):
        raise ValueError(f"the parameter vector in {where}: init_M is not the Cholesky "
                         "factor of the header's init_D")
    for key, sl, size in (("norm_in", slice(o, o + n), n), ("norm_out", slice(o + n, None),
                                                             n_out)):
        v = prm[sl]
        if v.shape != (size,) or not np.all(v > 0):
            raise ValueError(f"{key} in {where} must be positive")
        if not np.all((v >= 1e-300) & (v <= 1e300)):
            raise ValueError(f"{key} in {where} must be in [1e-300, 1e300]")
        if model._params.get(key) is not None and not np.allclose(v, model._prm[sl],
                                                                 rtol=1e-12, atol=0.0):
            raise ValueError(f"{key} in {where} differs from the header's parameters")

    def integral(a: np.ndarray, lo: float, hi: float) -> bool:
        return bool(np.all((a == np.round(a)) & (a >= lo) & (a <= hi)))

    counts = S[:, L.S_NUM_RFS]
    if not integral(counts, 0, k) or (k > 0 and int(counts.max()) != k):
        raise ValueError(f"inconsistent RF counts in {where}: {counts.tolist()} for arrays "
                         f"of {k} RFs")
    if not integral(S[:, L.S_N_PRUNED], 0, math.inf) or not integral(
            S[:, L.S_N_UPDATES], 0, math.inf):
        raise ValueError(f"inconsistent update/prune counters in {where}")
    m = int(model._lay[L.L_M])
    if not integral(S[:, L.S_N_HIST], 0, m):
        raise ValueError(f"inconsistent recurrent history length in {where}")
    lay = model._lay
    nb_max = int(lay[L.L_NB_MAX])
    od, om = int(lay[L.L_DD]), int(lay[L.L_MM])
    lm = int(lay[L.L_LM])
    for j in range(n_out):
        c = int(counts[j])
        if not -1 <= S[j, L.S_PREV_WIN] < max(c, 1) or S[j, L.S_PREV_WIN] != round(
                S[j, L.S_PREV_WIN]):
            raise ValueError(f"inconsistent neighbour-search state of output {j} in {where}")
        if c == 0:
            continue
        rows = F[j, :c]
        nreg = rows[:, L.F_NREG]
        if not integral(nreg, 1, n if lm == L.LM_PLS else 1):
            raise ValueError(f"output {j} in {where}: an RF has an invalid number of "
                             "projections")
        used = np.arange(n)[None, :] < nreg[:, None]  # the projections in use, per RF
        for slot, what, ok in ((L.L_SUM_W, "sum_w", lambda v: v >= _TINY),
                               (L.L_LAMBDA, "forgetting factor", lambda v: (v > 0) & (v <= 1))):
            o = int(lay[slot])
            if not np.all(ok(rows[:, o:o + n]) | ~used):
                raise ValueError(f"output {j} in {where}: an RF has an invalid {what} (a "
                                 "divisor of its statistics)")
        D = rows[:, od:od + n * n].reshape(c, n, n)
        M = rows[:, om:om + n * n].reshape(c, n, n)
        if np.abs(M).max() > K.M_MAX * (1 + 1e-12):
            raise ValueError(f"output {j} in {where}: a distance metric is out of range")
        scale = np.maximum(np.abs(D).max(axis=(1, 2)), 1e-300)[:, None, None]
        if not np.allclose(D / scale, np.swapaxes(D, 1, 2) / scale, rtol=0, atol=1e-9) or \
                not np.allclose(D / scale, np.einsum("kca,kcb->kab", M, M) / scale, rtol=0,
                                atol=1e-6):
            raise ValueError(f"output {j} in {where}: a distance metric D is not MᵀM")
        diag = np.diagonal(D, axis1=1, axis2=2)
        if not np.all(diag >= 0):
            raise ValueError(f"output {j} in {where}: a distance metric D has a negative "
                             "diagonal element")
        if not np.array_equal(G[j, :c, n:2 * n], diag):
            raise ValueError(f"output {j} in {where}: the diagonal of a distance metric D "
                             "does not match G")
        # positive semi-definite: learning can drive a width to exactly 0 (D_ii = 0)
        if n > 1 and np.linalg.eigvalsh(D / scale).min() < -1e-9:
            raise ValueError(f"output {j} in {where}: a distance metric D is not positive "
                             "semi-definite")
        if nb_max:
            nnb = G[j, :c, int(lay[L.L_G_NNB])]
            if not integral(nnb, 0, nb_max):
                raise ValueError(f"output {j} in {where}: invalid neighbour list length")
            onb = int(lay[L.L_NB])
            for kk in range(c):
                ids = G[j, kk, onb:onb + int(nnb[kk])]
                if not integral(ids, 0, c - 1):
                    raise ValueError(f"output {j} in {where}: neighbour index out of range")


register_pickle_converter(from_pickled_state)
