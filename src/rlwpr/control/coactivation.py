"""Coactivation-scheduled joint stiffness and damping (the paper's eq. 2 gains).

The paper's coactivation-based compliance control (Section II, after [1])
makes the feedback gains functions of a coactivation level c, the analogue
of antagonistic muscle co-contraction: more coactivation, stiffer and more
viscous joints. The paper does not give K_P(c) and K_D(c). **Our assumption**
(``puma560-and-experiments.md`` §2), diagonal gains, per joint i::

    K_P,i(c) = K_P,min,i + c·(K_P,max,i − K_P,min,i)          c ∈ [0, 1]
    K_D,i(c) = 2ζ·sqrt(K_P,i(c)·b_ii)

with b_ii the joint's nominal inertia (armature included) at a nominal pose
and ζ a constant damping ratio (0.7 by default). :meth:`CoactivationGains.from_bandwidth`
chooses K_P,min/max from joint natural frequencies at c = 0 and c = 1:
``K_P = b_ii·(2π f)²``. The defaults, 1.5 Hz at c = 0 and 4 Hz at c = 1, give
sqrt((1.5² + 4²)/2) = 3.02 Hz at c = 0.5 — compliant gains, which is what
makes the feed-forward term matter.

c may be a constant, one value per joint, or a schedule: any callable
``c(t) -> float | (n,)`` of time [s] (:func:`as_schedule`, :func:`linear_ramp`,
:func:`piecewise_constant`). Values outside [0, 1] are an error.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._files import save_figure

__all__ = [
    "Coactivation",
    "CoactivationGains",
    "Schedule",
    "as_schedule",
    "linear_ramp",
    "piecewise_constant",
    "plot_gains",
]

FloatArray = NDArray[np.float64]

#: A coactivation schedule: time [s] → c (scalar or (n,)) in [0, 1].
Schedule = Callable[[float], float | ArrayLike]
#: What controllers accept as coactivation: a constant (scalar or (n,)) or a :data:`Schedule`.
Coactivation = float | ArrayLike | Schedule


def _check_c(c: float | ArrayLike, n: int) -> FloatArray | float:
    if isinstance(c, float | int) and not isinstance(c, bool):
        v = float(c)
        if not 0.0 <= v <= 1.0:  # also rejects NaN
            raise ValueError(f"coactivation c must be in [0, 1], got {v}")
        return v
    a = np.asarray(c, dtype=np.float64)
    if a.ndim == 0:
        return _check_c(float(a), n)
    if a.shape != (n,):
        raise ValueError(f"coactivation c must be a scalar or have shape ({n},), got {a.shape}")
    if not np.all((a >= 0.0) & (a <= 1.0)):
        raise ValueError(f"coactivation c must be in [0, 1], got {a}")
    return a


@dataclass(frozen=True, eq=False)
class CoactivationGains:
    """Diagonal gains K_P(c), K_D(c) of the coactivation-based compliance control.

    Attributes:
        kp_min: (n,) stiffness at c = 0 [N m/rad].
        kp_max: (n,) stiffness at c = 1 [N m/rad] (≥ kp_min).
        inertia: (n,) nominal joint inertias b_ii, armature included [kg m²].
        damping_ratio: ζ, the constant damping ratio of ``K_D = 2ζ sqrt(K_P b_ii)``.
    """

    kp_min: FloatArray
    kp_max: FloatArray
    inertia: FloatArray
    damping_ratio: float = 0.7

    def __post_init__(self) -> None:
        arrs = []
        for name in ("kp_min", "kp_max", "inertia"):
            a = np.array(getattr(self, name), dtype=np.float64)
            if a.ndim != 1 or not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be a finite 1-D array, got {a!r}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
            arrs.append(a)
        if len({a.shape for a in arrs}) != 1:
            raise ValueError("kp_min, kp_max and inertia must have the same shape")
        if np.any(self.kp_min < 0) or np.any(self.kp_max < self.kp_min):
            raise ValueError("need 0 <= kp_min <= kp_max")
        if np.any(self.inertia <= 0):
            raise ValueError("inertia must be > 0")
        z = float(self.damping_ratio)
        if not (math.isfinite(z) and z >= 0):
            raise ValueError(f"damping_ratio must be finite and >= 0, got {z}")
        object.__setattr__(self, "damping_ratio", z)
        object.__setattr__(self, "_dkp", self.kp_max - self.kp_min)
        object.__setattr__(self, "_kd_factor", 2.0 * z * np.sqrt(self.inertia))

    @classmethod
    def from_bandwidth(
        cls,
        robot: object,
        f_min: float = 1.5,
        f_max: float = 4.0,
        damping_ratio: float = 0.7,
        q_nominal: ArrayLike | None = None,
    ) -> CoactivationGains:
        """Gains whose joint natural frequency is ``f_min`` at c = 0 and ``f_max`` at c = 1.

        ``K_P,min/max = b_ii (2π f_min/max)²`` with b_ii = ``robot.nominal_inertia(q_nominal)``
        (default pose: the robot's ``qn``). ``robot`` is a :class:`rlwpr.robots.Robot`.

        Args:
            f_min, f_max: natural frequencies [Hz], 0 < f_min <= f_max.
            damping_ratio: ζ.
            q_nominal: pose (n,) [rad] at which b_ii is taken.
        """
        if not (0 < f_min <= f_max and math.isfinite(f_max)):
            raise ValueError(f"need 0 < f_min <= f_max, got {f_min}, {f_max}")
        b = np.asarray(robot.nominal_inertia(q_nominal), dtype=np.float64)  # type: ignore[attr-defined]
        w0, w1 = 2 * math.pi * f_min, 2 * math.pi * f_max
        return cls(b * w0**2, b * w1**2, b, damping_ratio)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.inertia.shape[0])

    def kp(self, c: float | ArrayLike) -> FloatArray:
        """Stiffness K_P(c) (n,) [N m/rad] at coactivation c (scalar or (n,), in [0, 1])."""
        cc = _check_c(c, self.n)
        return self.kp_min + cc * self._dkp  # type: ignore[attr-defined]

    def kd(self, c: float | ArrayLike) -> FloatArray:
        """Damping K_D(c) = 2ζ sqrt(K_P(c) b_ii) (n,) [N m s/rad]."""
        return self._kd_factor * np.sqrt(self.kp(c))  # type: ignore[attr-defined]

    def gains(self, c: float | ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(K_P(c), K_D(c)), each (n,)."""
        kp = self.kp(c)
        return kp, self._kd_factor * np.sqrt(kp)  # type: ignore[attr-defined]

    def natural_frequency(self, c: float | ArrayLike) -> FloatArray:
        """Joint natural frequency sqrt(K_P(c)/b_ii)/(2π) (n,) [Hz]."""
        return np.sqrt(self.kp(c) / self.inertia) / (2 * math.pi)

    def static_deflection(self, c: float | ArrayLike, torque: ArrayLike) -> FloatArray:
        """Steady joint deflection K_P(c)⁻¹·τ_ext (n,) [rad] under a constant joint torque [N m]
        (the PD's integral-free steady state; the sign is that of the push)."""
        return np.asarray(torque, dtype=np.float64) / self.kp(c)


def as_schedule(c: float | ArrayLike | Schedule) -> Schedule:
    """A constant c (scalar or (n,)) as a schedule; a callable is returned unchanged."""
    if callable(c):
        return c
    value = c if isinstance(c, float | int) else np.array(c, dtype=np.float64)

    def constant(t: float) -> float | ArrayLike:
        return value

    return constant


def linear_ramp(c0: float, c1: float, t0: float, t1: float) -> Schedule:
    """c(t) = c0 before t0, c1 after t1, linear in between [t in s]."""
    if not t1 > t0:
        raise ValueError("linear_ramp needs t1 > t0")
    for v in (c0, c1):
        _check_c(v, 1)

    def ramp(t: float) -> float:
        s = min(max((t - t0) / (t1 - t0), 0.0), 1.0)
        return c0 + s * (c1 - c0)

    return ramp


def piecewise_constant(times: Sequence[float], values: Sequence[float]) -> Schedule:
    """c(t) = values[i] for times[i] <= t < times[i+1] (values[0] before times[0])."""
    ts = np.asarray(times, dtype=np.float64)
    vs = [float(v) for v in values]
    if ts.ndim != 1 or len(vs) != ts.shape[0] or len(vs) == 0 or np.any(np.diff(ts) <= 0):
        raise ValueError("times must be increasing and as many as values")
    for v in vs:
        _check_c(v, 1)

    def pc(t: float) -> float:
        i = int(np.searchsorted(ts, t, side="right")) - 1
        return vs[max(i, 0)]

    return pc


def plot_gains(gains: CoactivationGains, path: str, joint_names: Sequence[str] | None = None,
               n_points: int = 101) -> str:
    """Plot joint stiffness K_P(c) and damping K_D(c) against c ∈ [0, 1]; save a PNG.

    Two panels (log-scale y, one line per joint), plus the natural frequency
    at c = 0, 0.5, 1 in the legend. Returns ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = np.linspace(0.0, 1.0, n_points)
    kp = np.array([gains.kp(ci) for ci in c])
    kd = np.array([gains.kd(ci) for ci in c])
    names = list(joint_names) if joint_names else [f"joint {i + 1}" for i in range(gains.n)]
    f = [gains.natural_frequency(v) for v in (0.0, 0.5, 1.0)]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for i, name in enumerate(names):
        lab = f"{name} ({f[0][i]:.1f}/{f[1][i]:.1f}/{f[2][i]:.1f} Hz)"
        axes[0].plot(c, kp[:, i], label=lab)
        axes[1].plot(c, kd[:, i], label=name)
    axes[0].set(xlabel="coactivation c", ylabel="stiffness K_P [N m/rad]", yscale="log",
                title="K_P(c) = K_P,min + c (K_P,max − K_P,min)")
    axes[1].set(xlabel="coactivation c", ylabel="damping K_D [N m s/rad]", yscale="log",
                title=f"K_D(c) = 2ζ sqrt(K_P(c) b_ii), ζ = {gains.damping_ratio:g}")
    axes[0].legend(fontsize=7, title="f_n at c = 0 / 0.5 / 1", title_fontsize=7)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    return path
