"""Load any serial robot from a URDF file, through Pinocchio, as a :class:`Robot`."""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .model import Robot

__all__ = ["from_urdf"]


#: URDF files shipped with the package (``example_urdf(name)``).
EXAMPLE_URDFS = ("planar2",)


def example_urdf(name: str = "planar2") -> str:
    """Path of a URDF shipped inside the package (installed with it, so the README's
    snippet runs from any folder): ``"planar2"``, a 2-link planar arm in the x-y plane (links
    of 0.5 m, 3 kg and 1.5 kg, revolute joints about z, viscous damping and friction)."""
    if name not in EXAMPLE_URDFS:
        raise ValueError(f"no example URDF {name!r}; available: {', '.join(EXAMPLE_URDFS)}")
    from importlib.resources import files

    return str(files("rlwpr.robots") / "data" / f"{name}.urdf")


def from_urdf(
    path: str | os.PathLike[str],
    ee_frame: str | None = None,
    viscous: ArrayLike | None = None,
    coulomb_pos: ArrayLike | None = None,
    coulomb_neg: ArrayLike | None = None,
    armature: ArrayLike | None = None,
    gravity: ArrayLike | None = None,
    poses: Mapping[str, ArrayLike] | None = None,
    name: str | None = None,
) -> Robot:
    """A :class:`Robot` from a URDF file (fixed base; revolute/prismatic joints only).

    Args:
        path: URDF file.
        ee_frame: name of the end-effector frame (a link or fixed-joint name);
            default: the last frame of the model (the tip of a serial chain).
        viscous: (n,) link-side viscous coefficients [N m s/rad]; default the
            URDF ``<dynamics damping>`` values (zero when absent).
        coulomb_pos, coulomb_neg: (n,) Coulomb torques for q̇ > 0 and q̇ < 0
            [N m]; default ``±`` the URDF ``<dynamics friction>`` values (zero when absent).
        armature: (n,) link-side rotor inertia [kg m²]; default zero.
        gravity: (3,) gravitational acceleration [m/s²]; default (0, 0, −9.81).
        poses: extra named configurations; ``"qz"`` (zeros) is always defined.
        name: robot name; default the URDF robot name.

    Joint limits come from the URDF ``<limit lower upper>`` (Pinocchio's
    ``lower/upperPositionLimit``). Continuous and floating joints are rejected:
    they have more configuration coordinates than velocities. A robot whose
    mass matrix is not positive definite (e.g. links without ``<inertial>``:
    Pinocchio gives them zero mass, and forward dynamics would divide by zero)
    is rejected with a ValueError naming the massless links.
    """
    p = os.fspath(path)
    if not os.path.isfile(p):
        raise ValueError(f"URDF file not found: {p}")
    try:
        model = pin.buildModelFromUrdf(p)
    except (RuntimeError, ValueError) as exc:
        raise ValueError(f"could not parse URDF {p}: {exc}") from exc
    if model.nq != model.nv:
        raise ValueError(
            f"{p}: only revolute/prismatic joints are supported (continuous or floating "
            f"joints found: nq={model.nq}, nv={model.nv})"
        )
    n = model.nv
    if n == 0:
        raise ValueError(f"{p}: the model has no actuated joint")
    if armature is not None:
        model.armature = np.asarray(armature, dtype=np.float64).reshape(n)
    if gravity is not None:
        g = np.asarray(gravity, dtype=np.float64)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity must be a finite (3,) vector, got {g!r}")
        model.gravity = pin.Motion(g, np.zeros(3))
    if ee_frame is None:
        fid = model.nframes - 1
    else:
        if not model.existFrame(ee_frame):
            raise ValueError(
                f"{p}: no frame {ee_frame!r}; frames: {[f.name for f in model.frames]}"
            )
        fid = model.getFrameId(ee_frame)
    _check_inertia(model, p)  # after the armature: it adds to the mass matrix
    fr = np.asarray(model.friction, dtype=np.float64)
    all_poses = {"qz": np.zeros(n)}
    if poses:
        all_poses.update({k: np.asarray(v, dtype=np.float64) for k, v in poses.items()})
    return Robot(
        name=name or model.name,
        pin_model=model,
        ee_frame=int(fid),
        viscous=np.asarray(model.damping, dtype=np.float64) if viscous is None else viscous,
        coulomb_pos=fr if coulomb_pos is None else coulomb_pos,
        coulomb_neg=-fr if coulomb_neg is None else coulomb_neg,
        qlim=np.array([model.lowerPositionLimit, model.upperPositionLimit], dtype=np.float64),
        poses=all_poses,
    )


def _check_inertia(model: pin.Model, p: str) -> None:
    """Refuse a model whose joint-space mass matrix is singular: checked at q = 0 and at
    three seeded configurations within the joint limits (±π where a limit is infinite)."""
    data = model.createData()
    lo = np.where(np.isfinite(model.lowerPositionLimit), model.lowerPositionLimit, -np.pi)
    hi = np.where(np.isfinite(model.upperPositionLimit), model.upperPositionLimit, np.pi)
    rng = np.random.default_rng(0)
    qs = [np.zeros(model.nq)] + [rng.uniform(lo, hi) for _ in range(3)]
    worst = np.inf
    for q in qs:
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        ev = np.linalg.eigvalsh(M)
        worst = min(worst, ev[0] / max(1.0, abs(ev[-1])))
    if not np.isfinite(worst) or worst <= 1e-12:
        massless = [model.names[i] for i in range(1, model.njoints)
                    if model.inertias[i].mass <= 0.0]
        raise ValueError(
            f"{p}: the mass matrix is singular (smallest relative eigenvalue {worst:.2g}): "
            f"bodies moved by joint(s) {massless or '?'} have no mass; every moving link "
            "needs an <inertial> with mass > 0 (and an inertia) so that the dynamics exist")
