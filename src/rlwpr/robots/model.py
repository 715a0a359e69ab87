"""A serial robot: an immutable Pinocchio model plus link-side friction and limits.

:class:`Robot` follows Pinocchio's model/data split. The *model* (what the
robot is: kinematic tree, inertias, armature, friction coefficients, joint
limits) is frozen after construction; the *data* (scratch workspaces that
Pinocchio's algorithms write into) is separate. Every public method is a pure
function of its arguments: it uses a per-thread cached ``pinocchio.Data``
workspace internally, and code that calls Pinocchio directly can get its own
workspace from :meth:`Robot.make_data`.

Dynamics (the paper's eq. 3 plus gravity), with τ the torque the actuators
must supply at the joints (link side of the gearboxes)::

    τ = B(q) q̈ + C(q, q̇) q̇ + g(q) + F q̇ + τ_c(q̇) + Jᵀ(q) h

* ``B(q)`` — joint-space inertia matrix *including* the motor armature
  ``Jm·G²`` on the diagonal (stored in Pinocchio's ``model.armature``);
* ``C(q, q̇) q̇`` — Coriolis and centrifugal torques;
* ``g(q)`` — gravity torques (gravity is the acceleration ``model.gravity``,
  (0, 0, −9.81) m/s² in the base frame by default);
* ``F q̇`` — viscous friction, ``F = diag(B·G²)`` [N m s/rad];
* ``τ_c(q̇)`` — Coulomb friction, ``|G|·Tc⁺`` for q̇ > 0, ``|G|·Tc⁻`` for q̇ < 0 and
  zero at rest (no stiction) [N m];
* ``h`` — the wrench (force, moment) the end effector exerts *on the
  environment*, as in Siciliano et al. and the Robotics Toolbox's ``fext``;
  ``Jᵀ h`` is then the extra torque the actuators must supply.

Friction is computed outside Pinocchio so that each term can be switched on
and off separately. Gravity-free quantities are computed on a private copy of
the model whose gravity is zero, so they carry no cancellation error.

Shapes: ``n`` is the number of joints (``nq == nv == n``: only 1-DoF revolute
or prismatic joints are supported). Joint-space arguments accept one state,
shape ``(n,)``, or a batch, shape ``(N, n)``; the arguments of one call are
broadcast against each other (a ``(n,)`` argument is shared by every row of
an ``(N, n)`` batch) and the result has shape ``(n,)`` only if all of them are
1-D. Units are SI: rad, rad/s, rad/s², N m, kg, m.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

__all__ = ["Robot", "WrenchFrame"]

#: Frame a wrench h is expressed in: ``"local"`` = end-effector frame (the
#: Robotics Toolbox's ``fext`` convention); ``"world"`` = axes of the base
#: frame, with the moment taken about the end-effector origin.
WrenchFrame = Literal["local", "world"]

FloatArray = NDArray[np.float64]


def _readonly(x: ArrayLike, shape: tuple[int, ...], name: str) -> FloatArray:
    a = np.array(x, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf")
    a.setflags(write=False)
    return a


def _check_finite(a: np.ndarray, name: str) -> None:
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        where = tuple(int(i) for i in bad)
        raise ValueError(f"{name} contains NaN or inf (first at index {where})")


def _joint_arrays(n: int, **arrays: ArrayLike | None) -> tuple[list[FloatArray | None], bool]:
    """Validate joint-space arguments and broadcast them to a common (N, n) batch.

    Returns the 2-D arrays (``None`` kept as ``None``) and whether the inputs
    were all single states (so that the caller returns a 1-D result).
    """
    out: list[FloatArray | None] = []
    single = True
    rows = 1
    for name, x in arrays.items():
        if x is None:
            out.append(None)
            continue
        a = np.asarray(x, dtype=np.float64)
        if a.ndim == 1 and a.shape[0] == n:
            a = a[None, :]
        elif a.ndim == 2 and a.shape[1] == n and a.shape[0] >= 1:
            single = False
            if rows != 1 and a.shape[0] not in (1, rows):
                raise ValueError(
                    f"{name} has {a.shape[0]} rows but another argument has {rows}"
                )
            rows = max(rows, a.shape[0])
        else:
            raise ValueError(f"{name} must have shape ({n},) or (N, {n}), got {a.shape}")
        _check_finite(a, name)
        out.append(a)
    result = [
        None if a is None else np.ascontiguousarray(np.broadcast_to(a, (rows, n)))
        for a in out
    ]
    return result, single


def _wrench_array(wrench: ArrayLike | None, rows: int) -> tuple[FloatArray | None, bool]:
    if wrench is None:
        return None, True
    w = np.asarray(wrench, dtype=np.float64)
    if w.ndim == 1 and w.shape == (6,):
        w = w[None, :]
        single = True
    elif w.ndim == 2 and w.shape[1] == 6 and w.shape[0] in (1, rows):
        single = False
    else:
        raise ValueError(f"wrench must have shape (6,) or ({rows}, 6), got {w.shape}")
    _check_finite(w, "wrench")
    return np.ascontiguousarray(np.broadcast_to(w, (rows, 6))), single


@dataclass(frozen=True, eq=False)
class Robot:
    """An immutable serial-robot model (see the module docstring for the equations).

    Build one with :func:`rlwpr.robots.puma560` or :func:`rlwpr.robots.from_urdf`
    rather than by hand.

    Attributes:
        name: human-readable name.
        pin_model: the Pinocchio model (kinematics, link inertias, armature,
            gravity). Treat it as read-only; copy it (``pinocchio.Model(m)``) to
            modify it.
        ee_frame: index of the end-effector frame in ``pin_model.frames``.
        viscous: (n,) link-side viscous coefficients ``B·G²`` [N m s/rad].
        coulomb_pos: (n,) link-side Coulomb torque for q̇ > 0, ``|G|·Tc⁺`` [N m].
        coulomb_neg: (n,) link-side Coulomb torque for q̇ < 0, ``|G|·Tc⁻`` [N m]
            (normally negative).
        qlim: (2, n) joint limits, row 0 lower, row 1 upper [rad].
        poses: named joint configurations, e.g. ``"qz"``, ``"qr"``, ``"qn"``.
    """

    name: str
    pin_model: pin.Model = field(repr=False)
    ee_frame: int
    viscous: FloatArray = field(repr=False)
    coulomb_pos: FloatArray = field(repr=False)
    coulomb_neg: FloatArray = field(repr=False)
    qlim: FloatArray = field(repr=False)
    poses: Mapping[str, FloatArray] = field(default_factory=dict, repr=False)
    _model0: pin.Model = field(init=False, repr=False)
    _local: threading.local = field(init=False, repr=False, default_factory=threading.local)

    def __post_init__(self) -> None:
        m = self.pin_model
        if m.nq != m.nv:
            raise ValueError(
                "only robots whose joints all have one coordinate (revolute, prismatic) are "
                f"supported; this model has nq={m.nq}, nv={m.nv}"
            )
        n = m.nv
        if not 0 <= self.ee_frame < m.nframes:
            raise ValueError(f"ee_frame {self.ee_frame} is not a frame of the model")
        object.__setattr__(self, "viscous", _readonly(self.viscous, (n,), "viscous"))
        object.__setattr__(self, "coulomb_pos", _readonly(self.coulomb_pos, (n,), "coulomb_pos"))
        object.__setattr__(self, "coulomb_neg", _readonly(self.coulomb_neg, (n,), "coulomb_neg"))
        qlim = np.array(self.qlim, dtype=np.float64)
        if qlim.shape != (2, n) or np.any(np.isnan(qlim)):
            raise ValueError(f"qlim must be a (2, {n}) array without NaN, got shape {qlim.shape}")
        qlim.setflags(write=False)
        if np.any(qlim[0] > qlim[1]):
            raise ValueError("qlim: lower limit above upper limit")
        object.__setattr__(self, "qlim", qlim)
        poses = {k: _readonly(v, (n,), f"pose {k!r}") for k, v in dict(self.poses).items()}
        object.__setattr__(self, "poses", MappingProxyType(poses))
        m0 = pin.Model(m)
        m0.gravity = pin.Motion.Zero()
        object.__setattr__(self, "_model0", m0)

    # ------------------------------------------------------------------ basics

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.pin_model.nv)

    @property
    def armature(self) -> FloatArray:
        """(n,) link-side armature inertia ``Jm·G²`` [kg m²] (a copy)."""
        return np.array(self.pin_model.armature, dtype=np.float64)

    @property
    def gravity_vector(self) -> FloatArray:
        """(3,) gravitational acceleration in the base frame [m/s²]."""
        return np.array(self.pin_model.gravity.linear, dtype=np.float64)

    def pose(self, name: str) -> FloatArray:
        """The named joint configuration ``name`` (n,) [rad]."""
        try:
            return self.poses[name].copy()
        except KeyError:
            raise ValueError(
                f"{self.name} has no pose {name!r}; poses: {sorted(self.poses)}"
            ) from None

    @property
    def qz(self) -> FloatArray:
        """The zero configuration (n,) [rad]."""
        return self.pose("qz") if "qz" in self.poses else np.zeros(self.n)

    @property
    def qr(self) -> FloatArray:
        """The "ready" configuration (n,) [rad], if the robot defines one."""
        return self.pose("qr")

    @property
    def qn(self) -> FloatArray:
        """The nominal (non-singular) configuration (n,) [rad], if the robot defines one."""
        return self.pose("qn")

    def make_data(self) -> pin.Data:
        """A fresh Pinocchio workspace for :attr:`pin_model` (one per thread or loop)."""
        return self.pin_model.createData()

    def _data(self) -> tuple[pin.Data, pin.Data]:
        loc = self._local
        d = getattr(loc, "data", None)
        if d is None:
            d = (self.pin_model.createData(), self._model0.createData())
            loc.data = d
        return d

    # ------------------------------------------------------------- variants

    def with_payload(
        self,
        mass: float,
        com: Sequence[float] = (0.0, 0.0, 0.0),
        inertia: ArrayLike | None = None,
    ) -> Robot:
        """A copy of the robot carrying an extra rigid payload on the end effector.

        Args:
            mass: payload mass [kg] (≥ 0).
            com: payload centre of mass in the end-effector frame [m].
            inertia: (3, 3) payload inertia about its COM in end-effector axes
                [kg m²]; default zero (a point mass).
        """
        mass = float(mass)
        if not np.isfinite(mass) or mass < 0:
            raise ValueError(f"payload mass must be finite and >= 0, got {mass}")
        c = _readonly(com, (3,), "payload com")
        I = np.zeros((3, 3)) if inertia is None else _readonly(inertia, (3, 3), "payload inertia")
        if not np.allclose(I, I.T):
            raise ValueError("payload inertia must be symmetric")
        if mass == 0.0 and not np.any(I):
            return self
        m = pin.Model(self.pin_model)
        frame = m.frames[self.ee_frame]
        body = frame.placement.act(pin.Inertia(mass, c, np.array(I)))
        m.inertias[frame.parentJoint] = m.inertias[frame.parentJoint] + body
        return self._replace(pin_model=m, name=f"{self.name} + {mass:g} kg payload")

    def with_scaled_inertias(self, factors: ArrayLike) -> Robot:
        """A copy with body i's mass and rotational inertia scaled by ``factors[i]`` (n,),
        the centre of mass kept (e.g. a deliberately wrong nominal model)."""
        f = _readonly(factors, (self.n,), "factors")
        if not np.all(f > 0):
            raise ValueError("inertia scale factors must be positive")
        m = pin.Model(self.pin_model)
        for i in range(1, m.njoints):
            inert = m.inertias[i]
            m.inertias[i] = pin.Inertia(f[i - 1] * inert.mass, inert.lever,
                                        f[i - 1] * inert.inertia)
        return self._replace(pin_model=m)

    def with_friction(
        self,
        viscous: ArrayLike | None = None,
        coulomb_pos: ArrayLike | None = None,
        coulomb_neg: ArrayLike | None = None,
    ) -> Robot:
        """A copy with other link-side friction coefficients (``None`` keeps the current ones)."""
        return self._replace(
            viscous=self.viscous if viscous is None else viscous,
            coulomb_pos=self.coulomb_pos if coulomb_pos is None else coulomb_pos,
            coulomb_neg=self.coulomb_neg if coulomb_neg is None else coulomb_neg,
        )

    def with_armature(self, armature: ArrayLike) -> Robot:
        """A copy with another link-side armature inertia (n,) [kg m²] (each ≥ 0)."""
        a = _readonly(armature, (self.n,), "armature")
        if not np.all(a >= 0):
            raise ValueError("armature inertias must be >= 0")
        m = pin.Model(self.pin_model)
        m.armature = np.array(a, dtype=np.float64)
        return self._replace(pin_model=m)

    def _replace(self, **changes: Any) -> Robot:
        kw: dict[str, Any] = {
            "name": self.name,
            "pin_model": self.pin_model,
            "ee_frame": self.ee_frame,
            "viscous": self.viscous,
            "coulomb_pos": self.coulomb_pos,
            "coulomb_neg": self.coulomb_neg,
            "qlim": self.qlim,
            "poses": dict(self.poses),
        }
        kw.update(changes)
        return Robot(**kw)

    # ------------------------------------------------------------- friction

    def friction(self, qd: ArrayLike, viscous: bool = True, coulomb: bool = True) -> FloatArray:
        """Friction torque the actuators must overcome, ``F q̇ + τ_c(q̇)`` [N m].

        Args:
            qd: joint velocities (n,) or (N, n) [rad/s].
            viscous: include ``F q̇`` (``B·G²·q̇``).
            coulomb: include ``τ_c(q̇)`` (``|G|·Tc⁺`` if q̇ > 0, ``|G|·Tc⁻`` if
                q̇ < 0, 0 if q̇ == 0).
        """
        (qd2,), single = _joint_arrays(self.n, qd=qd)
        assert qd2 is not None
        out = self._friction(qd2, viscous, coulomb)
        return out[0] if single else out

    def _friction(self, qd: FloatArray, viscous: bool, coulomb: bool) -> FloatArray:
        out = np.zeros_like(qd)
        if viscous:
            out += self.viscous * qd
        if coulomb:
            out += np.where(qd > 0, self.coulomb_pos, 0.0) + np.where(qd < 0, self.coulomb_neg, 0.0)
        return out

    # -------------------------------------------------------------- wrench

    def _fext(self, data: pin.Data, q: FloatArray, h: FloatArray, frame: str) -> pin.StdVec_Force:
        """External forces, per joint, for Pinocchio's rnea/aba from an end-effector wrench h."""
        m = self.pin_model
        f = self.pin_model.frames[self.ee_frame]
        if frame == "world":
            pin.forwardKinematics(m, data, q)
            R = pin.updateFramePlacement(m, data, self.ee_frame).rotation
            h = np.concatenate([R.T @ h[:3], R.T @ h[3:]])
        elif frame != "local":
            raise ValueError(f"wrench_frame must be 'local' or 'world', got {frame!r}")
        fext = pin.StdVec_Force()
        fext.extend([pin.Force.Zero() for _ in range(m.njoints)])
        # h is exerted *by* the robot on the environment: the force applied to the body is -h.
        fext[f.parentJoint] = f.placement.act(pin.Force(-h[:3], -h[3:]))
        return fext

    # ------------------------------------------------------------- dynamics

    def inverse_dynamics(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        qdd: ArrayLike,
        viscous: bool = True,
        coulomb: bool = False,
        gravity: bool = True,
        wrench: ArrayLike | None = None,
        wrench_frame: WrenchFrame = "local",
    ) -> FloatArray:
        """Joint torques [N m] that produce accelerations ``qdd`` at state (``q``, ``qd``).

        ``τ = B(q)q̈ + C(q,q̇)q̇ [+ g(q)] [+ F q̇] [+ τ_c(q̇)] [+ Jᵀh]`` — recursive
        Newton-Euler (Pinocchio's ``rnea``) including the armature, plus the
        selected friction terms.

        Args:
            q, qd, qdd: joint positions [rad], velocities [rad/s] and
                accelerations [rad/s²], each (n,) or (N, n).
            viscous: include viscous friction ``F q̇``.
            coulomb: include Coulomb friction ``τ_c(q̇)``.
            gravity: include gravity ``g(q)``.
            wrench: end-effector wrench h = (fx, fy, fz, mx, my, mz) [N, N m]
                exerted by the robot on the environment, (6,) or (N, 6).
            wrench_frame: frame h is expressed in, see :data:`WrenchFrame`.

        Returns:
            τ, shape (n,) for a single state, else (N, n).
        """
        (q2, qd2, qdd2), single = _joint_arrays(self.n, q=q, qd=qd, qdd=qdd)
        assert q2 is not None and qd2 is not None and qdd2 is not None
        h, hsingle = _wrench_array(wrench, q2.shape[0])
        single = single and hsingle
        model = self.pin_model if gravity else self._model0
        data = self._data()[0 if gravity else 1]
        out = np.empty_like(q2)
        for i in range(q2.shape[0]):
            if h is None:
                out[i] = pin.rnea(model, data, q2[i], qd2[i], qdd2[i])
            else:
                fext = self._fext(data, q2[i], h[i], wrench_frame)
                out[i] = pin.rnea(model, data, q2[i], qd2[i], qdd2[i], fext)
        if viscous or coulomb:
            out += self._friction(qd2, viscous, coulomb)
        return out[0] if single else out

    def feedforward(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        qdd: ArrayLike,
        viscous: bool = True,
        coulomb: bool = False,
        wrench: ArrayLike | None = None,
        wrench_frame: WrenchFrame = "local",
    ) -> FloatArray:
        """The gravity-free feed-forward torque of the paper's eq. (3) [N m].

        ``τ_FF = B(q)q̈ + C(q,q̇)q̇ + Jᵀh + F q̇`` (plus ``τ_c(q̇)`` if ``coulomb``):
        inertia with armature, Coriolis/centrifugal, external wrench and
        viscous friction, *without* gravity, which eq. (2) compensates in the
        feedback. Same arguments and shapes as :meth:`inverse_dynamics`.
        """
        return self.inverse_dynamics(
            q, qd, qdd, viscous=viscous, coulomb=coulomb, gravity=False,
            wrench=wrench, wrench_frame=wrench_frame,
        )

    def gravity(self, q: ArrayLike) -> FloatArray:
        """Gravity torques g(q) [N m] the actuators must supply to hold ``q`` still.

        ``q`` is (n,) or (N, n); the result has the same shape.
        """
        return self._map(q, lambda m, d, qi: pin.computeGeneralizedGravity(m, d, qi))

    def coriolis(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """Coriolis and centrifugal torques ``C(q, q̇) q̇`` [N m], (n,) or (N, n)."""
        (q2, qd2), single = _joint_arrays(self.n, q=q, qd=qd)
        assert q2 is not None and qd2 is not None
        m, d = self._model0, self._data()[1]
        out = np.empty_like(q2)
        for i in range(q2.shape[0]):
            out[i] = pin.nonLinearEffects(m, d, q2[i], qd2[i])
        return out[0] if single else out

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Joint-space inertia matrix B(q) including armature [kg m²].

        ``q`` is (n,) → (n, n), or (N, n) → (N, n, n). Symmetric positive definite.
        """
        (q2,), single = _joint_arrays(self.n, q=q)
        assert q2 is not None
        m, d = self.pin_model, self._data()[0]
        out = np.empty((q2.shape[0], self.n, self.n))
        for i in range(q2.shape[0]):
            M = pin.crba(m, d, q2[i])
            out[i] = np.triu(M) + np.triu(M, 1).T
        return out[0] if single else out

    def nominal_inertia(self, q: ArrayLike | None = None) -> FloatArray:
        """Diagonal ``b_ii`` of the mass matrix (armature included) [kg m²], (n,).

        Used to scale joint gains (``K_D = 2ζ·sqrt(K_P·b_ii)``). ``q`` defaults to
        the nominal pose ``qn`` if the robot defines one, else ``qz``.
        """
        if q is None:
            q = self.qn if "qn" in self.poses else self.qz
        return np.diagonal(self.mass_matrix(q), axis1=-2, axis2=-1).copy()

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> FloatArray | float:
        """Kinetic energy ``½ q̇ᵀ B(q) q̇`` [J] (links and motor armatures); float or (N,)."""
        (q2, qd2), single = _joint_arrays(self.n, q=q, qd=qd)
        assert q2 is not None and qd2 is not None
        M = self.mass_matrix(q2)
        e = 0.5 * np.einsum("ni,nij,nj->n", qd2, M, qd2)
        return float(e[0]) if single else e

    def forward_dynamics(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        viscous: bool = True,
        coulomb: bool = False,
        gravity: bool = True,
        wrench: ArrayLike | None = None,
        wrench_frame: WrenchFrame = "local",
    ) -> FloatArray:
        """Joint accelerations q̈ [rad/s²] under actuator torques ``tau`` [N m].

        The exact inverse of :meth:`inverse_dynamics` with the same switches:
        ``q̈ = B(q)⁻¹ (τ − C q̇ [− g] [− F q̇] [− τ_c(q̇)] [− Jᵀh])``, computed by
        Pinocchio's articulated-body algorithm (``aba``), which includes the
        armature. Shapes as in :meth:`inverse_dynamics`.
        """
        (q2, qd2, tau2), single = _joint_arrays(self.n, q=q, qd=qd, tau=tau)
        assert q2 is not None and qd2 is not None and tau2 is not None
        h, hsingle = _wrench_array(wrench, q2.shape[0])
        single = single and hsingle
        if viscous or coulomb:
            tau2 = tau2 - self._friction(qd2, viscous, coulomb)
        model = self.pin_model if gravity else self._model0
        data = self._data()[0 if gravity else 1]
        out = np.empty_like(q2)
        for i in range(q2.shape[0]):
            if h is None:
                out[i] = pin.aba(model, data, q2[i], qd2[i], tau2[i])
            else:
                fext = self._fext(data, q2[i], h[i], wrench_frame)
                out[i] = pin.aba(model, data, q2[i], qd2[i], tau2[i], fext)
        return out[0] if single else out

    # ----------------------------------------------------------- kinematics

    def fkine(self, q: ArrayLike) -> FloatArray:
        """End-effector pose in the base frame: (4, 4) homogeneous matrix, or (N, 4, 4)."""
        (q2,), single = _joint_arrays(self.n, q=q)
        assert q2 is not None
        m, d = self.pin_model, self._data()[0]
        out = np.empty((q2.shape[0], 4, 4))
        for i in range(q2.shape[0]):
            pin.forwardKinematics(m, d, q2[i])
            out[i] = pin.updateFramePlacement(m, d, self.ee_frame).homogeneous
        return out[0] if single else out

    def position(self, q: ArrayLike) -> FloatArray:
        """End-effector position in the base frame [m]: (3,) or (N, 3)."""
        return self.fkine(q)[..., :3, 3]

    def jacobian(self, q: ArrayLike, frame: WrenchFrame = "local") -> FloatArray:
        """End-effector geometric Jacobian (6, n) (linear rows first), or (N, 6, n).

        ``frame="local"``: velocities in end-effector axes (``τ = Jᵀh`` for a
        wrench h in those axes); ``"world"``: in base-frame axes at the
        end-effector origin.
        """
        ref = {"local": pin.ReferenceFrame.LOCAL, "world": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED}
        if frame not in ref:
            raise ValueError(f"frame must be 'local' or 'world', got {frame!r}")
        (q2,), single = _joint_arrays(self.n, q=q)
        assert q2 is not None
        m, d = self.pin_model, self._data()[0]
        out = np.empty((q2.shape[0], 6, self.n))
        for i in range(q2.shape[0]):
            out[i] = pin.computeFrameJacobian(m, d, q2[i], self.ee_frame, ref[frame])
        return out[0] if single else out

    def within_limits(self, q: ArrayLike) -> bool | NDArray[np.bool_]:
        """Whether ``q`` (n,) or (N, n) lies inside :attr:`qlim` (bool or (N,) bools)."""
        (q2,), single = _joint_arrays(self.n, q=q)
        assert q2 is not None
        ok = np.all((q2 >= self.qlim[0]) & (q2 <= self.qlim[1]), axis=1)
        return bool(ok[0]) if single else ok

    # ------------------------------------------------------------- helpers

    def _map(
        self, q: ArrayLike, fn: Callable[[pin.Model, pin.Data, FloatArray], FloatArray]
    ) -> FloatArray:
        (q2,), single = _joint_arrays(self.n, q=q)
        assert q2 is not None
        m, d = self.pin_model, self._data()[0]
        out = np.empty_like(q2)
        for i in range(q2.shape[0]):
            out[i] = fn(m, d, q2[i])
        return out[0] if single else out
