"""Preallocated recording of a simulation run (by default 100 Hz out of a 1 kHz loop)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

__all__ = ["RECORDED_FIELDS", "Recorder", "Recording"]

FloatArray = NDArray[np.float64]

#: What a :class:`Recording` holds; every joint-space field is (N, n).
RECORDED_FIELDS: Mapping[str, str] = MappingProxyType({
    "t": "time of the sample [s], (N,)",
    "q": "measured joint positions at t [rad]",
    "qd": "measured joint velocities at t [rad/s]",
    "qdd": "plant joint accelerations at t under the applied torque [rad/s²]",
    "q_d": "desired joint positions at t [rad]",
    "qd_d": "desired joint velocities at t [rad/s]",
    "qdd_d": "desired joint accelerations at t [rad/s²]",
    "tau_cmd": "torque commanded by the controller, held over [t, t + dt) [N m]",
    "tau": "torque delivered to the plant (tau_cmd after saturation and actuator lag) [N m]",
})


@dataclass(frozen=True)
class Recording:
    """The samples of one run: ``rec.q`` is (N, n), ``rec.t`` is (N,), … (see RECORDED_FIELDS)."""

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    q_d: FloatArray
    qd_d: FloatArray
    qdd_d: FloatArray
    tau_cmd: FloatArray
    tau: FloatArray

    def __len__(self) -> int:
        return int(self.t.shape[0])


class Recorder:
    """Fixed-size buffers filled one sample at a time by the simulator."""

    def __init__(self, n_samples: int, n: int) -> None:
        self.n_samples = int(n_samples)
        self.count = 0
        self._buf = {
            k: np.zeros(self.n_samples if k == "t" else (self.n_samples, n))
            for k in RECORDED_FIELDS
        }

    def record(
        self,
        t: float,
        q: FloatArray,
        qd: FloatArray,
        qdd: FloatArray,
        desired: tuple[FloatArray, FloatArray, FloatArray],
        tau_cmd: FloatArray,
        tau: FloatArray,
    ) -> None:
        """Store one sample (values are copied)."""
        i = self.count
        if i >= self.n_samples:
            raise IndexError("recorder is full")
        b = self._buf
        b["t"][i] = t
        b["q"][i] = q
        b["qd"][i] = qd
        b["qdd"][i] = qdd
        b["q_d"][i] = desired[0]
        b["qd_d"][i] = desired[1]
        b["qdd_d"][i] = desired[2]
        b["tau_cmd"][i] = tau_cmd
        b["tau"][i] = tau
        self.count = i + 1

    def result(self) -> Recording:
        """The samples recorded so far."""
        k = self.count
        return Recording(**{name: a[:k].copy() for name, a in self._buf.items()})
