"""Learning data sets from the simulated PUMA 560 (the paper's experiment E1).

Generation (:func:`make_dataset`). The robot performs a chain of
minimum-jerk reaching movements between random targets (uniform inside the
joint limits shrunk by 10 %, durations uniform in [1, 3] s on the 10 ms
sample grid), starting at rest at the nominal pose ``qn``. It is tracked in
closed loop at 1 kHz (RK4, see :mod:`rlwpr.sim.simulate`) by

    τ = τ_FF + K_P (q_d − q) + K_D (q̇_d − q̇) + ĝ(q)        (paper eq. 1-2)

with τ_FF the recursive Newton-Euler feed-forward of the *nominal* model on
the desired state (eq. 3, gravity-free), ĝ the nominal gravity at the
measured configuration, and constant diagonal gains ``K_P = b_ii ω²``,
``K_D = 2ζ sqrt(K_P b_ii)`` (ω = 2π·``bandwidth_hz``, ζ = ``damping_ratio``,
b_ii the nominal joint inertia at ``qn``). The true plant is the nominal
PUMA 560 unless a payload or a friction scale is given. Samples are taken at
100 Hz (every 10th step). The data set is split by whole movements: a random
subset of the movements, totalling exactly ``n_test`` samples, is the test set;
train and test movements are interleaved in time.

Fields (``N`` samples; joint-space fields are (N, 6)):

=========  ================================================================  =========
name       content                                                           units
=========  ================================================================  =========
t          time of the sample since the start of the run, (N,)               s
movement   index of the reaching movement, in order of execution, (N,)       —
is_test    True for samples of test-set movements, (N,)                      —
q_d        desired joint positions (minimum-jerk profile)                    rad
qd_d       desired joint velocities (analytic)                               rad/s
qdd_d      desired joint accelerations (analytic)                            rad/s²
q          measured (true plant) joint positions                             rad
qd         measured joint velocities                                         rad/s
qdd        plant joint accelerations at t under the applied torque           rad/s²
tau        joint torque applied over [t, t + 1 ms): τ_FF + τ_FB of eq. 1-2   N m
g          nominal gravity torque ĝ(q) at the measured q (part of τ_FB)      N m
tau_ff     eq. 3 on the desired state with the plant's dynamics:             N m
           B(q_d)q̈_d + C(q_d, q̇_d)q̇_d + F q̇_d (+ the plant's Coulomb
           term, see rlwpr.sim.plant, if simulated) —
           the gravity-free torque a feed-forward must supply; the
           default learning target
=========  ================================================================  =========

Note the paper's notation: ``q`` is the measured configuration and ``q_d``
the desired one. The paper's learners take the *desired* state as input:
``ds.inputs("q_d,qd_d,qdd_d")`` (LWPR, 18-D) or ``ds.inputs("q_d,qd_d")``
(RLWPR, 12-D), with ``ds.targets()`` (= ``tau_ff``) as output.

File format (:func:`save_dataset`, :func:`load_dataset`): a NumPy ``.npz``
archive holding one array per field under its name (float64; ``movement``
int64; ``is_test`` bool) plus ``header``, a 0-d unicode array containing a
JSON object::

    {"format": "rlwpr-dataset", "version": 1,
     "n_samples": N, "n_joints": 6,
     "fields": {name: {"description": ..., "units": ..., "shape": [...], "dtype": ...}},
     "generation": {...the make_dataset parameters...},
     "rlwpr_version": "..."}

It is read with ``allow_pickle=False``: no pickled object is ever stored or loaded.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import __version__
from ._files import NpzReader, atomic_write

__all__ = [
    "FIELDS",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "Dataset",
    "load_dataset",
    "make_dataset",
    "plan_movement_lengths",
    "save_dataset",
]

FORMAT_NAME = "rlwpr-dataset"
FORMAT_VERSION = 1
_SAMPLE_RATE_HZ = 100.0
_STEP_S = 1e-3
_RECORD_EVERY = 10

#: name → (description, units, kind, dtype); kind "scalar" is (N,), "joint" is (N, n_joints).
FIELDS: Mapping[str, tuple[str, str, str, str]] = MappingProxyType({
    "t": ("time of the sample since the start of the run", "s", "scalar", "float64"),
    "movement": ("index of the reaching movement, in order of execution", "", "scalar", "int64"),
    "is_test": ("sample belongs to a test-set movement", "", "scalar", "bool"),
    "q_d": ("desired joint positions (minimum-jerk profile)", "rad", "joint", "float64"),
    "qd_d": ("desired joint velocities (analytic)", "rad/s", "joint", "float64"),
    "qdd_d": ("desired joint accelerations (analytic)", "rad/s^2", "joint", "float64"),
    "q": ("measured (true plant) joint positions", "rad", "joint", "float64"),
    "qd": ("measured joint velocities", "rad/s", "joint", "float64"),
    "qdd": ("plant joint accelerations at t under the applied torque", "rad/s^2", "joint",
            "float64"),
    "tau": ("joint torque applied over [t, t+1 ms): tau_FF + tau_FB of eq. 1-2 (PD + nominal "
            "gravity + nominal RNE feed-forward on the desired state)", "N m", "joint", "float64"),
    "g": ("nominal gravity torque g(q) at the measured q, as used in the feedback (eq. 2)",
          "N m", "joint", "float64"),
    "tau_ff": ("eq. 3 on the desired state with the plant's dynamics: B(q_d) qdd_d + "
               "C(q_d, qd_d) qd_d + F qd_d (+ Coulomb friction if simulated); the gravity-free "
               "torque a feed-forward must supply (default learning target)", "N m", "joint",
               "float64"),
})


@dataclass(frozen=True, eq=False)
class Dataset:
    """A data set: per-sample arrays (see :data:`FIELDS`) and its generation parameters.

    Fields are available as ``ds["q_d"]`` or ``ds.q_d``. ``ds.train`` and
    ``ds.test`` are the two halves of the split by whole movements.
    """

    data: Mapping[str, NDArray[Any]]
    generation: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        missing = [k for k in FIELDS if k not in self.data]
        extra = [k for k in self.data if k not in FIELDS]
        if missing or extra:
            raise ValueError(f"data set fields: missing {missing}, unexpected {extra}")
        arrays: dict[str, NDArray[Any]] = {}
        n = None
        for k, (_, _, kind, dtype) in FIELDS.items():
            a = np.asarray(self.data[k])
            if a.dtype != np.dtype(dtype):
                raise ValueError(f"field {k!r} must have dtype {dtype}, got {a.dtype}")
            if n is None:
                n = a.shape[0] if a.ndim >= 1 else -1
            if (kind == "scalar" and a.shape != (n,)) or (kind == "joint" and (
                a.ndim != 2 or a.shape[0] != n
            )):
                raise ValueError(f"field {k!r} has shape {a.shape}, inconsistent with N={n}")
            if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                raise ValueError(f"field {k!r} contains NaN or inf")
            a = a.copy() if a.flags.writeable else a
            a.setflags(write=False)
            arrays[k] = a
        widths = {arrays[k].shape[1] for k, v in FIELDS.items() if v[2] == "joint"}
        if len(widths) != 1:
            raise ValueError(f"joint-space fields have different widths {sorted(widths)}")
        object.__setattr__(self, "data", MappingProxyType(arrays))
        object.__setattr__(self, "generation", MappingProxyType(dict(self.generation)))

    def __reduce__(self) -> tuple[Any, ...]:
        # the read-only mapping views do not pickle; rebuild (and re-validate) from plain
        # dicts, so a data set can be sent to other processes (multiprocessing, Dask)
        return (Dataset, (dict(self.data), dict(self.generation)))

    def __getattr__(self, name: str) -> NDArray[Any]:
        data = object.__getattribute__(self, "data")
        if name in FIELDS:
            return data[name]
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")

    def __getitem__(self, name: str) -> NDArray[Any]:
        try:
            return self.data[name]
        except KeyError:
            raise KeyError(f"no field {name!r}; fields: {list(FIELDS)}") from None

    def __len__(self) -> int:
        return int(self.data["t"].shape[0])

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return len(self)

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return int(self.data["q"].shape[1])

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
        return Dataset({k: v[m] for k, v in self.data.items()}, gen)

    @property
    def train(self) -> Dataset:
        """The training movements."""
        return self.subset(~self.data["is_test"], "train")

    @property
    def test(self) -> Dataset:
        """The test movements."""
        return self.subset(self.data["is_test"], "test")

    def stack(self, names: str | Sequence[str]) -> NDArray[np.float64]:
        """Joint-space fields side by side: ``"q_d,qd_d"`` → (N, 12) float64."""
        keys = [s.strip() for s in names.split(",")] if isinstance(names, str) else list(names)
        if not keys or any(not k for k in keys):
            raise ValueError(f"no field names in {names!r}")
        for k in keys:
            if k not in FIELDS or FIELDS[k][2] != "joint":
                joint = [f for f, v in FIELDS.items() if v[2] == "joint"]
                raise ValueError(
                    f"unknown joint-space field {k!r}; fields: {joint} (desired state: q_d, "
                    "qd_d, qdd_d; measured: q, qd, qdd)"
                )
        return np.hstack([self.data[k] for k in keys]).astype(np.float64, copy=False)

    def inputs(self, names: str | Sequence[str] = "q_d,qd_d,qdd_d") -> NDArray[np.float64]:
        """Learner inputs, (N, 6·k); default the paper's 18-D desired (q, q̇, q̈)."""
        return self.stack(names)

    def targets(self, names: str | Sequence[str] = "tau_ff") -> NDArray[np.float64]:
        """Learner outputs, default ``tau_ff`` (eq. 3, gravity-free) (N, 6)."""
        return self.stack(names)

    def header(self) -> dict[str, Any]:
        """The JSON header written by :func:`save_dataset`."""
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "n_samples": len(self),
            "n_joints": self.n_joints,
            "fields": {
                k: {
                    "description": d,
                    "units": u,
                    "shape": list(self.data[k].shape),
                    "dtype": dt,
                }
                for k, (d, u, _, dt) in FIELDS.items()
            },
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


_DTYPES = {"float64": np.float64, "int64": np.int64, "bool": np.bool_}


def load_dataset(path: str | os.PathLike[str]) -> Dataset:
    """Read a data set written by :func:`save_dataset`.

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
            if header.get("version") != FORMAT_VERSION:
                raise ValueError(
                    f"format version {header.get('version')!r} is not supported "
                    f"(this rlwpr reads version {FORMAT_VERSION})"
                )
            unknown = names - set(FIELDS) - {"header"}
            missing = set(FIELDS) - names
            if unknown or missing:
                raise ValueError(
                    f"arrays do not match the format: missing {sorted(missing)}, "
                    f"unexpected {sorted(unknown)}"
                )
            n = header.get("n_samples")
            if isinstance(n, bool) or not isinstance(n, int) or n < 0:
                raise ValueError(f"invalid n_samples {n!r} in the header")
            data = {}
            for k, (_, _, kind, dt) in FIELDS.items():
                shape, _ = z.info(k)
                if shape[:1] != (n,):
                    raise ValueError(f"arrays do not have the header's n_samples={n!r} rows "
                                     f"({k} has shape {shape})")
                want = (n,) if kind == "scalar" else (n, None)
                data[k] = z.read(k, _DTYPES[dt], want)
    except ValueError as exc:
        msg = str(exc)
        if msg.startswith(repr(p)):
            raise
        raise ValueError(f"{p}: not a valid rlwpr data set: {exc}") from None
    except OSError as exc:
        raise ValueError(f"{p}: corrupt or unreadable data set file: {exc}") from None
    gen = header.get("generation", {})
    if not isinstance(gen, dict):
        raise ValueError(f"{p}: 'generation' in the header is not an object")
    try:
        return Dataset(data, gen)
    except ValueError as exc:
        raise ValueError(f"{p}: not a valid rlwpr data set: {exc}") from None


# --------------------------------------------------------------------------- generation


def plan_movement_lengths(
    rng: np.random.Generator, total: int, min_len: int = 100, max_len: int = 300
) -> NDArray[np.int64]:
    """Movement lengths in samples, each in [min_len, max_len], summing exactly to ``total``.

    Lengths are drawn uniformly (integers, i.e. durations 1-3 s on the 10 ms
    grid) until they reach ``total``; the overshoot is then taken off the last
    movements (none shorter than ``min_len``), so only the last one or two
    lengths deviate from the uniform draw.
    """
    if total < min_len:
        raise ValueError(f"need at least {min_len} samples (one movement), got {total}")
    lengths: list[int] = []
    s = 0
    while s < total:
        k = int(rng.integers(min_len, max_len + 1))
        lengths.append(k)
        s += k
    excess = s - total
    for i in range(len(lengths) - 1, -1, -1):
        if excess == 0:
            break
        cut = min(excess, lengths[i] - min_len)
        lengths[i] -= cut
        excess -= cut
    if excess:  # only possible when total < min_len, rejected above
        raise AssertionError("could not plan movement lengths")
    return np.array(lengths, dtype=np.int64)


def make_dataset(
    n_samples: int = 50_000,
    seed: int = 0,
    n_test: int = 5_000,
    *,
    bandwidth_hz: float = 3.0,
    damping_ratio: float = 0.7,
    duration_range: tuple[float, float] = (1.0, 3.0),
    shrink: float = 0.1,
    coulomb: bool = False,
    plant_payload_mass: float = 0.0,
    plant_payload_com: Sequence[float] = (0.0, 0.0, 0.0),
    plant_friction_scale: float = 1.0,
    integrator: str = "rk4",
    progress: Callable[[int], object] | None = None,
) -> Dataset:
    """Generate a PUMA 560 reaching data set (see the module docstring).

    Args:
        n_samples: total number of 100 Hz samples (train + test).
        seed: seed of ``numpy.random.default_rng``: the same seed gives identical arrays.
        n_test: samples in the test set (whole movements); 0 for none.
        bandwidth_hz, damping_ratio: PD gains (per-joint natural frequency, damping ratio).
        duration_range: movement durations [s] (uniform on the 10 ms grid).
        shrink: fraction of each joint range excluded from the targets (half at each end).
        coulomb: simulate Coulomb friction in the plant, with the plant's default
            smoothing (then ``tau_ff`` includes it; the controller's feed-forward does not).
        plant_payload_mass, plant_payload_com: payload of the true plant [kg], [m]
            (end-effector frame); the controller's nominal model has none.
        plant_friction_scale: scales the plant's friction coefficients.
        integrator: ``"rk4"`` or ``"euler"`` (see :func:`rlwpr.sim.simulate`).
        progress: called with numbers of simulated 1 kHz steps as they are done.

    Returns:
        The :class:`Dataset`, ``n_samples`` samples of which ``n_test`` in the test set.
    """
    from .robots import puma560
    from .sim import PDFeedforward, Plant, Trajectory, bandwidth_gains, simulate
    from .sim.trajectory import reaching_movements

    n_samples, n_test = int(n_samples), int(n_test)
    if n_test < 0 or n_test >= n_samples:
        raise ValueError(f"n_test must be in [0, n_samples), got {n_test} of {n_samples}")
    dmin, dmax = duration_range
    min_len = round(dmin * _SAMPLE_RATE_HZ)
    max_len = round(dmax * _SAMPLE_RATE_HZ)
    if not 1 <= min_len <= max_len:
        raise ValueError(f"bad duration_range {duration_range}")

    rng = np.random.default_rng(seed)
    nominal = puma560()
    true = puma560(
        payload_mass=plant_payload_mass,
        payload_com=plant_payload_com,
        friction_scale=plant_friction_scale,
    )
    train_len = plan_movement_lengths(rng, n_samples - n_test, min_len, max_len)
    test_len = (
        plan_movement_lengths(rng, n_test, min_len, max_len) if n_test else np.zeros(0, np.int64)
    )
    lengths = np.concatenate([train_len, test_len])
    test_flag = np.concatenate([np.zeros(len(train_len), bool), np.ones(len(test_len), bool)])
    order = rng.permutation(len(lengths))
    lengths, test_flag = lengths[order], test_flag[order]

    q_start = nominal.qn
    durations = lengths / _SAMPLE_RATE_HZ
    movements = list(
        reaching_movements(rng, q_start, nominal.qlim, durations=list(durations), shrink=shrink)
    )
    trajectory = Trajectory(movements)

    kp, kd = bandwidth_gains(nominal, bandwidth_hz, damping_ratio)
    controller = PDFeedforward(nominal, kp, kd, feedforward=True, gravity_compensation=True,
                               viscous=True, coulomb=False)
    plant = Plant(true, viscous=True, coulomb=coulomb, gravity=True)
    rec = simulate(
        plant, controller, trajectory, duration=n_samples / _SAMPLE_RATE_HZ, q0=q_start,
        qd0=np.zeros(nominal.n), t0=0.0, dt=_STEP_S, record_every=_RECORD_EVERY,
        integrator=integrator,  # type: ignore[arg-type]
        progress=progress,
    )
    if len(rec) != n_samples:  # pragma: no cover - guarded by construction
        raise AssertionError(f"recorded {len(rec)} samples, expected {n_samples}")
    movement = np.repeat(np.arange(len(lengths), dtype=np.int64), lengths)
    data = {
        "t": np.arange(n_samples, dtype=np.float64) / _SAMPLE_RATE_HZ,
        "movement": movement,
        "is_test": np.repeat(test_flag, lengths),
        "q_d": rec.q_d,
        "qd_d": rec.qd_d,
        "qdd_d": rec.qdd_d,
        "q": rec.q,
        "qd": rec.qd,
        "qdd": rec.qdd,
        "tau": rec.tau,
        "g": nominal.gravity(rec.q),
        # eq. 3 with the plant's own friction law (viscous, + smoothed Coulomb if simulated)
        "tau_ff": true.feedforward(rec.q_d, rec.qd_d, rec.qdd_d, viscous=False)
        + plant.friction(rec.qd_d),
    }
    generation = {
        "robot": "puma560",
        "seed": int(seed),
        "n_samples": n_samples,
        "n_train": n_samples - n_test,
        "n_test": n_test,
        "n_movements": len(lengths),
        "sample_rate_hz": _SAMPLE_RATE_HZ,
        "control_rate_hz": 1.0 / _STEP_S,
        "integrator": integrator,
        "controller": "PD + nominal gravity g(q) + nominal RNE feed-forward on desired (eq. 1-2)",
        "kp": kp.tolist(),
        "kd": kd.tolist(),
        "bandwidth_hz": float(bandwidth_hz),
        "damping_ratio": float(damping_ratio),
        "trajectory": "minimum-jerk reaching movements between uniform random targets",
        "duration_range_s": [float(dmin), float(dmax)],
        "limit_shrink": float(shrink),
        "q_start": q_start.tolist(),
        "plant_viscous": True,
        "plant_coulomb": bool(coulomb),
        "plant_coulomb_smoothing_rad_s": plant.coulomb_smoothing,
        "plant_payload_mass": float(plant_payload_mass),
        "plant_payload_com": [float(x) for x in plant_payload_com],
        "plant_friction_scale": float(plant_friction_scale),
    }
    return Dataset(data, generation)
