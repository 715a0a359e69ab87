"""The simulation loop: a controller driving the plant at 1 kHz, recorded at 100 Hz.

Timing. At each step k (t = t0 + k·dt) the controller sees the measured
state (q, q̇) and the desired state (q_d, q̇_d, q̈_d) at t and returns a
torque, which is held constant over [t, t + dt) (zero-order hold, as a
digital controller would). By default the controller runs every step
(1 kHz); ``control_every`` runs it every few steps instead.

Integrator. The default is classical fourth-order Runge-Kutta (RK4) on
x = (q, q̇) with the held torque: four forward-dynamics (ABA) evaluations per
step. It was chosen over semi-implicit (symplectic) Euler because at 1 kHz
its local error is O(dt⁵), so the integration error is negligible next to
everything a learner has to model: with no control, friction or gravity the
kinetic energy of the PUMA 560 moving at ~1 rad/s drifts by ~1e-14 of its
value over 10 s, i.e. round-off (``tests/test_sim.py`` asserts < 1e-9),
against ~1e-4 for semi-implicit Euler at the same step. The cost, four ABA calls,
is affordable (the 50,000-sample data set simulates 500 s in well under a
minute). Coulomb friction is discontinuous at q̇ = 0, where RK4 loses its
order; that is a property of the friction model (no stiction), not a bug.
``integrator="euler"`` selects semi-implicit Euler
(q̇ ← q̇ + dt·q̈, q ← q + dt·q̇) for speed.

Safety. If the controller returns a torque with NaN/inf entries or the
wrong shape, or the state becomes non-finite, the loop stops with a
:class:`SimulationError` saying when and why, instead of integrating garbage.
By default it also stops as soon as a joint leaves the robot's limits (the
start and the desired trajectory are checked too, naming the joint and the
time) or moves faster than ``max_speed`` (an unstable loop is caught within
milliseconds, not when the state has reached ~1e160).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .plant import Plant
from .recorder import Recorder, Recording

__all__ = ["Controller", "DesiredTrajectory", "SimulationError", "simulate"]

FloatArray = NDArray[np.float64]
State = tuple[FloatArray, FloatArray]
Desired = tuple[FloatArray, FloatArray, FloatArray]


class SimulationError(RuntimeError):
    """The simulation cannot continue: non-finite torque or state, or a malformed torque."""


class Controller(Protocol):
    """``torque = controller(t, (q, qd), (q_d, qd_d, qdd_d))``, all (n,) arrays, torque in N m.

    The arrays passed in must not be modified.
    """

    def __call__(self, t: float, state: State, desired: Desired) -> ArrayLike: ...


class DesiredTrajectory(Protocol):
    """Anything that maps an array of times (T,) [s] to (q_d, q̇_d, q̈_d), each (T, n)."""

    def __call__(self, t: ArrayLike) -> Desired: ...


def simulate(
    plant: Plant,
    controller: Controller,
    trajectory: DesiredTrajectory,
    duration: float | None = None,
    q0: ArrayLike | None = None,
    qd0: ArrayLike | None = None,
    t0: float | None = None,
    dt: float = 1e-3,
    record_every: int = 10,
    control_every: int = 1,
    integrator: Literal["rk4", "euler"] = "rk4",
    progress: Callable[[int], object] | None = None,
    joint_limits: Literal["raise", "ignore"] = "raise",
    max_speed: float | None = 100.0,
) -> Recording:
    """Simulate ``plant`` under ``controller`` tracking ``trajectory``.

    Args:
        plant: the true robot (:class:`~rlwpr.sim.plant.Plant`).
        controller: see :class:`Controller`.
        trajectory: the desired trajectory, e.g. :class:`~rlwpr.sim.trajectory.Trajectory`.
        duration: simulated time [s]; default ``trajectory.t_end − t0``.
        q0, qd0: initial state (n,) [rad, rad/s]; default the desired
            position at ``t0`` and rest.
        t0: start time [s]; default ``trajectory.t0`` (or 0).
        dt: integration step [s] (1 ms = 1 kHz).
        record_every: record every this many steps (10 → 100 Hz at 1 kHz).
        control_every: run the controller every this many steps (torque held between).
        integrator: ``"rk4"`` (default) or ``"euler"`` (semi-implicit), see the module docstring.
        progress: called with the number of steps done since the last call
            (e.g. ``rlwpr._progress.Progress.update``), every few thousand steps.
        joint_limits: ``"raise"`` (default): a start, a desired position or a
            simulated position outside the robot's ``qlim`` is an error naming
            the joint and the time (``ValueError`` for the start, checked before
            any work; :class:`SimulationError` during the run); ``"ignore"``:
            no check.
        max_speed: bound on |q̇| [rad/s] of every joint (default 100, some 30
            times the PUMA 560's fastest joint): an unstable closed loop is
            stopped with :class:`SimulationError` as soon as a joint exceeds
            it, long before the state overflows. None: only non-finite states
            stop the run.

    Returns:
        The :class:`~rlwpr.sim.recorder.Recording` of samples at steps 0,
        ``record_every``, 2·``record_every``, … (each sample is the state at the
        start of its step, the torque applied over that step and the plant's
        acceleration at that instant).
    """
    if integrator not in ("rk4", "euler"):
        raise ValueError(f"integrator must be 'rk4' or 'euler', got {integrator!r}")
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be finite and > 0, got {dt}")
    if record_every < 1 or control_every < 1:
        raise ValueError("record_every and control_every must be >= 1")
    if joint_limits not in ("raise", "ignore"):
        raise ValueError(f"joint_limits must be 'raise' or 'ignore', got {joint_limits!r}")
    if max_speed is not None and not (max_speed > 0 and math.isfinite(max_speed)):
        raise ValueError(f"max_speed must be None or finite and > 0, got {max_speed}")
    if t0 is None:
        t0 = float(getattr(trajectory, "t0", 0.0))
    if duration is None:
        t_end = getattr(trajectory, "t_end", None)
        if t_end is None:
            raise ValueError("duration is required for a trajectory without t_end")
        duration = float(t_end) - t0
    n_steps = round(duration / dt)
    if n_steps < 1:
        raise ValueError(f"duration {duration} s is shorter than one step of {dt} s")
    n = plant.n
    d0 = trajectory(np.array([t0]))
    q = np.array(d0[0][0] if q0 is None else q0, dtype=np.float64)
    qd = np.zeros(n) if qd0 is None else np.array(qd0, dtype=np.float64)
    if q.shape != (n,) or qd.shape != (n,):
        raise ValueError(f"q0 and qd0 must have shape ({n},), got {q.shape} and {qd.shape}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        raise ValueError("q0 and qd0 must be finite")
    qlim = getattr(getattr(plant, "robot", None), "qlim", None)
    check_q = joint_limits == "raise" and qlim is not None
    if check_q:
        lo, hi = np.asarray(qlim[0], dtype=np.float64), np.asarray(qlim[1], dtype=np.float64)
        bad = np.flatnonzero((q < lo) | (q > hi))
        if bad.size:
            j = int(bad[0])
            raise ValueError(f"the start position of joint {j + 1} ({q[j]:.4g} rad) is outside "
                             f"its limits [{lo[j]:.4g}, {hi[j]:.4g}] rad")
    vmax = math.inf if max_speed is None else float(max_speed)

    rec = Recorder((n_steps + record_every - 1) // record_every, n)
    accel = plant.acceleration
    h, h2, h6 = dt, 0.5 * dt, dt / 6.0
    rk4 = integrator == "rk4"
    chunk = 5000
    tau_cmd = tau = np.zeros(n)
    tau_sat = tau
    lag = plant.actuator_time_constant is not None
    for c0 in range(0, n_steps, chunk):
        c1 = min(c0 + chunk, n_steps)
        times = t0 + np.arange(c0, c1) * dt
        Qd, QDd, QDDd = (np.ascontiguousarray(a, dtype=np.float64) for a in trajectory(times))
        for a in (Qd, QDd, QDDd):
            a.setflags(write=False)
        if check_q:
            out = (Qd < lo) | (Qd > hi)
            if out.any():
                i, j = (int(v) for v in np.argwhere(out)[0])
                raise SimulationError(
                    f"the desired position of joint {j + 1} ({Qd[i, j]:.4g} rad) is outside its "
                    f"limits [{lo[j]:.4g}, {hi[j]:.4g}] rad at t={float(times[i]):.3f} s")
        for j in range(c1 - c0):
            k = c0 + j
            t = float(times[j])
            desired = (Qd[j], QDd[j], QDDd[j])
            if k % control_every == 0:
                tau_cmd = np.asarray(controller(t, (q, qd), desired), dtype=np.float64)
                if tau_cmd.shape != (n,):
                    raise SimulationError(
                        f"controller returned a torque of shape {tau_cmd.shape} at t={t:.3f} s, "
                        f"expected ({n},)"
                    )
                if not math.isfinite(tau_cmd.sum()):
                    raise SimulationError(
                        f"controller returned a non-finite torque at t={t:.3f} s: {tau_cmd}"
                    )
                tau_sat = plant.saturate(tau_cmd)
                if not lag:
                    tau = tau_sat
            if lag:  # first-order actuator dynamics: the delivered torque follows every step
                tau = plant.lag_step(tau if k > 0 else None, tau_sat, dt)
            a1 = accel(t, q, qd, tau)
            if k % record_every == 0:
                rec.record(t, q, qd, a1, desired, tau_cmd, tau)
            if rk4:
                v2 = qd + h2 * a1
                a2 = accel(t + h2, q + h2 * qd, v2, tau)
                v3 = qd + h2 * a2
                a3 = accel(t + h2, q + h2 * v2, v3, tau)
                v4 = qd + h * a3
                a4 = accel(t + h, q + h * v3, v4, tau)
                q = q + h6 * (qd + 2.0 * (v2 + v3) + v4)
                qd = qd + h6 * (a1 + 2.0 * (a2 + a3) + a4)
            else:
                qd = qd + h * a1
                q = q + h * qd
            # a sum is non-finite iff an entry is (or the state is astronomically large)
            if not math.isfinite(q.sum() + qd.sum()):
                raise SimulationError(
                    f"the plant state became non-finite at t={t + dt:.3f} s "
                    f"(q={q}, qd={qd}, last torque {tau})"
                )
            if check_q and not ((q >= lo).all() and (q <= hi).all()):
                jj = int(np.flatnonzero((q < lo) | (q > hi))[0])
                raise SimulationError(
                    f"joint {jj + 1} left its limits [{lo[jj]:.4g}, {hi[jj]:.4g}] rad at "
                    f"t={t + dt:.3f} s (q={q[jj]:.4g} rad; the controller cannot hold it, or "
                    "the start/trajectory is too close to a limit)")
            if np.abs(qd).max() > vmax:
                jj = int(np.argmax(np.abs(qd)))
                raise SimulationError(
                    f"unstable: joint {jj + 1} reached |qd| = {abs(qd[jj]):.4g} rad/s > "
                    f"max_speed = {vmax:g} rad/s at t={t + dt:.3f} s (check the gains)")
        if progress is not None:
            progress(c1 - c0)
    return rec.result()
