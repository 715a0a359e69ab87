"""The rlwpr data-set format: per-sample fields, where each came from, and the split.

A data set holds ``N`` samples as named arrays ("fields"):

* three per-sample scalars every data set has: ``t`` (time, s, float64),
  ``movement`` (the trajectory / movement index of each sample, int64; the
  learners and the evaluation treat one value as one contiguous sequence) and
  ``is_test`` (the stored train/test split, bool);
* joint-space fields, (N, n_joints) float64, e.g. ``q``, ``qd``, ``qdd``,
  ``tau`` (an imported robot log, :mod:`rlwpr.data.logs`) or the PUMA 560
  simulation's ``q_d``, ``qd_d``, ``qdd_d``, ``q``, ``qd``, ``qdd``, ``tau``,
  ``g``, ``tau_ff`` (:mod:`rlwpr.data.puma`).

Each field carries its description, units and **source**: ``"measured"`` (read
from a log as it was logged), ``"estimated"`` (computed by a named estimator,
e.g. q̈ from q̇, the estimator and its parameters in ``method``), ``"simulated"``
or ``"derived"``. The data set's ``generation`` records how it was made (the
simulation parameters or the import parameters, including the split), and
``defaults`` the learner inputs and target a command uses when not told
(``{"inputs": "q,qd,qdd", "target": "tau"}`` for an imported log).

File (:func:`save_dataset`, :func:`load_dataset`): a NumPy ``.npz`` archive with
one array per field under its name plus ``header``, a 0-d unicode array holding
a JSON object (format version 2)::

    {"format": "rlwpr-dataset", "version": 2,
     "n_samples": N, "n_joints": n,
     "fields": {name: {"description", "units", "shape", "dtype", "source", "method"}},
     "defaults": {"inputs": ..., "target": ...},
     "generation": {...how the data set was made, including "split"...},
     "rlwpr_version": "..."}

Version 1 files (PUMA 560 sets written by rlwpr 0.2 and earlier; the nine PUMA
fields, no ``source``/``defaults``) still load. Files are read with
:class:`rlwpr._files.NpzReader` (bounded, ``allow_pickle=False``) and written
atomically.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from .._files import NpzReader, atomic_write

__all__ = [
    "CORE_FIELDS",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "SOURCES",
    "Dataset",
    "FieldInfo",
    "load_dataset",
    "save_dataset",
]

FORMAT_NAME = "rlwpr-dataset"
#: Version written; versions 1 (PUMA sets of rlwpr ≤ 0.2) and 2 are read.
FORMAT_VERSION = 2
READ_VERSIONS = (1, 2)
#: Where a field's values came from.
SOURCES = ("measured", "estimated", "simulated", "derived")
_DTYPES = {"float64": np.float64, "int64": np.int64, "bool": np.bool_}
_MAX_FIELDS = 64


@dataclass(frozen=True)
class FieldInfo:
    """What one field holds: description, units, source (one of :data:`SOURCES`) and,
    for an estimated field, the method (estimator name and parameters, as text)."""

    description: str
    units: str = ""
    source: str = "measured"
    method: str = ""

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise ValueError(f"field source {self.source!r} is not one of {SOURCES}")


#: The three per-sample scalars of every data set: name → (info, dtype).
CORE_FIELDS: Mapping[str, tuple[FieldInfo, str]] = MappingProxyType({
    "t": (FieldInfo("time of the sample", "s", "measured"), "float64"),
    "movement": (FieldInfo("index of the movement (trajectory) the sample belongs to; "
                           "samples of one index are one contiguous sequence", "",
                           "derived"), "int64"),
    "is_test": (FieldInfo("sample belongs to the test split", "", "derived"), "bool"),
})


def _info_of(name: str, infos: Mapping[str, FieldInfo] | None) -> FieldInfo:
    if infos and name in infos:
        return infos[name]
    if name in CORE_FIELDS:
        return CORE_FIELDS[name][0]
    from .puma import PUMA_FIELD_INFO  # the PUMA fields' documentation (format version 1)

    if name in PUMA_FIELD_INFO:
        return PUMA_FIELD_INFO[name]
    return FieldInfo(f"joint-space field {name}", "", "measured")


@dataclass(frozen=True, eq=False)
class Dataset:
    """A data set: per-sample arrays, their provenance, how it was made, and its split.

    ``ds["q"]`` or ``ds.q`` is a field (read-only arrays); ``ds.fields[name]`` its
    :class:`FieldInfo`; ``ds.train`` / ``ds.test`` the two halves of the stored split;
    ``ds.inputs("q,qd,qdd")`` and ``ds.targets()`` stack joint-space fields for a
    learner (default inputs and target from ``ds.defaults``).
    """

    data: Mapping[str, NDArray[Any]]
    generation: Mapping[str, Any] = field(default_factory=dict)
    fields: Mapping[str, FieldInfo] | None = None
    defaults: Mapping[str, str] | None = None

    def __post_init__(self) -> None:
        missing = [k for k in CORE_FIELDS if k not in self.data]
        if missing:
            raise ValueError(f"data set fields: missing {missing}")
        if len(self.data) > _MAX_FIELDS:
            raise ValueError(f"data set has {len(self.data)} fields (at most {_MAX_FIELDS})")
        arrays: dict[str, NDArray[Any]] = {}
        n = np.asarray(self.data["t"]).shape[0] if np.ndim(self.data["t"]) >= 1 else -1
        for k, v in self.data.items():
            if not isinstance(k, str) or not k.isidentifier() or k == "header":
                raise ValueError(f"field name {k!r} is not a valid identifier")
            a = np.asarray(v)
            want = CORE_FIELDS[k][1] if k in CORE_FIELDS else "float64"
            if a.dtype != np.dtype(want):
                raise ValueError(f"field {k!r} must have dtype {want}, got {a.dtype}")
            if (k in CORE_FIELDS and a.shape != (n,)) or (k not in CORE_FIELDS and (
                a.ndim != 2 or a.shape[0] != n or a.shape[1] < 1
            )):
                raise ValueError(f"field {k!r} has shape {a.shape}, inconsistent with N={n}")
            if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                raise ValueError(f"field {k!r} contains NaN or inf")
            a = a.copy() if a.flags.writeable else a
            a.setflags(write=False)
            arrays[k] = a
        joint = [k for k in arrays if k not in CORE_FIELDS]
        if not joint:
            raise ValueError("data set has no joint-space field")
        widths = {arrays[k].shape[1] for k in joint}
        if len(widths) != 1:
            raise ValueError(f"joint-space fields have different widths {sorted(widths)}")
        infos = {k: _info_of(k, self.fields) for k in arrays}
        defaults = dict(self.defaults or {})
        if "inputs" not in defaults:
            defaults["inputs"] = ("q_d,qd_d,qdd_d" if {"q_d", "qd_d", "qdd_d"} <= set(arrays)
                                  else ",".join(k for k in ("q", "qd", "qdd") if k in arrays))
        if "target" not in defaults:
            defaults["target"] = "tau_ff" if "tau_ff" in arrays else "tau"
        object.__setattr__(self, "data", MappingProxyType(arrays))
        object.__setattr__(self, "generation", MappingProxyType(dict(self.generation)))
        object.__setattr__(self, "fields", MappingProxyType(infos))
        object.__setattr__(self, "defaults", MappingProxyType(defaults))

    def __reduce__(self) -> tuple[Any, ...]:
        # the read-only mapping views do not pickle; rebuild (and re-validate) from plain
        # dicts, so a data set can be sent to other processes (multiprocessing, Dask)
        return (Dataset, (dict(self.data), dict(self.generation), dict(self.fields),
                          dict(self.defaults)))

    def __getattr__(self, name: str) -> NDArray[Any]:
        data = object.__getattribute__(self, "data")
        if name in data:
            return data[name]
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")

    def __getitem__(self, name: str) -> NDArray[Any]:
        try:
            return self.data[name]
        except KeyError:
            raise KeyError(f"no field {name!r}; fields: {list(self.data)}") from None

    def __len__(self) -> int:
        return int(self.data["t"].shape[0])

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return len(self)

    @property
    def n_joints(self) -> int:
        """Number of joints (width of the joint-space fields)."""
        return int(self.data[self.joint_fields[0]].shape[1])

    @property
    def joint_fields(self) -> tuple[str, ...]:
        """Names of the joint-space fields, in storage order."""
        return tuple(k for k in self.data if k not in CORE_FIELDS)

    @property
    def movements(self) -> NDArray[np.int64]:
        """The distinct movement indices present, ascending."""
        return np.unique(self.data["movement"])

    def subset(self, mask: NDArray[np.bool_], name: str) -> Dataset:
        """The samples where ``mask`` (N,) is True, as a new data set labelled ``name``."""
        m = np.asarray(mask, dtype=bool)
        if m.shape != (len(self),):
            raise ValueError(f"mask must have shape ({len(self)},), got {m.shape}")
        gen = dict(self.generation)
        gen["subset"] = name
        return Dataset({k: v[m] for k, v in self.data.items()}, gen, self.fields, self.defaults)

    @property
    def train(self) -> Dataset:
        """The training samples of the stored split."""
        return self.subset(~self.data["is_test"], "train")

    @property
    def test(self) -> Dataset:
        """The test samples of the stored split."""
        return self.subset(self.data["is_test"], "test")

    def field_names(self, names: str | Sequence[str]) -> list[str]:
        """``"q,qd"`` → ``["q", "qd"]``, each checked to be a joint-space field of this
        data set (the message lists the ones it has)."""
        keys = [s.strip() for s in names.split(",")] if isinstance(names, str) else list(names)
        if not keys or any(not k for k in keys):
            raise ValueError(f"no field names in {names!r}")
        bad = [k for k in keys if k not in self.joint_fields]
        if bad:
            raise ValueError(f"unknown joint-space field {', '.join(map(repr, bad))}; this data "
                             "set has: "
                             f"{', '.join(self.joint_fields)} (desired state of a simulated "
                             "set: q_d, qd_d, qdd_d; measured: q, qd, qdd)")
        return keys

    def stack(self, names: str | Sequence[str]) -> NDArray[np.float64]:
        """Joint-space fields side by side: ``"q,qd"`` → (N, 2·n_joints) float64."""
        return np.hstack([self.data[k] for k in self.field_names(names)]).astype(
            np.float64, copy=False)

    def inputs(self, names: str | Sequence[str] | None = None) -> NDArray[np.float64]:
        """Learner inputs, (N, n_joints·k); default ``defaults["inputs"]`` (the PUMA
        sets: the paper's desired (q, q̇, q̈); an imported log: measured q, q̇, q̈)."""
        return self.stack(self.defaults["inputs"] if names is None else names)

    def targets(self, names: str | Sequence[str] | None = None) -> NDArray[np.float64]:
        """Learner outputs, default ``defaults["target"]`` (PUMA: ``tau_ff``; a log: ``tau``)."""
        return self.stack(self.defaults["target"] if names is None else names)

    def header(self) -> dict[str, Any]:
        """The JSON header written by :func:`save_dataset`."""
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "n_samples": len(self),
            "n_joints": self.n_joints,
            "fields": {
                k: {
                    "description": info.description,
                    "units": info.units,
                    "source": info.source,
                    "method": info.method,
                    "shape": list(self.data[k].shape),
                    "dtype": str(self.data[k].dtype),
                }
                for k, info in self.fields.items()
            },
            "defaults": dict(self.defaults),
            "generation": dict(self.generation),
            "rlwpr_version": __version__,
        }


# --------------------------------------------------------------------------- file format


def save_dataset(path: str | os.PathLike[str], ds: Dataset) -> None:
    """Write ``ds`` to ``path`` (the ``.npz`` format of the module docstring), atomically
    (:func:`rlwpr._files.atomic_write`: a killed or interrupted save leaves the
    previous file, and no temporary file once the next save runs)."""
    header = json.dumps(ds.header(), indent=1, sort_keys=True)
    arrays = {k: np.ascontiguousarray(v) for k, v in ds.data.items()}
    atomic_write(path, lambda f: np.savez(f, header=np.array(header), **arrays))


def _field_specs(header: dict[str, Any], version: int) -> dict[str, tuple[FieldInfo, str, bool]]:
    """name → (info, dtype, is joint-space) of the fields a header declares."""
    if version == 1:
        from .puma import PUMA_FIELDS

        return {k: (_info_of(k, None), dt, kind == "joint")
                for k, (_, _, kind, dt) in PUMA_FIELDS.items()}
    fields = header.get("fields")
    if not isinstance(fields, dict) or not fields or len(fields) > _MAX_FIELDS:
        raise ValueError("'fields' in the header must be an object of 1 to "
                         f"{_MAX_FIELDS} fields")
    out = {}
    for k, spec in fields.items():
        if not isinstance(spec, dict):
            raise ValueError(f"field {k!r}: header entry is not an object")
        dt = spec.get("dtype")
        shape = spec.get("shape")
        if dt not in _DTYPES or not isinstance(shape, list) or len(shape) not in (1, 2):
            raise ValueError(f"field {k!r}: bad dtype {dt!r} or shape {shape!r} in the header")
        try:
            info = FieldInfo(str(spec.get("description", "")), str(spec.get("units", "")),
                             str(spec.get("source", "measured")), str(spec.get("method", "")))
        except ValueError as exc:
            raise ValueError(f"field {k!r}: {exc}") from None
        out[k] = (info, dt, len(shape) == 2)
    return out


def load_dataset(path: str | os.PathLike[str]) -> Dataset:
    """Read a data set written by :func:`save_dataset` (format version 1 or 2).

    Reads through :class:`rlwpr._files.NpzReader` (regular files only, sizes
    checked against the header before any array is read).

    Raises:
        ValueError: the file is missing, not an ``.npz`` archive, not an rlwpr
            data set, of another format version, or its arrays are
            inconsistent with the header (the message says which).
    """
    p = os.fspath(path)
    if not os.path.exists(p):
        raise ValueError(f"{p}: no such file")
    try:
        with NpzReader(p, "rlwpr data set") as z:
            names = z.names
            if "header" not in names:
                raise ValueError("no 'header' entry: not an rlwpr data set")
            try:
                header = json.loads(z.read_text("header"))
            except (json.JSONDecodeError, RecursionError) as exc:
                raise ValueError(f"'header' is not valid JSON ({exc})") from None
            if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
                fmt = header.get("format") if isinstance(header, dict) else None
                hint = " (it is an rlwpr model file)" if fmt == "rlwpr-model" else ""
                raise ValueError(f"format is {fmt!r}, expected {FORMAT_NAME!r}{hint}")
            version = header.get("version")
            if isinstance(version, bool) or version not in READ_VERSIONS:
                raise ValueError(
                    f"format version {version!r} is not supported "
                    f"(this rlwpr reads versions {', '.join(map(str, READ_VERSIONS))})"
                )
            specs = _field_specs(header, version)
            unknown = names - set(specs) - {"header"}
            missing = set(specs) - names
            if unknown or missing:
                raise ValueError(
                    f"arrays do not match the format: missing {sorted(missing)}, "
                    f"unexpected {sorted(unknown)}"
                )
            n = header.get("n_samples")
            if isinstance(n, bool) or not isinstance(n, int) or n < 0:
                raise ValueError(f"invalid n_samples {n!r} in the header")
            data = {}
            for k, (_, dt, joint) in specs.items():
                shape, _ = z.info(k)
                if shape[:1] != (n,):
                    raise ValueError(f"arrays do not have the header's n_samples={n!r} rows "
                                     f"({k} has shape {shape})")
                data[k] = z.read(k, _DTYPES[dt], (n, None) if joint else (n,))
    except ValueError as exc:
        msg = str(exc)
        if msg.startswith(repr(p)):
            raise
        raise ValueError(f"{p}: not a valid rlwpr data set: {exc}") from None
    except OSError as exc:
        raise ValueError(f"{p}: corrupt or unreadable data set file: {exc}") from None
    gen = header.get("generation", {})
    defaults = header.get("defaults") if version >= 2 else None
    if not isinstance(gen, dict):
        raise ValueError(f"{p}: 'generation' in the header is not an object")
    if defaults is not None and not (isinstance(defaults, dict) and all(
            isinstance(v, str) for v in defaults.values())):
        raise ValueError(f"{p}: 'defaults' in the header is not an object of strings")
    try:
        ds = Dataset(data, gen, {k: s[0] for k, s in specs.items()}, defaults)
        ds.inputs()  # the defaults name fields it has
        ds.targets()
    except ValueError as exc:
        raise ValueError(f"{p}: not a valid rlwpr data set: {exc}") from None
    return ds
