"""A synthetic robot log with known accelerations: a 7-DoF arm "logged" at 1 kHz.

For tests, the docs and for choosing the q̈ estimator by measurement: the true
q̈ is known, so an estimator's error can be measured against the truth, and
the log has the defects of a real one (measurement noise, jittered time
stamps, stale rows, no q̈ column).

The arm (:func:`seven_dof_arm`) is a made-up 7-joint serial arm of the size of
a light-weight manipulator (standard DH, link masses 0.4-3 kg, viscous and
smoothed Coulomb friction); it is not any real robot's identified model. Its
joint paths are sums of sinusoids with random frequencies in
``[0.1, max_freq_hz]`` Hz (amplitude ∝ 1/frequency, inside ±60 % of the joint
range), so q, q̇, q̈ are analytic. The torque is the exact inverse dynamics
τ = B(q)q̈ + C(q, q̇)q̇ + g(q) + F_v q̇ + F_c tanh(q̇ / 0.02) (Pinocchio RNE), as
the motors of a perfectly tracking arm would apply.

Logging defects (:func:`synthetic_log`): each sample is taken at a jittered
instant t_n = n·dt + ε_n (ε uniform in ±``jitter``·dt/2; the stamp is t_n and
the values are those at t_n), Gaussian noise on q, q̇, τ, and a fraction
``stale`` of rows that repeat the previous row's values under a new stamp
(a logger that missed an update).
"""

from __future__ import annotations

import csv
import os
from math import pi

import numpy as np
from numpy.typing import NDArray

__all__ = ["seven_dof_arm", "synthetic_log", "write_csv"]

FloatArray = NDArray[np.float64]
_COULOMB_SMOOTH = 0.02


def seven_dof_arm():  # -> rlwpr.robots.Robot (Pinocchio needed)
    """The made-up 7-DoF arm of the module docstring, as a :class:`rlwpr.robots.Robot`."""
    from ..robots.dh import DHLink, build_dh_model
    from ..robots.model import Robot

    h = pi / 2
    spec = [  # d, alpha, mass, com (distal DH frame), principal inertia, limit
        (0.31, h, 2.7, (0.0, -0.03, 0.12), (0.02, 0.02, 0.006), 2.9),
        (0.0, -h, 2.7, (0.0, 0.03, 0.08), (0.02, 0.02, 0.006), 2.0),
        (0.40, -h, 2.5, (0.0, 0.03, 0.12), (0.02, 0.02, 0.005), 2.9),
        (0.0, h, 2.5, (0.0, -0.03, 0.08), (0.02, 0.02, 0.005), 2.0),
        (0.39, h, 1.7, (0.0, -0.02, 0.10), (0.01, 0.01, 0.003), 2.9),
        (0.0, -h, 1.6, (0.0, 0.0, 0.0), (0.004, 0.004, 0.003), 2.0),
        (0.08, 0.0, 0.4, (0.0, 0.0, 0.02), (0.0005, 0.0005, 0.0008), 2.9),
    ]
    links = [DHLink(d=d, a=0.0, alpha=al, m=m, r=r, I=inn, qlim=(-lim, lim))
             for d, al, m, r, inn, lim in spec]
    model, ee = build_dh_model(links, name="synthetic7")
    return Robot(
        name="synthetic 7-DoF arm", pin_model=model, ee_frame=ee,
        viscous=np.array([0.8, 0.8, 0.5, 0.5, 0.3, 0.2, 0.1]),
        coulomb_pos=np.array([0.6, 0.6, 0.4, 0.4, 0.2, 0.2, 0.1]),
        coulomb_neg=-np.array([0.6, 0.6, 0.4, 0.4, 0.2, 0.2, 0.1]),
        qlim=np.array([[-s[5] for s in spec], [s[5] for s in spec]]),
        poses={"qz": np.zeros(7)},
    )


def _paths(rng: np.random.Generator, t: FloatArray, qlim: FloatArray, n_sines: int,
           max_freq_hz: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    n = qlim.shape[1]
    f = rng.uniform(0.1, max_freq_hz, size=(n_sines, n))
    ph = rng.uniform(0, 2 * pi, size=(n_sines, n))
    amp = 1.0 / f
    amp *= 0.6 * 0.5 * (qlim[1] - qlim[0]) / amp.sum(0) * rng.uniform(0.5, 1.0, n)
    w = 2 * pi * f
    arg = w[None] * t[:, None, None] + ph[None]
    q = (amp * np.sin(arg)).sum(1)
    qd = (amp * w * np.cos(arg)).sum(1)
    qdd = (-amp * w**2 * np.sin(arg)).sum(1)
    return q, qd, qdd


def synthetic_log(
    seconds: float = 60.0,
    rate_hz: float = 1000.0,
    seed: int = 0,
    *,
    n_trajectories: int = 1,
    noise_q: float = 1e-4,
    noise_qd: float = 0.01,
    noise_tau: float = 0.1,
    jitter: float = 0.2,
    stale: float = 0.01,
    n_sines: int = 4,
    max_freq_hz: float = 1.0,
) -> dict[str, FloatArray]:
    """Columns of a synthetic log (module docstring): ``t`` (s, within each trajectory),
    ``traj``, ``q``, ``qd``, ``tau`` (n, 7) as logged, and ``qdd_true``, ``qd_true``,
    ``q_true``, ``tau_true`` (noise-free, at the stamps; stale rows keep the values they
    repeat). ``seconds`` is per trajectory; every trajectory has its own random path."""
    rng = np.random.default_rng(seed)
    robot = seven_dof_arm()
    dt = 1.0 / rate_hz
    n = round(seconds * rate_hz)
    cols: dict[str, list[FloatArray]] = {k: [] for k in (
        "t", "traj", "q", "qd", "tau", "q_true", "qd_true", "qdd_true", "tau_true")}
    c = robot.coulomb_pos
    for k in range(n_trajectories):
        t = dt * np.arange(n) + rng.uniform(-0.5, 0.5, n) * jitter * dt
        t[0] = 0.0
        q, qd, qdd = _paths(rng, t, robot.qlim, n_sines, max_freq_hz)
        tau = robot.inverse_dynamics(q, qd, qdd, viscous=True) + c * np.tanh(qd / _COULOMB_SMOOTH)
        rows = np.arange(n)
        rep = rng.random(n) < stale
        rep[0] = False
        src = rows.copy()
        for i in np.flatnonzero(rep):  # a stale row repeats the previous row as logged
            src[i] = src[i - 1]
        zq, zqd, ztau = (rng.standard_normal((n, 7)) * s for s in (noise_q, noise_qd, noise_tau))
        cols["t"].append(t)
        cols["traj"].append(np.full(n, k, dtype=np.float64))
        cols["q"].append((q + zq)[src])
        cols["qd"].append((qd + zqd)[src])
        cols["tau"].append((tau + ztau)[src])
        for name, v in (("q_true", q), ("qd_true", qd), ("qdd_true", qdd), ("tau_true", tau)):
            cols[name].append(v[src])
    return {k: np.concatenate(v) for k, v in cols.items()}


def write_csv(path: str | os.PathLike[str], log: dict[str, FloatArray],
              trajectory: bool = True) -> None:
    """Write the logged columns (t, traj, q1.., qd1.., tau1..) as a CSV with a header,
    values with 17 significant digits (exact round trip)."""
    n_j = log["q"].shape[1]
    header = (["traj"] if trajectory else []) + ["t"] + [
        f"{p}{j + 1}" for p in ("q", "qd", "tau") for j in range(n_j)]
    body = np.column_stack(([log["traj"]] if trajectory else []) + [log["t"], log["q"],
                                                                    log["qd"], log["tau"]])
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for row in body:
            w.writerow([repr(float(v)) for v in row])
