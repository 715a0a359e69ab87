"""The simulated plant: the *true* robot that the controller drives.

The plant may differ from the controller's nominal model: build it from a
robot with a payload (``robot.with_payload``), other friction
(``robot.with_friction``), or add an external end-effector wrench through the
``external_wrench`` hook (a force field). Its :meth:`Plant.acceleration` is
the forward dynamics used by the integrator; it skips input validation (the
simulator checks for non-finite values itself) and uses its own preallocated
Pinocchio workspace, because it runs 1000-4000 times per simulated second.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..robots.model import Robot, WrenchFrame

__all__ = ["Plant", "WrenchField"]

FloatArray = NDArray[np.float64]

#: External wrench hook ``h = field(t, q, qd)``: the (6,) wrench (force [N],
#: moment [N m]) the end effector exerts on the environment, in the plant's
#: ``wrench_frame``. A force field that pushes the hand with force f is h = −f.
#: Return ``None`` for no wrench at that instant.
WrenchField = Callable[[float, FloatArray, FloatArray], "ArrayLike | None"]


class Plant:
    """Forward dynamics of the true robot, with optional torque saturation and wrench field.

    Args:
        robot: the true robot (its payload and friction are the plant's).
        viscous: simulate viscous friction ``F q̇``.
        coulomb: simulate Coulomb friction (asymmetric, zero at rest; no stiction).
        coulomb_smoothing: half-width v_s [rad/s] of a linear ramp replacing the
            sign function of the Coulomb term: ``τ_c = Tc⁺·min(q̇/v_s, 1)`` for q̇ > 0,
            ``Tc⁻·min(−q̇/v_s, 1)`` for q̇ < 0. With the exact sign law (``0``) a
            joint at rest chatters: a round-off velocity switches on the full
            Coulomb torque (±27 N m on joint 1), whose sign flips every step
            (velocity chatter ~4e-3 rad/s), and since Tc⁺ ≠ Tc⁻ the chatter
            drifts (~1e-3 rad per second on the PUMA 560 held at ``qn`` by
            gravity compensation). The ramp acts as a stiff
            viscous boundary layer instead; the default 0.01 rad/s keeps its
            time constant (≥ 1.5 ms on the PUMA 560) stable for RK4 and Euler at
            1 kHz. Outside |q̇| < v_s the law is the exact one.
        gravity: simulate gravity.
        torque_limit: symmetric actuator saturation [N m], scalar or (n,);
            ``None`` for none. Applied in :meth:`saturate`.
        actuator_time_constant: first-order actuator dynamics [s], scalar or
            (n,); ``None`` (default) for ideal actuators. Each joint's delivered
            torque follows its (saturated) command through the lag
            ``T·dτ/dt = τ_cmd − τ`` (an electric drive's current loop, or a
            muscle's activation dynamics); see :meth:`lag_step`.
        external_wrench: optional :data:`WrenchField` hook.
        wrench_frame: frame of the hook's wrench, ``"local"`` (end effector) or ``"world"``.
    """

    def __init__(
        self,
        robot: Robot,
        viscous: bool = True,
        coulomb: bool = False,
        gravity: bool = True,
        coulomb_smoothing: float = 0.01,
        torque_limit: float | ArrayLike | None = None,
        external_wrench: WrenchField | None = None,
        wrench_frame: WrenchFrame = "local",
        actuator_time_constant: float | ArrayLike | None = None,
    ) -> None:
        self.robot = robot
        self.viscous = bool(viscous)
        self.coulomb = bool(coulomb)
        self.gravity = bool(gravity)
        if not (coulomb_smoothing >= 0 and np.isfinite(coulomb_smoothing)):
            raise ValueError(f"coulomb_smoothing must be finite and >= 0, got {coulomb_smoothing}")
        self.coulomb_smoothing = float(coulomb_smoothing)
        if torque_limit is None:
            self.torque_limit: FloatArray | None = None
        else:
            lim = np.broadcast_to(np.asarray(torque_limit, dtype=np.float64), (robot.n,)).copy()
            if np.any(~(lim > 0)):
                raise ValueError(f"torque_limit must be > 0, got {torque_limit}")
            self.torque_limit = lim
        if actuator_time_constant is None:
            self.actuator_time_constant: FloatArray | None = None
        else:
            tc = np.broadcast_to(np.asarray(actuator_time_constant, dtype=np.float64),
                                 (robot.n,)).copy()
            if np.any(~(tc > 0)) or not np.all(np.isfinite(tc)):
                raise ValueError(f"actuator_time_constant must be finite and > 0 [s], got "
                                 f"{actuator_time_constant}")
            self.actuator_time_constant = tc
        if wrench_frame not in ("local", "world"):
            raise ValueError(f"wrench_frame must be 'local' or 'world', got {wrench_frame!r}")
        self.external_wrench = external_wrench
        self.wrench_frame: WrenchFrame = wrench_frame
        if gravity:
            self._model = robot.pin_model
        else:
            self._model = pin.Model(robot.pin_model)
            self._model.gravity = pin.Motion.Zero()
        self._data = self._model.createData()
        self._visc = robot.viscous if viscous else None
        self._cpos = np.array(robot.coulomb_pos)
        self._cneg = np.array(robot.coulomb_neg)
        f = robot.pin_model.frames[robot.ee_frame]
        self._ee_joint = f.parentJoint
        self._ee_placement = f.placement
        self._fext = pin.StdVec_Force()
        self._fext.extend([pin.Force.Zero() for _ in range(self._model.njoints)])

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.robot.n

    def saturate(self, tau: FloatArray) -> FloatArray:
        """The torque the actuators actually deliver for the command ``tau`` [N m]."""
        if self.torque_limit is None:
            return tau
        return np.clip(tau, -self.torque_limit, self.torque_limit)

    def lag_step(self, tau: FloatArray | None, tau_cmd: FloatArray, dt: float) -> FloatArray:
        """Delivered torque over the next step of ``dt`` [s] under the actuator lag.

        ``tau``: the delivered torque of the previous step (``None`` at the start
        of a simulation: the actuators start in steady state, delivering the
        command). The command held over the step moves the delivered torque
        exactly as the continuous lag would over dt, ``τ ← τ_cmd + (τ −
        τ_cmd)·exp(−dt/T)``, and that value is applied over the step. Without a
        lag (``actuator_time_constant=None``) this is ``tau_cmd`` itself.
        """
        if self.actuator_time_constant is None or tau is None:
            return tau_cmd
        return tau_cmd + (tau - tau_cmd) * np.exp(-dt / self.actuator_time_constant)

    def friction(self, qd: FloatArray) -> FloatArray:
        """Friction torque of the plant at velocity ``qd`` (n,) or (N, n) [N m].

        What the actuators must overcome: viscous ``F q̇`` and/or Coulomb (with
        the plant's ``coulomb_smoothing``), as enabled.
        """
        out = self._visc * qd if self._visc is not None else np.zeros_like(qd)
        if self.coulomb:
            vs = self.coulomb_smoothing
            if vs > 0:
                s = np.clip(qd * (1.0 / vs), -1.0, 1.0)
                out = out + np.where(s > 0, self._cpos * s, -self._cneg * s)
            else:
                out = out + np.where(qd > 0, self._cpos, 0.0) + np.where(qd < 0, self._cneg, 0.0)
        return out

    def acceleration(self, t: float, q: FloatArray, qd: FloatArray, tau: FloatArray) -> FloatArray:
        """Joint accelerations q̈ [rad/s²] of the plant under delivered torque ``tau`` [N m].

        ``q̈ = B(q)⁻¹ (τ − C q̇ − g − F q̇ − τ_c − Jᵀh)`` via Pinocchio's ABA (armature
        included), with the enabled terms only. ``q``, ``qd``, ``tau``: (n,) float64.
        """
        if self.viscous or self.coulomb:
            tau = tau - self.friction(qd)
        if self.external_wrench is not None:
            h = self.external_wrench(t, q, qd)
            if h is not None:
                return pin.aba(self._model, self._data, q, qd, tau, self._wrench_forces(q, h))
        return pin.aba(self._model, self._data, q, qd, tau)

    def _wrench_forces(self, q: FloatArray, h: ArrayLike) -> pin.StdVec_Force:
        w = np.asarray(h, dtype=np.float64)
        if w.shape != (6,):
            raise ValueError(f"external_wrench must return a (6,) wrench, got shape {w.shape}")
        if self.wrench_frame == "world":
            pin.forwardKinematics(self._model, self._data, q)
            R = pin.updateFramePlacement(self._model, self._data, self.robot.ee_frame).rotation
            w = np.concatenate([R.T @ w[:3], R.T @ w[3:]])
        # the robot exerts h on the environment, so the environment applies -h to the robot
        self._fext[self._ee_joint] = self._ee_placement.act(pin.Force(-w[:3], -w[3:]))
        return self._fext
