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

Each field's provenance (``source`` "simulated") and the generation
parameters are stored with it; the file format is :mod:`rlwpr.data.format`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from .format import Dataset, FieldInfo

__all__ = [
    "PUMA_FIELDS",
    "PUMA_FIELD_INFO",
    "make_dataset",
    "plan_movement_lengths",
]

_SAMPLE_RATE_HZ = 100.0
_STEP_S = 1e-3
_RECORD_EVERY = 10

#: name → (description, units, kind, dtype); kind "scalar" is (N,), "joint" is (N, n_joints).
PUMA_FIELDS: Mapping[str, tuple[str, str, str, str]] = MappingProxyType({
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

#: The PUMA fields' :class:`~rlwpr.data.format.FieldInfo` (source "simulated"; the
#: split fields "derived").
PUMA_FIELD_INFO: Mapping[str, FieldInfo] = MappingProxyType({
    k: FieldInfo(d, u, "derived" if k in ("movement", "is_test") else "simulated")
    for k, (d, u, _, _) in PUMA_FIELDS.items()
})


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
    from ..robots import puma560
    from ..sim import PDFeedforward, Plant, Trajectory, bandwidth_gains, simulate
    from ..sim.trajectory import reaching_movements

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
    generation["split"] = {"method": "whole movements, random (seeded)", "n_test": n_test}
    return Dataset(data, generation, PUMA_FIELD_INFO,
                   {"inputs": "q_d,qd_d,qdd_d", "target": "tau_ff"})
