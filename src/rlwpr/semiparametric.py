"""A rigid-body model that adapts on-line, plus a local learner of what it cannot explain.

:class:`SemiparametricDynamics` predicts the joint torques of an arm from (q, q̇, q̈) as

    τ̂ = Y(q, q̇, q̈)·π + F(q̇, q̈)·φ + r(x),        x = (q, q̇, q̈)

* ``Y`` (n, 10·n) is Pinocchio's joint-torque regressor (``computeJointTorqueRegressor``):
  rigid-body inverse dynamics is linear in each body's 10 inertial parameters
  π_b = (m, m·c_x, m·c_y, m·c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz), the inertia about
  the body's joint frame origin;
* ``F`` is a block-diagonal joint basis, per joint the columns named by ``friction``
  (``"viscous"`` q̇ⱼ, ``"coulomb"`` σ(q̇ⱼ) a smooth sign, ``"coulomb_even"`` |σ(q̇ⱼ)| (with
  ``"coulomb"``: an asymmetric Coulomb law, zero at rest), ``"offset"`` 1) and, with
  ``armature=True``, the rotor inertia column q̈ⱼ;
* π, φ are learned on-line by recursive least squares with forgetting λ, regularised
  toward the URDF's values θ₀ with a prior of stated strength (per parameter a standard
  deviation σᵢ = ``prior_std``·|θ₀ᵢ| + ``prior_floor``[kind], against torque errors
  weighted by 1/``torque_scale``²): θ minimises
  ``Σₛ λᵗ⁻ˢ ‖W^½(τₛ − Aₛθ)‖² + Σᵢ (θᵢ − θ₀ᵢ)²/σᵢ²``, held in information form with the
  prior re-injected at every update so that it never decays (see
  :mod:`rlwpr._semiparametric_kernels`): the covariance stays bounded on trajectories that
  do not excite every parameter, however long;
* ``r`` is any rlwpr learner (``"lwpr"``, ``"rfwr"``, ``"rlwpr"``, ``"ssgpr"``, an instance,
  or ``None``) learning the residual τ − Y·π − F·φ on-line.

One :meth:`update` updates both, in the order ``order`` (default ``"residual_first"``: the
residual learner on τ minus the physics *before* this sample — its out-of-sample error —
then the parameters on τ; measured against the alternatives in ``docs/semiparametric.md``).

Physical consistency of π: :meth:`physical_consistency` reports, per body, the mass, the
smallest eigenvalue of the inertia about the centre of mass and of the pseudo-inertia;
``consistent=True`` predicts with π projected onto the consistent set (every body's 4×4
pseudo-inertia with eigenvalues ≥ a small floor), the least-squares estimate itself being
left unconstrained.

Files: :meth:`save` / :func:`rlwpr.load` (class ``"SemiparametricDynamics"`` of the model
format, docs/formats.md): the URDF's content (not its path), the information matrix and
vector, the prior, and the residual learner's own model file as an embedded byte array —
numbers and text only, nothing executed on loading.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import tempfile
import threading
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _semiparametric_kernels as K
from ._files import NpzReader, atomic_write
from ._kernels import widen_box
from ._version import MODEL_FORMAT, MODEL_FORMAT_VERSION, __version__
from .network import conf_code

Array = NDArray[np.float64]

__all__ = ["FRICTION_KINDS", "ORDERS", "RESIDUALS", "RESIDUAL_OUTSIDE",
           "SemiparametricDynamics"]

#: Names of the joint-basis columns (``friction=``); ``"armature"`` is added by ``armature=``.
FRICTION_KINDS = ("viscous", "coulomb", "coulomb_even", "offset")
#: Update orders (see :meth:`SemiparametricDynamics.update`).
ORDERS = ("physics_first", "residual_first", "joint")
#: Residual learners by name.
RESIDUALS = ("lwpr", "rfwr", "rlwpr", "ssgpr", "none")
#: The residual part outside the box of its learner's inputs (``residual_outside=``).
RESIDUAL_OUTSIDE = ("fade", "clip", "extrapolate")
#: Default absolute prior standard deviations, added to ``prior_std``·|θ₀|.
PRIOR_FLOOR = {"mass": 0.1, "moment": 0.05, "inertia": 0.01, "viscous": 0.5,
               "coulomb": 0.5, "coulomb_even": 0.5, "offset": 0.5, "armature": 0.05}
_INERTIAL_KINDS = ("mass",) + ("moment",) * 3 + ("inertia",) * 6
_CLASS = "SemiparametricDynamics"


def _bad(msg: str) -> ValueError:
    return ValueError(msg)


def _real(v: Any, name: str, lo: float, hi: float, lo_open: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) \
            or not (lo < v if lo_open else lo <= v) or not v <= hi:
        rng = f"({lo}, {hi}]" if lo_open else f"[{lo}, {hi}]"
        raise _bad(f"{name} must be a number in {rng}, got {v!r}")
    return float(v)


class SemiparametricDynamics:
    """Inverse dynamics τ̂(q, q̇, q̈) = rigid-body regressor·π + joint basis·φ + residual.

    Args:
        robot: a URDF file path, or a :class:`rlwpr.robots.Robot` (its kinematics, link
            inertias, armature and friction give θ₀).
        joints, lock: for a URDF path, the joints to model and those to lock (see
            :func:`rlwpr.robots.from_urdf`).
        residual: ``"lwpr"`` (default), ``"rfwr"``, ``"rlwpr"``, ``"ssgpr"``, ``"none"``/None,
            or a learner instance with n_in = 3n, n_out = n (``update``/``predict``).
        residual_params: parameters of a residual learner built by name (defaults: those
            of the E1 configuration, ``init_D`` 0.5 and ``w_gen`` 0.2, inputs divided by the
            spread of the first batch :meth:`fit` sees, or by the joint ranges/4, 1 rad/s
            and 10 rad/s² for a model learned by :meth:`update` alone). Checked here (a
            trial build); only for a residual learner given by name.
        friction: joint-basis columns, a subset of :data:`FRICTION_KINDS`.
        armature: add a rotor-inertia column q̈ⱼ per joint.
        gravity: the torques include gravity (False: the gravity-free torque, e.g. E1's
            ``tau_ff``).
        forgetting: λ in (0, 1] (0.9999: a window of about 10⁴ samples).
        prior_std: relative prior standard deviation of every parameter (0.5: ±50 %).
        prior_floor: absolute prior standard deviations by kind (``PRIOR_FLOOR`` keys:
            mass [kg], moment [kg m], inertia [kg m²], viscous [N m s/rad], coulomb,
            coulomb_even, offset [N m], armature [kg m²]); missing keys take the defaults.
        coulomb_smoothing: v_s [rad/s] of the smooth sign σ(v).
        coulomb_shape: ``"ramp"`` (σ = clip(v/v_s, −1, 1), default) or ``"tanh"``
            (tanh(v/v_s)).
        consistent: predict with the parameters projected onto the physically consistent
            set (see the module docstring).
        order: update order, one of :data:`ORDERS` (default ``"residual_first"``).
        torque_scale: per-joint torque scale s (weights 1/s²) [N m]: None (1 N m), a number,
            an (n,) array, or ``"auto"`` (the standard deviations of the first batch
            :meth:`fit` sees, 1 N m until then).
        residual_inputs: which parts of x the residual learner sees: ``"q,qd,qdd"``
            (default, 3n inputs), ``"q,qd"`` (2n) or ``"q"`` (n).
        residual_start: updates of the parameters alone before the residual learner starts
            learning (so that it does not learn the transient errors of parameters that
            are still converging).
        residual_outside: what the residual part is outside the box of the inputs the
            residual learner has learned from (per input, the smallest and largest value
            seen): ``"fade"`` (default) its prediction at the nearest point of the box
            times exp(−½‖d‖²), d the distance outside the box per input in units of a
            quarter of the box's width, so that far from its data the model is the
            physics alone, which is what extrapolates; ``"clip"`` the prediction at the
            nearest point of the box; ``"extrapolate"`` the learner's own (its local
            models' slopes carried on; a named ``"rlwpr"`` residual is then built with
            ``outside="extrapolate"`` unless ``residual_params`` says otherwise).
            Measured in docs/semiparametric.md §5 (KUKA trajectories that leave the
            training range). Files written without the box
            load with ``"extrapolate"``.
    """

    def __init__(self, robot: Any, *, joints: Sequence[str] | None = None,
                 lock: Mapping[str, float] | Sequence[str] | None = None,
                 residual: Any = "lwpr", residual_params: Mapping[str, Any] | None = None,
                 friction: Sequence[str] = ("viscous", "coulomb", "coulomb_even", "offset"),
                 armature: bool = True, gravity: bool = True, forgetting: float = 0.9999,
                 prior_std: float = 0.5, prior_floor: Mapping[str, float] | None = None,
                 coulomb_smoothing: float = 0.01, coulomb_shape: str = "ramp",
                 consistent: bool = False, order: str = "residual_first",
                 torque_scale: Any = None, residual_inputs: str = "q,qd,qdd",
                 residual_start: int = 0, residual_outside: str = "fade") -> None:
        from .robots import Robot, from_urdf_string, to_urdf

        if isinstance(robot, Robot):
            if joints is not None or lock is not None:
                raise _bad("joints= and lock= apply to a URDF path, not to a Robot")
            xml, self._robot = to_urdf(robot), robot
        elif isinstance(robot, str | os.PathLike):
            p = os.fspath(robot)
            if not os.path.isfile(p):
                raise _bad(f"URDF file not found: {p}")
            with open(p, encoding="utf-8") as fh:
                xml = fh.read()
            self._robot = from_urdf_string(xml, joints=joints, lock=lock, where=p)
        else:
            raise _bad("robot must be a URDF path or an rlwpr.robots.Robot, got "
                       f"{type(robot).__name__}")
        self._urdf = xml
        self._joints = None if joints is None else [str(j) for j in joints]
        self._lock = (None if lock is None else dict(lock) if isinstance(lock, Mapping)
                      else {str(k): None for k in lock})
        for name, v in (("residual_params", residual_params), ("prior_floor", prior_floor)):
            if v is not None and not (isinstance(v, Mapping) and all(isinstance(k, str)
                                                                     for k in v)):
                raise _bad(f"{name} must be None or a mapping of names to values, got {v!r}")
        params = {"friction": list(friction), "armature": armature, "gravity": gravity,
                  "forgetting": forgetting, "prior_std": prior_std,
                  "prior_floor": dict(prior_floor or {}),
                  "coulomb_smoothing": coulomb_smoothing, "coulomb_shape": coulomb_shape,
                  "consistent": consistent, "order": order, "torque_scale": torque_scale,
                  "residual_inputs": residual_inputs, "residual_start": residual_start,
                  "residual_outside": residual_outside}
        self._params = self._check_params(params)
        self._setup()
        self._residual_params = dict(residual_params or {})
        self._residual: Any = None
        self._residual_name = self._check_residual(residual)
        self._check_residual_params()
        self._n_updates = 0
        self._lock_obj = threading.RLock()

    # ------------------------------------------------------------------ set-up
    def _check_params(self, p: dict[str, Any]) -> dict[str, Any]:
        fr = p["friction"]
        if isinstance(fr, str):
            fr = [fr]
        bad = [k for k in fr if k not in FRICTION_KINDS]
        if bad or len(set(fr)) != len(fr):
            raise _bad(f"friction must be distinct names among {', '.join(FRICTION_KINDS)}; "
                       f"got {list(p['friction'])!r}")
        p["friction"] = [k for k in FRICTION_KINDS if k in fr]  # canonical order
        for name in ("armature", "gravity", "consistent"):
            if not isinstance(p[name], bool | np.bool_):
                raise _bad(f"{name} must be True or False, got {p[name]!r}")
            p[name] = bool(p[name])
        p["forgetting"] = _real(p["forgetting"], "forgetting", 0.0, 1.0, lo_open=True)
        p["prior_std"] = _real(p["prior_std"], "prior_std", 0.0, 1e6)
        p["coulomb_smoothing"] = _real(p["coulomb_smoothing"], "coulomb_smoothing", 0.0, 1e3)
        if p["coulomb_shape"] not in K.SIGN_IDS:
            raise _bad(f"coulomb_shape must be one of {', '.join(K.SIGN_IDS)}, got "
                       f"{p['coulomb_shape']!r}")
        ri = p["residual_inputs"]
        parts = ri.split(",") if isinstance(ri, str) else None
        if parts not in (["q"], ["q", "qd"], ["q", "qd", "qdd"]):
            raise _bad(f"residual_inputs must be 'q', 'q,qd' or 'q,qd,qdd', got {ri!r}")
        if p["residual_outside"] not in RESIDUAL_OUTSIDE:
            raise _bad(f"residual_outside must be one of {', '.join(RESIDUAL_OUTSIDE)}, got "
                       f"{p['residual_outside']!r}")
        rs = p["residual_start"]
        if isinstance(rs, bool) or not isinstance(rs, numbers.Integral) or rs < 0:
            raise _bad(f"residual_start must be a non-negative integer, got {rs!r}")
        p["residual_start"] = int(rs)
        if p["order"] not in ORDERS:
            raise _bad(f"order must be one of {', '.join(ORDERS)}, got {p['order']!r}")
        floor = p["prior_floor"]
        unknown = sorted(set(floor) - set(PRIOR_FLOOR))
        if unknown:
            raise _bad(f"prior_floor: unknown kind(s) {unknown}; kinds: "
                       f"{', '.join(PRIOR_FLOOR)}")
        p["prior_floor"] = {k: _real(v, f"prior_floor[{k!r}]", 0.0, 1e6)
                            for k, v in floor.items()}
        ts = p["torque_scale"]
        if ts is not None and not (isinstance(ts, str) and ts == "auto"):
            a = np.asarray(ts, dtype=np.float64)
            n = self._robot.n
            if a.ndim == 0:
                a = np.full(n, float(a))
            if a.shape != (n,) or not np.all(np.isfinite(a)) or not np.all(a > 0):
                raise _bad(f"torque_scale must be None, 'auto', a positive number or ({n},) "
                           f"positive numbers, got {ts!r}")
            p["torque_scale"] = a.tolist()
        if not (self._robot.n > 0 and self._robot.pin_model.njoints - 1 == self._robot.n):
            raise _bad("the model needs one body per joint (serial or tree of 1-DoF joints)")
        if p["prior_std"] == 0.0 and any(v == 0.0 for v in p["prior_floor"].values()):
            raise _bad("a zero prior standard deviation would fix the parameters: give "
                       "prior_std > 0 or positive floors")
        return p

    def _setup(self) -> None:
        import pinocchio as pin

        p, r = self._params, self._robot
        n = r.n
        self.n = n
        self.n_in, self.n_out = 3 * n, n
        self._shape_x = (3 * n,)
        self._pin = pin.Model(r.pin_model)
        if not p["gravity"]:
            self._pin.gravity = pin.Motion.Zero()
        self._pin_data = self._pin.createData()
        self._pin_lock = threading.Lock()
        kinds = list(p["friction"]) + (["armature"] if p["armature"] else [])
        self._kinds = np.array([K.BASIS_IDS[k] for k in kinds], dtype=np.int64)
        self._kind_names = kinds
        self.n_inertial = 10 * n
        self.n_params = 10 * n + n * len(kinds)
        th0 = np.empty(self.n_params)
        kind_of: list[str] = []
        for b in range(n):
            th0[10 * b:10 * b + 10] = r.pin_model.inertias[b + 1].toDynamicParameters()
            kind_of += list(_INERTIAL_KINDS)
        cp, cn = np.asarray(r.coulomb_pos), np.asarray(r.coulomb_neg)
        values = {"viscous": np.asarray(r.viscous), "coulomb": 0.5 * (cp - cn),
                  "coulomb_even": 0.5 * (cp + cn), "offset": np.zeros(n),
                  "armature": np.asarray(r.armature)}
        if "coulomb_even" not in kinds and "offset" in kinds:
            values["offset"] = 0.5 * (cp + cn)  # the asymmetry, as a constant
        o = 10 * n
        for j in range(n):
            for c, k in enumerate(kinds):
                th0[o + j * len(kinds) + c] = values[k][j]
                kind_of.append(k)
        floor = {**PRIOR_FLOOR, **p["prior_floor"]}
        sd = p["prior_std"] * np.abs(th0) + np.array([floor[k] for k in kind_of])
        if not np.all(sd > 0):
            raise _bad("a prior standard deviation is zero (a parameter whose URDF value is "
                       "0 with a zero floor): give positive prior_floor values")
        self.theta0 = th0
        self.prior_sd = sd
        self._lam0 = 1.0 / sd ** 2
        self._kind_of = kind_of
        ts = p["torque_scale"]
        self._w = np.ones(n) if ts is None or ts == "auto" else 1.0 / np.asarray(ts) ** 2
        self._w_set = not (isinstance(ts, str) and ts == "auto")
        self._rk = len(p["residual_inputs"].split(",")) * n  # the residual's input width
        # the box of the residual learner's inputs so far (lo > hi: nothing learned yet)
        self._rbox = np.array([np.full(self._rk, np.inf), np.full(self._rk, -np.inf)])
        self._xq = np.empty(self._rk)  # one sample's query point (update, predict)
        # the joint basis's constant arguments: smoothing velocity, smooth-sign id
        self._basis_args = (p["coulomb_smoothing"], K.SIGN_IDS[p["coulomb_shape"]])
        self._A = np.zeros((n, self.n_params))
        self._z = np.empty(self.n_params)
        self._tmp = np.empty(n)
        # double-buffered state: (R, b, Lc, theta, theta_used); the spare receives an update
        self._cur = self._fresh_state()
        self._spare = tuple(np.empty_like(a) for a in self._cur)

    def _fresh_state(self) -> tuple[Array, ...]:
        P = self.n_params
        R = np.diag(self._lam0)
        b = self._lam0 * self.theta0
        Lc, theta = np.empty((P, P)), np.empty(P)
        # θ = R⁻¹b as every later state (an update, a loaded file) computes it: θ₀ to
        # rounding, and a model saved before learning loads back bit for bit
        K._cholesky(R, Lc)
        K._solve_chol(Lc, b, theta)
        used = np.empty(P)
        self._consistent_copy(theta, used)
        return (R, b, Lc, theta, used)

    def _consistent_copy(self, theta: Array, used: Array) -> None:
        if self._params["consistent"]:
            K.project_consistent(theta, self.n, 1e-6, used)
        else:
            used[:] = theta

    def _check_residual(self, residual: Any) -> str:
        if residual is None or (isinstance(residual, str) and residual == "none"):
            return "none"
        if isinstance(residual, str):
            if residual not in RESIDUALS:
                raise _bad(f"residual must be one of {', '.join(RESIDUALS)} or a learner, got "
                           f"{residual!r}")
            return residual
        if not (hasattr(residual, "update") and hasattr(residual, "predict")):
            raise _bad("a residual learner needs update(x, y) and predict(x)")
        if getattr(residual, "n_in", None) != self._rk or \
                getattr(residual, "n_out", None) != self.n:
            raise _bad(f"the residual learner must have n_in = {self._rk} and n_out = "
                       f"{self.n}, got {getattr(residual, 'n_in', '?')}, "
                       f"{getattr(residual, 'n_out', '?')}")
        self._residual = residual
        return type(residual).__name__.lower()

    def _check_residual_params(self) -> None:
        """A named residual learner is built by the first update or fit (its input scales
        from the data): build one now with the default scales and drop it, so that bad
        ``residual_params`` are refused here, as a ValueError naming them (~1 ms); so are
        any for a residual learner not built by name (an instance, or none)."""
        if self._residual is not None or self._residual_name == "none":
            if self._residual_params:
                raise _bad("residual_params apply to a residual learner built by name ("
                           f"{', '.join(r for r in RESIDUALS if r != 'none')}), not to "
                           f"{'none' if self._residual is None else 'an instance'}")
            return
        try:
            self._build_residual(None, None)
        except (TypeError, ValueError) as exc:
            raise _bad(f"residual_params for the {self._residual_name} residual: {exc}") \
                from None
        finally:
            self._residual = None

    def _build_residual(self, X: Array | None, E: Array | None) -> None:
        """The residual learner of a name, its input scales from the batch X (or defaults)."""
        name = self._residual_name
        if self._residual is not None or name == "none":
            return
        n = self.n
        k = self._rk
        if X is not None and X.shape[0] > 1:
            spread = X[:, :k].std(axis=0)
            spread = np.where(spread > 1e-9, spread, 1.0)
        else:
            ql = np.asarray(self._robot.qlim)
            span = ql[1] - ql[0]
            qs = np.where(np.isfinite(span) & (span > 0), span / 4.0, 1.0)
            spread = np.concatenate([qs, np.ones(n), np.full(n, 10.0)])[:k]
        p = dict(self._residual_params)
        if name == "ssgpr":
            from .ssgpr import SSGPR

            es = 1.0 if E is None or E.shape[0] < 2 else float(np.mean(E.var(axis=0)))
            p.setdefault("n_features", 200)
            p.setdefault("length_scales", (2.0 * spread).tolist())
            p.setdefault("signal_var", max(es, 1e-6))
            p.setdefault("noise_var", max(0.01 * es, 1e-8))
            self._residual = SSGPR(k, n, **p)
            return
        from .lwpr import LWPR, RFWR
        from .recurrent import RLWPR

        cls = {"lwpr": LWPR, "rfwr": RFWR, "rlwpr": RLWPR}[name]
        p.setdefault("init_D", 0.5)
        p.setdefault("w_gen", 0.2)
        p.setdefault("norm_in", spread.tolist())
        if name == "rlwpr" and self._params["residual_outside"] == "extrapolate":
            # "extrapolate" is the local models' slopes carried on: RLWPR's own default
            # (clip into its box of learned inputs) would override it
            p.setdefault("outside", "extrapolate")
        if E is not None and E.shape[0] > 1:
            es = E.std(axis=0)
            p.setdefault("norm_out", np.where(es > 1e-9, es, 1.0).tolist())
        self._residual = cls(k, n, **p)

    # ------------------------------------------------------------------ properties
    @property
    def params(self) -> dict[str, Any]:
        """The constructor parameters (a copy; the residual by name)."""
        return {**json.loads(json.dumps(self._params)), "residual": self._residual_name}

    @property
    def robot(self) -> Any:
        """The :class:`rlwpr.robots.Robot` (kinematics; its inertias are θ₀)."""
        return self._robot

    @property
    def residual(self) -> Any:
        """The residual learner (None before it is built, or with ``residual="none"``)."""
        return self._residual

    @property
    def theta(self) -> Array:
        """The current least-squares parameters θ = (π, φ) (p,) (a copy)."""
        return self._cur[3].copy()

    @property
    def theta_used(self) -> Array:
        """The parameters predictions use (θ, or its consistent projection)."""
        return self._cur[4].copy()

    @property
    def parameter_names(self) -> list[str]:
        """Names of the entries of θ: ``body.m``, ``body.mcx`` … ``joint.viscous`` …"""
        m = self._pin
        inert = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
        out = [f"{m.names[b + 1]}.{s}" for b in range(self.n) for s in inert]
        out += [f"{m.names[j + 1]}.{k}" for j in range(self.n) for k in self._kind_names]
        return out

    @property
    def num_rfs(self) -> list[int]:
        """The residual learner's receptive fields per joint (zeros without one)."""
        rf = getattr(self._residual, "num_rfs", None)
        return list(rf) if rf is not None else [0] * self.n

    @property
    def n_data(self) -> int:
        """Number of updates so far."""
        return self._n_updates

    @property
    def covariance(self) -> Array:
        """R⁻¹, the parameters' posterior covariance for unit-weighted torque noise (p, p)."""
        Lc = self._cur[2]
        Linv = np.linalg.inv(Lc)
        return Linv.T @ Linv

    # ------------------------------------------------------------------ validation
    def _vec(self, a: ArrayLike, size: int, name: str) -> Array:
        """``a`` as a C-contiguous writeable float64 (size,) vector, checked finite (the
        kernels' own array type: a strided or read-only one is copied, not compiled for)."""
        if type(a) is np.ndarray and a.dtype == np.float64 and a.shape == (size,) \
                and a.flags.c_contiguous and a.flags.writeable:
            if not K.all_finite(a):
                raise _bad(f"{name} contains NaN or inf")
            return a
        arr = np.asarray(a)
        if arr.dtype.kind not in "biuf":
            raise _bad(f"{name} must be numeric, got dtype {arr.dtype}")
        arr = np.array(arr, dtype=np.float64, order="C",
                       copy=None if arr.flags.writeable else True)
        if arr.shape != (size,):
            raise _bad(f"{name} must have shape ({size},), got {arr.shape}")
        if not np.isfinite(arr).all():
            raise _bad(f"{name} contains NaN or inf")
        return arr

    def _batch(self, a: ArrayLike, size: int, name: str) -> Array:
        arr = np.asarray(a)
        if arr.dtype.kind not in "biuf":
            raise _bad(f"{name} must be numeric, got dtype {arr.dtype}")
        arr = np.ascontiguousarray(arr, dtype=np.float64)
        if arr.ndim == 1 and arr.shape == (size,):
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != size or arr.shape[0] == 0:
            raise _bad(f"{name} must have shape (N, {size}) with N >= 1, got {arr.shape}")
        if not np.isfinite(arr).all():
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise _bad(f"{name} contains NaN or inf (first at row {bad[0]}, column {bad[1]})")
        return arr

    # ------------------------------------------------------------------ the regressor
    def regressor(self, x: ArrayLike) -> Array:
        """A(x) = [Y | F] (n, p) at one x = (q, q̇, q̈) (a copy)."""
        return self._regress(self._vec(x, self.n_in, "x")).copy()

    def _regress(self, x: Array) -> Array:
        import pinocchio as pin

        n = self.n
        q, qd, qdd = x[:n], x[n:2 * n], x[2 * n:]
        with self._pin_lock:
            Y = pin.computeJointTorqueRegressor(self._pin, self._pin_data, q, qd, qdd)
        A = self._A
        A[:, :10 * n] = Y
        K.joint_basis(qd, qdd, self._kinds, *self._basis_args, A, 10 * n)
        return A

    def physics(self, X: ArrayLike) -> Array:
        """The parametric part alone, A(x)·θ (predictions' parameters), (n,) or (N, n)."""
        arr = np.asarray(X)
        single = arr.ndim == 1
        Xv = self._batch(X, self.n_in, "X")
        out = np.empty((Xv.shape[0], self.n))
        with self._lock_obj:
            th = self._cur[4]
            for i in range(Xv.shape[0]):
                K.apply(self._regress(Xv[i]), th, out[i])
        return out[0] if single else out

    # ------------------------------------------------------------------ learning
    def update(self, x: ArrayLike, tau: ArrayLike) -> Array:
        """Learn one sample; returns the prediction made before learning it (n,).

        Orders (``order=``): ``"physics_first"`` — θ by RLS on τ, then the residual
        learner on τ − A(x)θ_new; ``"residual_first"`` — the residual learner on
        τ − A(x)θ_old, then θ on τ; ``"joint"`` — θ on τ − r(x) (the residual's prediction
        before the update), then the residual learner on τ − A(x)θ_new. Bad input raises
        ValueError and changes nothing."""
        xv = self._vec(x, self.n_in, "x")
        yv = self._vec(tau, self.n_out, "tau")
        with self._lock_obj:
            if self._residual is None and self._residual_name != "none":
                self._build_residual(None, None)
            A = self._regress(xv)
            cur = self._cur
            phys = np.empty(self.n)
            K.apply(A, cur[4], phys)
            res = self._residual
            learn_res = res is not None and self._n_updates >= self._params["residual_start"]
            xr = xv[:self._rk]
            if res is None:
                r_pre = np.zeros(self.n)
            else:
                xq, gate = self._residual_query(xr)
                r_pre = gate * self._residual_step(xq)
            before = phys + r_pre
            order = self._params["order"]
            target = yv - r_pre if order == "joint" else yv
            # the parameters' update goes to the spare buffers first; the current state is
            # replaced only once the residual learner has learned too (its range checks may
            # raise): a failure anywhere leaves the model as it was
            sp = self._spare
            if not K.rls_step(cur[0], cur[1], A, target, self._w, self._params["forgetting"],
                              self._lam0, self.theta0, sp[0], sp[1], sp[2], sp[3]):
                raise _bad("the parameter update lost positive definiteness (values too "
                           "large?); the model is unchanged")
            self._consistent_copy(sp[3], sp[4])
            if learn_res:
                if order != "residual_first":  # the error left by the updated parameters
                    K.apply(A, sp[4], phys)
                res.update(xr, yv - phys)
                widen_box(self._rbox, xr)
            self._cur, self._spare = sp, cur
            self._n_updates += 1
            return before

    def fit(self, X: ArrayLike, Y: ArrayLike, epochs: int = 1, shuffle: bool = False,
            seed: int = 0, groups: ArrayLike | None = None) -> SemiparametricDynamics:
        """Learn the rows of (X, Y) by :meth:`update`, ``epochs`` times (in order, or
        shuffled with ``seed``). The first batch sets a named residual learner's input
        (and output) scales and, with ``torque_scale="auto"``, the torque weights.

        ``groups`` (N,): trajectory ids (a trajectory is a run of equal consecutive ids).
        With a recurrent residual learner (RLWPR) each trajectory is learned in time
        order from a reset state, the trajectories in a shuffled order with ``shuffle``;
        without ``groups`` a recurrent model learns (X, Y) as one trajectory continuing
        the current one, and ``shuffle=True`` is refused. Other models ignore ``groups``."""
        Xv = self._batch(X, self.n_in, "X")
        Yv = self._batch(Y, self.n_out, "Y")
        if Xv.shape[0] != Yv.shape[0]:
            raise _bad(f"X and Y have different numbers of rows ({Xv.shape[0]} != "
                       f"{Yv.shape[0]})")
        if isinstance(epochs, bool) or not isinstance(epochs, numbers.Integral) or epochs < 1:
            raise _bad(f"epochs must be a positive integer, got {epochs!r}")
        recurrent = self.is_recurrent or (self._residual is None
                                          and self._residual_name == "rlwpr")
        bounds = None
        if groups is not None:
            g = np.asarray(groups)
            if g.ndim != 1 or g.shape[0] != Xv.shape[0]:
                raise _bad(f"groups must have shape ({Xv.shape[0]},), got {g.shape}")
            cuts = np.flatnonzero(g[1:] != g[:-1]) + 1
            edges = np.concatenate([[0], cuts, [g.shape[0]]])
            bounds = list(zip(edges[:-1].tolist(), edges[1:].tolist(), strict=True))
        if shuffle and recurrent and bounds is None:
            raise _bad("a recurrent residual learner (RLWPR) learns trajectories in time "
                       "order: give groups= (trajectory ids) to shuffle whole trajectories, "
                       "or shuffle=False")
        with self._lock_obj:
            if not self._w_set and Yv.shape[0] > 1:
                s = Yv.std(axis=0)
                self._w = 1.0 / np.where(s > 1e-9, s, 1.0) ** 2
                self._w_set = True
            if self._residual is None and self._residual_name != "none":
                self._build_residual(Xv, Yv - self.physics(Xv))
            rng = np.random.default_rng(seed)
            for _ in range(int(epochs)):
                if recurrent and bounds is not None:
                    order = rng.permutation(len(bounds)) if shuffle else range(len(bounds))
                    for k in order:
                        self.reset()
                        for i in range(*bounds[k]):
                            self.update(Xv[i], Yv[i])
                    self.reset()
                    continue
                idx = rng.permutation(Xv.shape[0]) if shuffle else range(Xv.shape[0])
                for i in idx:
                    self.update(Xv[i], Yv[i])
        return self

    partial_fit = fit

    # ------------------------------------------------------------------ prediction
    def predict(self, X: ArrayLike, cutoff: float | None = None, return_conf: bool = False,
                *, conf_form: str = "c") -> Any:
        """τ̂ for one x (3n,) → (n,) or a batch (N, 3n) → (N, n).

        ``cutoff`` is accepted for the networks' call signature ``predict(x, cutoff)`` (the
        feed-forward modules of :mod:`rlwpr.control` use it) and ignored: a named residual
        learner uses its own default.

        ``return_conf``: also a one-sigma confidence (same shape): the root sum of squares
        of the parameters' part, √(a_j R⁻¹ a_jᵀ) (for torque noise of scale
        ``torque_scale``), and the residual learner's own (LWPR/RFWR/RLWPR confidence,
        SSGPR predictive standard deviation).

        ``conf_form``: the form of an LWPR/RFWR/RLWPR residual's confidence, as
        :meth:`rlwpr.network.Network.predict` (``"c"``, the C library's one-pass formula,
        default; ``"two_pass"``, the same quantity without its cancellation); checked
        whatever the residual (a bad value: ValueError, nothing predicted); the
        parameters' part and an SSGPR residual's standard deviation have one form.

        A recurrent residual (RLWPR, :attr:`is_recurrent`): one x is the step the next
        :meth:`update` will learn (its state unchanged, as ``predict_one(advance=False)``);
        a batch is one trajectory in time order from a reset state, free-running
        (``predict_sequence``): predict whole trajectories one at a time."""
        if type(conf_form) is not str or conf_form != "c":
            conf_code(return_conf, conf_form)  # raises on an unknown form
        if return_conf is False and type(X) is np.ndarray and X.shape == self._shape_x:
            # one sample, the control loop's call: no batch-shaped intermediates; the
            # residual learner's own one-sample predict, as update() calls it (so that
            # this is the prediction update() returns, bit for bit)
            xv = self._vec(X, self.n_in, "X")
            with self._lock_obj:
                out = np.empty(self.n)
                K.apply(self._regress(xv), self._cur[4], out)
                if self._residual is not None:
                    xq, gate = self._residual_query(xv[:self._rk])
                    out += gate * self._residual_step(xq)
            return out
        arr = np.asarray(X)
        single = arr.ndim == 1
        Xv = self._batch(X, self.n_in, "X")
        N, n = Xv.shape[0], self.n
        out = np.empty((N, n))
        conf = np.zeros((N, n)) if return_conf else None
        with self._lock_obj:
            cur = self._cur
            res = self._residual
            v = np.empty(n)
            for i in range(N):
                A = self._regress(Xv[i])
                K.apply(A, cur[4], out[i])
                if conf is not None:
                    K.predictive_var(cur[2], A, self._z, v)
                    conf[i] = v / self._w
            if res is not None:
                Xr, gate = self._residual_query(np.ascontiguousarray(Xv[:, :self._rk]))
                if self.is_recurrent:
                    r, c = self._recurrent_residual(Xr, single, conf is not None, conf_form)
                elif conf is None:
                    r, c = np.asarray(res.predict(Xr)).reshape(N, n), None
                else:
                    r, c = self._residual_conf(Xr, conf_form)
                out += (gate[:, None] if isinstance(gate, np.ndarray) else gate) * r
                if conf is not None:
                    conf += c ** 2
        if conf is not None:
            np.sqrt(conf, out=conf)
            return (out[0], conf[0]) if single else (out, conf)
        return out[0] if single else out

    def _residual_query(self, Xr: Array) -> tuple[Array, Any]:
        """Where to query the residual learner for Xr (rk,) or (N, rk), and the weight of
        its prediction (a number, or (N,)): ``residual_outside`` (the constructor's
        docstring); the learner's own query and weight 1 before it has learned."""
        mode = self._params["residual_outside"]
        lo, hi = self._rbox
        if mode == "extrapolate" or not lo[0] <= hi[0]:
            return Xr, 1.0
        if Xr.ndim == 1:  # one sample (update, predict, jacobian): a preallocated buffer
            return self._xq, K.box_query_one(Xr, lo, hi, mode == "fade", self._xq)
        Xc, gate = np.empty_like(Xr), np.empty(Xr.shape[0])
        K.box_query(Xr, lo, hi, mode == "fade", Xc, gate)
        return Xc, (gate if mode == "fade" else 1.0)

    @property
    def is_recurrent(self) -> bool:
        """True with a recurrent residual learner (RLWPR): its output depends on the
        samples before, so :meth:`predict` of a batch is one trajectory (see there)."""
        return hasattr(self._residual, "predict_sequence")

    def reset(self, tau_prev: ArrayLike | None = None) -> None:
        """Start a new trajectory: a recurrent residual learner's state is reset (its
        recurrent input before the first step: the residual part of ``tau_prev``, default
        0; see :meth:`rlwpr.RLWPR.reset`). Nothing to do for the other learners."""
        if self.is_recurrent:
            with self._lock_obj:
                self._residual.reset(tau_prev)

    def _residual_step(self, xr: Array) -> Array:
        """The residual learner's prediction at xr before it learns this sample (a
        recurrent one: the step the next update will take, its state unchanged)."""
        res = self._residual
        if self.is_recurrent:
            return np.array(res.predict_one(xr, advance=False), dtype=np.float64)
        return np.asarray(res.predict(xr), dtype=np.float64)

    def _recurrent_residual(self, Xr: Array, single: bool, conf: bool, conf_form: str = "c"
                            ) -> tuple[Array, Array | None]:
        """A recurrent residual: one sample as the next step (state unchanged), a batch as
        one trajectory from a reset state (``predict_sequence``, free-running)."""
        res = self._residual
        if single:
            got = res.predict_one(Xr[0], advance=False, return_conf=conf, conf_form=conf_form)
        else:
            got = res.predict_sequence(Xr, return_conf=conf, conf_form=conf_form)
        r, c = got if conf else (got, None)
        return np.asarray(r).reshape(Xr.shape[0], self.n), (
            None if c is None else np.asarray(c).reshape(Xr.shape[0], self.n))

    def _residual_conf(self, Xv: Array, conf_form: str = "c") -> tuple[Array, Array]:
        """The residual learner's prediction and one-sigma confidence at Xv (N, rk): an
        SSGPR's predictive standard deviation, a network's confidence of ``conf_form``; a
        learner instance without a confidence adds none (a ``conf_form`` other than
        "c" is then refused)."""
        res = self._residual
        name = type(res).__name__
        if name == "SSGPR":
            r, var = res.predict(Xv, return_var=True)
            return np.asarray(r), np.sqrt(np.asarray(var))
        kw = {} if conf_form == "c" else {"conf_form": conf_form}
        try:
            r, c = res.predict(Xv, return_conf=True, **kw)
        except TypeError:
            if kw:
                raise _bad(f"the residual learner ({self._residual_name}) takes no "
                           f"conf_form") from None
            return np.asarray(res.predict(Xv)), np.zeros((Xv.shape[0], self.n))
        return np.asarray(r), np.asarray(c)

    def jacobian(self, x: ArrayLike, cutoff: float | None = None) -> Array:
        """∂τ̂/∂x (n, 3n) at one x = (q, q̇, q̈): columns ∂/∂q, ∂/∂q̇, ∂/∂q̈ [N m per unit of
        each input].

        The rigid-body part is Pinocchio's analytical RNEA derivatives
        (``computeRNEADerivatives``) of a model whose inertias are the parameters
        predictions use (π of :attr:`theta_used`; RNEA is linear in them, so physically
        inconsistent values are differentiated as they are); the joint basis is
        differentiated in closed form (the Coulomb ramp's slope is 1/v_s inside |q̇| < v_s
        and 0 outside); the residual learner adds its own ``jacobian`` (LWPR, RFWR, RLWPR —
        its recurrent part held fixed — with ``cutoff``, or its default). A residual
        learner without one (SSGPR) raises ValueError; ``residual="none"`` has none to add.
        About 10 µs for the physics of a 7-joint arm, plus the residual's."""
        import pinocchio as pin

        xv = self._vec(x, self.n_in, "x")
        n = self.n
        with self._lock_obj:
            res = self._residual
            if res is not None and not hasattr(res, "jacobian"):
                raise _bad(f"the residual learner ({self._residual_name}) has no jacobian")
            th = self._cur[4]
            q, qd, qdd = xv[:n], xv[n:2 * n], xv[2 * n:]
            J = np.zeros((n, 3 * n))
            for sign, (m, d) in self._jac_models(th):
                pin.computeRNEADerivatives(m, d, q, qd, qdd)
                K.add_rnea_derivatives(J, sign, d.dtau_dq, d.dtau_dv, d.M)
            K.joint_basis_jacobian(qd, self._kinds, *self._basis_args, th, 10 * n, J)
            if res is not None:
                J[:, :self._rk] += self._residual_jacobian(
                    np.ascontiguousarray(xv[:self._rk]), cutoff)
        return J

    def _residual_jacobian(self, xr: Array, cutoff: float | None) -> Array:
        """∂/∂xr of the residual part gate(xr)·r(x_c(xr)) (``residual_outside``): the
        learner's jacobian at the query point, zero along inputs clipped at the box, and
        with ``"fade"`` the gate's own derivative times the prediction."""
        res = self._residual
        xq, gate = self._residual_query(xr)
        Jr = np.array(res.jacobian(xq) if cutoff is None else res.jacobian(xq, cutoff),
                      dtype=np.float64)
        if xq is xr:
            return Jr
        Jr[:, xq != xr] = 0.0
        if self._params["residual_outside"] == "fade":
            L = np.maximum(0.25 * (self._rbox[1] - self._rbox[0]), 1e-12)
            Jr = gate * Jr - np.outer(self._residual_step(xq), gate * (xr - xq) / L ** 2)
        return Jr

    def _jac_models(self, th: Array) -> list[tuple[float, tuple[Any, Any]]]:
        """(sign, (Pinocchio model, data)) pairs whose RNEA derivatives, summed with their
        signs, are those of A(x)·θ's rigid-body part: the prediction model's kinematics and
        gravity, no armature (a joint-basis column here), the inertias of θ.

        A Pinocchio inertia is (m, c = mc/m, I about c): a body whose mass is near 0 (the
        PUMA's link 1; an estimate passing through 0) is not representable. By linearity
        such a body is taken as (π + δ) − δ, δ a 1 kg point mass at its joint origin: the
        δ bodies alone form a second model, subtracted. The inertias are rebuilt only when
        θ has changed since the last call."""
        import pinocchio as pin

        n = self.n
        key = (self._n_updates, id(th))
        cache = getattr(self, "_jac_cache", None)
        if cache is not None and cache[0] == key and np.array_equal(cache[1], th):
            return cache[2]
        pis = [th[10 * b:10 * b + 10] for b in range(n)]
        shift = [abs(p[0]) < 0.5 for p in pis]
        unit = np.zeros(10)
        unit[0] = 1.0
        ws = getattr(self, "_jac_ws", None)
        if ws is None:
            ws = self._jac_ws = []
            for _ in range(2):
                m = pin.Model(self._pin)
                m.armature[:] = 0.0
                ws.append((m, m.createData()))
        m0, m1 = ws[0][0], ws[1][0]
        for b in range(n):
            m0.inertias[b + 1] = pin.Inertia.FromDynamicParameters(
                pis[b] + unit if shift[b] else pis[b])
            m1.inertias[b + 1] = (pin.Inertia.FromDynamicParameters(unit) if shift[b]
                                  else pin.Inertia.Zero())
        pairs = [(1.0, ws[0])] + ([(-1.0, ws[1])] if any(shift) else [])
        self._jac_cache = (key, th.copy(), pairs)
        return pairs

    def rules(self, output: int = 0, **kwargs: Any) -> Any:
        """The residual learner's rule base for one joint (see :func:`rlwpr.fuzzy.extract_rules`).
        The rules describe the residual only: the torque is the physics plus their output."""
        res = self._residual
        if res is None and self._residual_name != "none":
            raise _bad(f"the residual learner ({self._residual_name}) is built by the first "
                       "update: this model has learned nothing yet, so it has no rules")
        if res is None or not hasattr(res, "rules"):
            raise _bad(f"the residual learner ({self._residual_name}) has no rules")
        return res.rules(output=output, **kwargs)

    # ------------------------------------------------------------------ physics reports
    def physical_consistency(self, which: str = "theta") -> list[dict[str, Any]]:
        """Per body of the identified parameters (``which``: "theta" the least-squares
        estimate, "used" the parameters predictions use, "prior" θ₀): mass [kg], the
        smallest eigenvalue of the inertia about the centre of mass [kg m²], the smallest
        eigenvalue of the pseudo-inertia; ``consistent``: mass > 0 and the inertia about the
        centre of mass positive definite; ``fully_consistent``: the pseudo-inertia positive
        definite too (which adds the triangle inequalities of the principal moments; what
        ``consistent=True`` projects onto)."""
        th = {"theta": self._cur[3], "used": self._cur[4], "prior": self.theta0}.get(which)
        if th is None:
            raise _bad(f"which must be 'theta', 'used' or 'prior', got {which!r}")
        out = np.empty((self.n, 3))
        K.consistency(th, self.n, out)
        names = [self._pin.names[b + 1] for b in range(self.n)]
        return [{"body": names[b], "mass": float(out[b, 0]), "min_eig_inertia_com":
                 float(out[b, 1]), "min_eig_pseudo_inertia": float(out[b, 2]),
                 "consistent": bool(out[b, 0] > 0 and out[b, 1] > 0),
                 "fully_consistent": bool(out[b, 0] > 0 and out[b, 1] > 0 and out[b, 2] > 0)}
                for b in range(self.n)]

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model (atomic; read back by :func:`rlwpr.load`)."""
        with self._lock_obj:
            header = {"format": MODEL_FORMAT, "format_version": MODEL_FORMAT_VERSION,
                      "class": _CLASS, "n_in": self.n_in, "n_out": self.n_out,
                      "params": self.params, "joints": self._joints,
                      "lock": self._lock, "residual_params": self._residual_params,
                      "n_updates": self._n_updates, "w_set": self._w_set,
                      "library_version": __version__,
                      # not URDF fields: a model built from a Robot keeps its prior
                      "joint_dynamics": {k: np.asarray(getattr(self._robot, k)).tolist()
                                         for k in _JOINT_DYNAMICS}}
            arrays = {"R": self._cur[0].copy(), "b": self._cur[1].copy(),
                      "theta0": self.theta0.copy(), "prior_sd": self.prior_sd.copy(),
                      "w": self._w.copy()}
            # the residual's input box (+inf / -inf before it has learned)
            arrays["residual_lo"], arrays["residual_hi"] = self._rbox.copy()
            if self._residual is not None:
                arrays["residual"] = np.frombuffer(_model_bytes(self._residual),
                                                   dtype=np.uint8).copy()
        text = np.array(json.dumps(header))
        urdf = np.array(self._urdf)
        atomic_write(path, lambda fh: np.savez_compressed(fh, header=text, urdf=urdf,
                                                          **arrays))

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, max_bytes: int | None = None
             ) -> SemiparametricDynamics:
        """Read a file written by :meth:`save` (also reached through :func:`rlwpr.load`;
        ``max_bytes`` as there: the read budget of the file's arrays). Every array is
        checked (shapes against the URDF's model, finite, R symmetric positive definite,
        the prior equal to the URDF's) before the model is used."""
        where = repr(os.fspath(path))
        need = ("header", "urdf", "R", "b", "theta0", "prior_sd", "w")
        with NpzReader(path, "rlwpr semiparametric model file", budget=max_bytes) as z:
            header = z.json_header(need, "semiparametric model file", where)
            urdf = z.read_text("urdf", max_chars=16 << 20)
            arrays = {k: z.read(k, np.float64) for k in need[2:]}
            blob = z.read("residual", np.uint8, (None,)) if "residual" in z.names else None
            box = {k: z.read(k, np.float64) for k in ("residual_lo", "residual_hi")
                   if k in z.names}
        if not isinstance(header, dict) or header.get("format") != MODEL_FORMAT \
                or header.get("class") != _CLASS:
            raise ValueError(f"{where} is not an rlwpr semiparametric model file")
        ver = header.get("format_version")
        if not isinstance(ver, int) or not 1 <= ver <= MODEL_FORMAT_VERSION:
            raise ValueError(f"{where} has format version {ver!r}; this library reads "
                             f"1..{MODEL_FORMAT_VERSION}")
        p = header.get("params")
        if not isinstance(p, dict):
            raise ValueError(f"{where}: header field 'params' must be an object")
        p = dict(p)
        if len(box) < 2:  # written before the residual's input box was kept
            p["residual_outside"] = "extrapolate"
        rname = p.pop("residual", "none")
        nu = header.get("n_updates", 0)
        if isinstance(nu, bool) or not isinstance(nu, int) or nu < 0:
            raise ValueError(f"{where}: invalid n_updates {nu!r}")
        # a named residual learner is built on the first update: a model saved before any
        # has none embedded (and is loaded so, to be built as the saved one would be)
        if rname not in RESIDUALS or (blob is not None and rname == "none") \
                or (blob is None and rname != "none" and nu > 0):
            raise ValueError(f"{where}: residual {rname!r} does not match the file's entries")
        from .robots import from_urdf_string

        try:
            robot = from_urdf_string(urdf, joints=header.get("joints"),
                                     lock=header.get("lock"), where=where)
            robot = _with_joint_dynamics(robot, header.get("joint_dynamics"))
            model = cls(robot, residual="none", **p)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"invalid model in {where}: {exc}") from None
        model._urdf = urdf
        model._joints, model._lock = header.get("joints"), header.get("lock")
        P, n = model.n_params, model.n
        shapes = {"R": (P, P), "b": (P,), "theta0": (P,), "prior_sd": (P,), "w": (n,)}
        for k, shp in shapes.items():
            a = arrays[k]
            if a.shape != shp:
                raise ValueError(f"entry {k} in {where} has shape {a.shape}, expected {shp}")
            if not np.isfinite(a).all():
                raise ValueError(f"entry {k} in {where} has NaN or inf")
        if not np.all(arrays["w"] > 0) or not np.all(arrays["prior_sd"] > 0):
            raise ValueError(f"{where}: weights and prior deviations must be positive")
        if not (np.allclose(arrays["theta0"], model.theta0, rtol=1e-9, atol=1e-12)
                and np.allclose(arrays["prior_sd"], model.prior_sd, rtol=1e-9, atol=1e-12)):
            raise ValueError(f"{where}: the stored prior differs from its URDF and parameters")
        R = arrays["R"]
        if not np.allclose(R, R.T, rtol=1e-12, atol=0.0):
            raise ValueError(f"{where}: the information matrix R is not symmetric")
        cur = model._cur
        cur[0][:] = R
        cur[1][:] = arrays["b"]
        if not K._cholesky(cur[0], cur[2]):
            raise ValueError(f"{where}: the information matrix R is not positive definite")
        K._solve_chol(cur[2], cur[1], cur[3])
        model._consistent_copy(cur[3], cur[4])
        model._w = arrays["w"].copy()
        if len(box) == 2:
            lo, hi = box["residual_lo"], box["residual_hi"]
            empty = np.all(lo == np.inf) and np.all(hi == -np.inf)
            if lo.shape != (model._rk,) or hi.shape != (model._rk,) or (not empty and not (
                    np.isfinite(lo).all() and np.isfinite(hi).all() and np.all(lo <= hi))):
                raise ValueError(f"{where}: the residual's input box must be two "
                                 f"({model._rk},) arrays, finite with lo <= hi (or +inf "
                                 "and -inf before the residual has learned)")
            model._rbox[0], model._rbox[1] = lo, hi
        model._n_updates = nu
        model._w_set = bool(header.get("w_set", True))
        rp = header.get("residual_params", {})
        if not isinstance(rp, dict):
            raise ValueError(f"{where}: header field 'residual_params' must be an object")
        model._residual_params = rp
        model._residual_name = rname
        if blob is None and rname != "none":  # a learner to be built by the first update
            try:
                model._check_residual_params()
            except ValueError as exc:
                raise ValueError(f"invalid model in {where}: {exc}") from None
        if blob is not None:
            res = _model_from_bytes(blob.tobytes(), where)
            if getattr(res, "n_in", None) != model._rk or getattr(res, "n_out", None) != n:
                raise ValueError(f"{where}: the embedded residual learner has the wrong size")
            model._residual = res
        return model

    def __repr__(self) -> str:
        return (f"SemiparametricDynamics(n={self.n}, params={self.n_params}, residual="
                f"{self._residual_name}, n_data={self._n_updates})")


#: The robot's joint coefficients a model file stores beside the URDF (which has no field
#: for armature or an asymmetric Coulomb law): they are part of the prior θ₀.
_JOINT_DYNAMICS = ("viscous", "coulomb_pos", "coulomb_neg", "armature")


def _with_joint_dynamics(robot: Any, jd: Any) -> Any:
    """``robot`` with a model file's stored joint coefficients (None: a file written
    before they were stored; the URDF's values stand)."""
    if jd is None:
        return robot
    if not isinstance(jd, dict) or set(jd) != set(_JOINT_DYNAMICS):
        raise ValueError(f"'joint_dynamics' must have the entries {', '.join(_JOINT_DYNAMICS)}")
    vals = {}
    for k in _JOINT_DYNAMICS:
        v = jd[k]
        if not (isinstance(v, list) and len(v) == robot.n
                and all(isinstance(e, int | float) and not isinstance(e, bool) for e in v)):
            raise ValueError(f"joint_dynamics.{k} must be a list of {robot.n} numbers")
        a = np.array(v, dtype=np.float64)
        if not np.isfinite(a).all():
            raise ValueError(f"joint_dynamics.{k} has NaN or inf")
        vals[k] = a
    return robot.with_friction(vals["viscous"], vals["coulomb_pos"],
                               vals["coulomb_neg"]).with_armature(vals["armature"])


def _model_bytes(model: Any) -> bytes:
    """The bytes of ``model``'s own model file (rlwpr.save into a private temp folder)."""
    from .io import save

    with tempfile.TemporaryDirectory(prefix="rlwpr-") as d:
        p = os.path.join(d, "residual.npz")
        save(model, p)
        with open(p, "rb") as fh:
            return fh.read()


def _model_from_bytes(data: bytes, where: str) -> Any:
    """Load an embedded model file (through rlwpr.load: the same bounded, validated reader)."""
    from .io import load

    with tempfile.TemporaryDirectory(prefix="rlwpr-") as d:
        p = os.path.join(d, "residual.npz")
        with open(p, "wb") as fh:
            fh.write(data)
        try:
            return load(p)
        except ValueError as exc:
            raise ValueError(f"{where}: embedded residual learner: "
                             f"{str(exc).replace(repr(p), 'it')}") from None

