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

Loading never unpickles (``allow_pickle=False``): a file can only contain
numbers and one JSON string. The loader checks the format name and version,
the class, that ``lay`` equals the layout this version computes for the
saved shapes, and that every number is finite; anything else raises
``ValueError`` naming the problem.

Versions: 1 — LWPR, RFWR, RLWPR (recurrent state included in F and S);
``class`` "SSGPR" (:class:`rlwpr.SSGPR`) holds ``Om``, ``Rp``, ``W``, ``B``,
``ratio``, ``st`` instead of the network arrays (see :meth:`rlwpr.SSGPR.save`).
A later library reads every version up to its own; a file from a newer
format version is refused with a message saying so.
"""

from __future__ import annotations

import json
import os
import zipfile
from typing import Any

import numpy as np

from . import _layout as L
from .network import Network

FORMAT_NAME = "rlwpr-model"
FORMAT_VERSION = 1


def _classes() -> dict[str, type[Network]]:
    from .lwpr import LWPR, RFWR
    from .recurrent import RLWPR

    return {"LWPR": LWPR, "RFWR": RFWR, "RLWPR": RLWPR}


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, list | tuple):
        return [_jsonable(a) for a in v]
    return v


def save(model: Network, path: str | os.PathLike[str]) -> None:
    """Write ``model`` to ``path`` (conventionally ``*.npz``)."""
    name = type(model).__name__
    if name == "SSGPR":
        model.save(path)  # type: ignore[attr-defined]
        return
    if name not in _classes():
        raise TypeError(f"cannot save objects of type {name}")
    from . import __version__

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
    with open(path, "wb") as fh:  # compressed: most of an RF row is unused projections
        np.savez_compressed(fh, header=np.array(json.dumps(header)), lay=model._lay, **st)


def _peek_class(path: str | os.PathLike[str]) -> str | None:
    """The ``class`` of a model file's header, or None if it cannot be read (the
    caller's own checks then report what is wrong)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            header = json.loads(str(z["header"])) if "header" in z.files else None
    except Exception:
        return None
    return header.get("class") if isinstance(header, dict) else None


def load(path: str | os.PathLike[str]) -> Any:
    """Read a model written by :func:`save`; returns an instance of the saved class
    (a :class:`~rlwpr.network.Network` or an :class:`~rlwpr.SSGPR`)."""
    if _peek_class(path) == "SSGPR":
        from .ssgpr import SSGPR

        return SSGPR.load(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            files = set(z.files)
            need = {"header", "F", "G", "S", "prm", "lay"}
            if not need <= files:
                raise ValueError(f"missing entries {sorted(need - files)}")
            arrays = {k: z[k] for k in need}
            extra = {k: z[k] for k in ("LW", "LP") if k in files}  # LWPR(linear=True)
    except FileNotFoundError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError) as exc:
        raise ValueError(f"{os.fspath(path)!r} is not a readable rlwpr model file: {exc}") \
            from None
    try:
        header = json.loads(str(arrays["header"]))
    except (json.JSONDecodeError, TypeError) as exc:
        raise ValueError(f"corrupt model header in {os.fspath(path)!r}: {exc}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        raise ValueError(f"{os.fspath(path)!r} is not an rlwpr model file (format="
                         f"{header.get('format') if isinstance(header, dict) else None!r})")
    ver = header.get("format_version")
    if not isinstance(ver, int) or ver < 1:
        raise ValueError(f"invalid format_version {ver!r} in {os.fspath(path)!r}")
    if ver > FORMAT_VERSION:
        raise ValueError(f"{os.fspath(path)!r} has format version {ver}, newer than this "
                         f"library reads ({FORMAT_VERSION}); upgrade rlwpr")
    cls = _classes().get(header.get("class"))
    if cls is None:
        raise ValueError(f"unknown model class {header.get('class')!r} in {os.fspath(path)!r}")
    try:
        model = cls(header["n_in"], header["n_out"], **header["params"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"invalid parameters in {os.fspath(path)!r}: {exc}") from None
    F, G, S, prm, lay = (arrays[k] for k in ("F", "G", "S", "prm", "lay"))
    if lay.dtype != np.int64 or not np.array_equal(lay, model._lay):
        raise ValueError(f"state layout in {os.fspath(path)!r} does not match a "
                         f"{cls.__name__}({model.n_in}, {model.n_out}) of this version")
    k = F.shape[1] if F.ndim == 3 else -1
    shapes_ok = (
        F.dtype == np.float64 and G.dtype == np.float64 and S.dtype == np.float64
        and prm.dtype == np.float64
        and F.shape == (model.n_out, k, model._F.shape[2])
        and G.shape == (model.n_out, k, model._G.shape[2])
        and S.shape == model._S.shape and prm.shape == model._prm.shape
    )
    if not shapes_ok:
        raise ValueError(f"state arrays in {os.fspath(path)!r} have unexpected shapes or types")
    for name, a in (("F", F), ("G", G), ("S", S), ("prm", prm)):
        if not np.isfinite(a).all():
            raise ValueError(f"state array {name} in {os.fspath(path)!r} has NaN or inf")
    counts = S[:, L.S_NUM_RFS]
    if np.any(counts < 0) or np.any(counts > k) or np.any(counts != np.round(counts)):
        raise ValueError(f"inconsistent RF counts in {os.fspath(path)!r}")
    while model.capacity <= k:
        model._grow()
    model._F[:, :k] = F
    model._G[:, :k] = G
    model._S[:] = S
    model._prm[:] = prm
    auto = header.get("norm_auto", [False, False])
    model._norm_auto = (bool(auto[0]), bool(auto[1]))
    model._ensure_capacity(int(counts.max()) if counts.size else 0)
    if hasattr(model, "_set_extra_state"):
        model._set_extra_state(extra, repr(os.fspath(path)))
    elif extra:
        raise ValueError(f"{os.fspath(path)!r} has entries {sorted(extra)} a "
                         f"{cls.__name__} does not have")
    return model
