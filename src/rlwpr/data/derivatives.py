"""Time derivatives of logged signals: q̈ from q̇ (and q̇ from q) by named estimators.

A robot log has no acceleration sensor; a learner of the inverse dynamics
τ = f(q, q̇, q̈) needs q̈. Every estimator here differentiates one contiguous
segment (one trajectory between gaps) column by column, with scipy's filters:

``butter-causal`` (on-line; the default)
    2nd-order Butterworth low-pass at ``cutoff_hz`` (default 20 Hz) run forward
    only (``scipy.signal.lfilter``, started in its steady state at the first
    sample, ``lfilter_zi``), then the backward difference
    ``(v[n] − v[n−1]) / (t[n] − t[n−1])``. It uses only past and present
    samples: it is what a controller running at the log's rate can compute, and
    what a learned model is fed on-line. The low-pass delays the estimate
    (group delay ≈ 0.2/``cutoff_hz`` s at low frequency).
``butter-zero-phase`` (off-line)
    the same low-pass run forward and backward (``scipy.signal.filtfilt``:
    zero phase, squared magnitude, so its −3 dB point is at ≈ 0.8·``cutoff_hz``;
    the ends padded by odd extension over three periods of the cut-off), then the
    central difference (``numpy.gradient``).
``savgol`` (off-line)
    Savitzky-Golay derivative (``scipy.signal.savgol_filter`` with ``deriv=1``):
    a least-squares polynomial of order ``polyorder`` (default 2) over a centred
    window of ``window_s`` seconds (default 0.05 s; odd number of samples).
``difference`` (baseline)
    the central difference with no filtering (``numpy.gradient`` on the stamps).

Cut-offs and windows are given in **hertz and seconds**, not samples: they are
properties of the arm's motion (its bandwidth), so the same estimator means the
same thing at 100 Hz and at 1 kHz; the number of samples follows from the
sample rate. A cut-off at or above 0.9 × Nyquist is lowered to 0.9 × Nyquist
(said in the method text).

Non-uniform time stamps. The causal estimator filters the samples as they come
(its coefficients are those of the nominal step, the median of the stamp
differences) and divides the difference by the true stamp difference. The
zero-phase estimators need a uniform grid: when the stamps jitter by more than
1 % of the nominal step, the segment is interpolated linearly onto the uniform
grid of the nominal step, differentiated there, and the derivative interpolated
back to the logged stamps (the logged samples themselves are not changed).

A segment shorter than :meth:`Estimator.min_samples` is refused (ValueError):
the filter has not settled, or the window does not fit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["DEFAULT_ESTIMATOR", "ESTIMATORS", "Estimator", "estimator"]

FloatArray = NDArray[np.float64]

#: The default q̈ estimator of ``rlwpr import`` (chosen by measurement:
#: benchmarks/qdd_estimators.py).
DEFAULT_ESTIMATOR = "butter-causal"
_JITTER_TOL = 0.01
_ORDER = 2


@dataclass(frozen=True)
class Estimator:
    """A named derivative estimator and its parameters (see the module docstring).

    ``derivative(t, x)`` returns dx/dt for one segment: ``t`` (n,) strictly
    increasing stamps [s], ``x`` (n, k) or (n,) samples.
    """

    name: str
    params: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.name not in ESTIMATORS:
            raise ValueError(f"unknown estimator {self.name!r}; choose from "
                             f"{', '.join(ESTIMATORS)}")
        allowed = ESTIMATORS[self.name]
        bad = set(self.params) - set(allowed)
        if bad:
            raise ValueError(f"estimator {self.name!r} takes {sorted(allowed) or 'no'} "
                             f"parameters, not {sorted(bad)}")
        p = {**allowed, **{k: float(v) for k, v in self.params.items()}}
        for k, v in p.items():
            if not math.isfinite(v) or v <= 0:
                raise ValueError(f"estimator {self.name!r}: {k} must be finite and > 0, got {v}")
        if self.name == "savgol" and (p["polyorder"] != int(p["polyorder"]) or
                                      p["polyorder"] > 5):
            raise ValueError("savgol polyorder must be an integer 1 to 5")
        object.__setattr__(self, "params", MappingProxyType(p))

    @property
    def causal(self) -> bool:
        """True when the estimate at a sample uses no later sample (usable on-line)."""
        return self.name == "butter-causal"

    def _cutoff(self, fs: float) -> float:
        return min(self.params["cutoff_hz"], 0.45 * fs)

    def _window(self, fs: float) -> int:
        w = max(round(self.params["window_s"] * fs), int(self.params["polyorder"]) + 2)
        return w + 1 if w % 2 == 0 else w

    def min_samples(self, fs: float) -> int:
        """Shortest segment (samples) the estimator accepts at sample rate ``fs`` [Hz]."""
        if self.name == "savgol":
            return self._window(fs)
        if self.name == "difference":
            return 3
        settle = math.ceil(fs / self._cutoff(fs))  # one period of the cut-off
        if self.name == "butter-zero-phase":
            return max(settle, 3 * (_ORDER + 1) + 1)  # filtfilt's default padding
        return max(settle, 3)

    def describe(self, fs: float) -> str:
        """The method text stored with an estimated field, at sample rate ``fs``."""
        if self.name == "savgol":
            return (f"savgol: Savitzky-Golay derivative, polyorder "
                    f"{int(self.params['polyorder'])}, window {self._window(fs)} samples "
                    f"({self._window(fs) / fs:.4g} s), zero-phase (off-line)")
        if self.name == "difference":
            return "difference: central difference, unfiltered"
        fc = self._cutoff(fs)
        lowered = (f" (asked {self.params['cutoff_hz']:g} Hz, lowered below Nyquist)"
                   if fc < self.params["cutoff_hz"] else "")
        if self.name == "butter-zero-phase":
            return (f"butter-zero-phase: Butterworth order {_ORDER} low-pass at {fc:g} Hz"
                    f"{lowered}, filtfilt (zero-phase, off-line), then central difference")
        return (f"butter-causal: Butterworth order {_ORDER} low-pass at {fc:g} Hz{lowered}, "
                "causal lfilter (on-line), then backward difference")

    def derivative(self, t: FloatArray, x: FloatArray) -> FloatArray:
        """dx/dt on one segment (see the module docstring); same shape as ``x``."""
        from scipy import signal

        t = np.asarray(t, dtype=np.float64)
        x = np.asarray(x, dtype=np.float64)
        one = x.ndim == 1
        X = x[:, None] if one else x
        dts = np.diff(t)
        if len(t) < 2 or np.any(dts <= 0):
            raise ValueError("time stamps must be strictly increasing")
        dt = float(np.median(dts))
        fs = 1.0 / dt
        need = self.min_samples(fs)
        if len(t) < need:
            raise ValueError(f"segment of {len(t)} samples is shorter than the {self.name} "
                             f"estimator's window of {need} samples at {fs:.4g} Hz")
        if self.name == "butter-causal":
            b, a = signal.butter(_ORDER, self._cutoff(fs) / (0.5 * fs))
            zi = signal.lfilter_zi(b, a)[:, None] * X[:1]
            v, _ = signal.lfilter(b, a, X, axis=0, zi=zi)
            d = np.zeros_like(v)
            d[1:] = np.diff(v, axis=0) / dts[:, None]
            return d[:, 0] if one else d
        if self.name == "difference":
            d = np.gradient(X, t, axis=0)
            return d[:, 0] if one else d
        jitter = float(np.max(np.abs(dts - dt))) / dt
        if jitter > _JITTER_TOL:  # zero-phase filters need a uniform grid
            n_u = math.floor((t[-1] - t[0]) / dt) + 1
            tu = t[0] + dt * np.arange(n_u)
            Xu = np.column_stack([np.interp(tu, t, X[:, j]) for j in range(X.shape[1])])
            Du = self._uniform(Xu, dt)
            d = np.column_stack([np.interp(t, tu, Du[:, j]) for j in range(X.shape[1])])
        else:
            d = self._uniform(X, dt)
        return d[:, 0] if one else d

    def _uniform(self, X: FloatArray, dt: float) -> FloatArray:
        from scipy import signal

        fs = 1.0 / dt
        if self.name == "savgol":
            w = min(self._window(fs), len(X) - (1 - len(X) % 2))
            return signal.savgol_filter(X, w, int(self.params["polyorder"]), deriv=1, delta=dt,
                                        axis=0)
        b, a = signal.butter(_ORDER, self._cutoff(fs) / (0.5 * fs))
        # odd extension over three periods of the cut-off: filtfilt's default padding
        # (3 × filter order samples) leaves start/end transients at high sample rates
        pad = min(len(X) - 1, 3 * math.ceil(fs / self._cutoff(fs)))
        v = signal.filtfilt(b, a, X, axis=0, padlen=pad)
        return np.gradient(v, dt, axis=0)


#: name → default parameters.
ESTIMATORS: Mapping[str, Mapping[str, float]] = MappingProxyType({
    "butter-causal": MappingProxyType({"cutoff_hz": 20.0}),
    "butter-zero-phase": MappingProxyType({"cutoff_hz": 10.0}),
    "savgol": MappingProxyType({"window_s": 0.05, "polyorder": 2.0}),
    "difference": MappingProxyType({}),
})


def estimator(spec: str | Estimator, **params: Any) -> Estimator:
    """An :class:`Estimator` from ``"name"`` or ``"name:key=value,key=value"``
    (e.g. ``"butter-causal:cutoff_hz=20"``), or an Estimator returned unchanged."""
    if isinstance(spec, Estimator):
        return spec
    name, _, rest = str(spec).partition(":")
    p: dict[str, Any] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        k, sep, v = item.partition("=")
        if not sep:
            raise ValueError(f"estimator parameter {item!r}: write key=value")
        try:
            p[k.strip()] = float(v)
        except ValueError:
            raise ValueError(f"estimator parameter {k.strip()}={v!r} is not a number") from None
    return Estimator(name.strip(), {**p, **params})
