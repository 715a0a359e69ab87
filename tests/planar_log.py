"""A CSV log of the planar two-link URDF arm for the CLI tests: 100 Hz, 4 trajectories,
torques of a 20 % heavier truth (something for a semiparametric model to identify)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rlwpr.robots import example_urdf, from_urdf

PLANAR = Path(example_urdf("planar2"))


def planar_log(folder: Path, n_samples: int = 400) -> Path:
    """Write ``folder/arm.csv`` (traj, t, q1, q2, qd1, qd2, qdd1, qdd2, tau1, tau2)."""
    robot = from_urdf(PLANAR)
    t = np.arange(n_samples) * 0.01
    rows = []
    for k in range(4):
        q = np.stack([np.sin(0.7 * (k + 1) * t + k), 0.8 * np.cos(1.3 * t + 0.5 * k)], axis=1)
        qd = np.gradient(q, 0.01, axis=0)
        qdd = np.gradient(qd, 0.01, axis=0)
        tau = 1.2 * robot.inverse_dynamics(q, qd, qdd, viscous=False)
        rows += [[k, t[i], *q[i], *qd[i], *qdd[i], *tau[i]] for i in range(len(t))]
    p = folder / "arm.csv"
    np.savetxt(p, np.array(rows), delimiter=",", comments="", fmt="%.10g",
               header="traj,t,q1,q2,qd1,qd2,qdd1,qdd2,tau1,tau2")
    return p
