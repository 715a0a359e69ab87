"""Load any serial robot from a URDF file, through Pinocchio, as a :class:`Robot`.

:func:`from_urdf` reads a file, :func:`from_urdf_string` the same XML held in
memory (a model file stores the URDF's content, not its path). ``joints=`` keeps
the named joints and locks every other one at a configuration (``lock=``): the
locked joints become fixed, and the bodies they carry are merged into their parent
(Pinocchio's ``buildReducedModel``). :func:`to_urdf` writes a :class:`Robot`'s
kinematics and inertias back as URDF text.
"""

from __future__ import annotations

import math
import os
import re
import sys
import tempfile
import threading
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .model import Robot

__all__ = ["from_urdf", "from_urdf_string", "to_urdf"]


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
    joints: Sequence[str] | None = None,
    lock: Mapping[str, float] | Sequence[str] | None = None,
) -> Robot:
    """A :class:`Robot` from a URDF file (fixed base; revolute/prismatic joints only).

    Args:
        path: URDF file.
        joints: names of the joints to model, in the URDF's order (e.g. the 7
            arm joints of an arm with 2 finger joints); every other joint is
            locked. Default: every joint not in ``lock``. A name the URDF does
            not have, a repeated name, or names out of the URDF's order are
            refused with the URDF's joint names listed.
        lock: joints to lock: names (locked at 0, clipped into their limits) or
            a mapping name → position [rad or m]. A locked joint not named here
            (because ``joints`` left it out) is locked at 0 (clipped).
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
        with open(p, encoding="utf-8") as fh:
            xml = fh.read(_MAX_URDF_CHARS + 1)
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"could not read URDF {p}: {exc}") from exc
    return from_urdf_string(xml, ee_frame=ee_frame, viscous=viscous, coulomb_pos=coulomb_pos,
                            coulomb_neg=coulomb_neg, armature=armature, gravity=gravity,
                            poses=poses, name=name, joints=joints, lock=lock, where=p)


#: Largest URDF text read (a URDF of a few hundred links is well under 1 MB).
_MAX_URDF_CHARS = 16 << 20


def from_urdf_string(
    xml: str,
    ee_frame: str | None = None,
    viscous: ArrayLike | None = None,
    coulomb_pos: ArrayLike | None = None,
    coulomb_neg: ArrayLike | None = None,
    armature: ArrayLike | None = None,
    gravity: ArrayLike | None = None,
    poses: Mapping[str, ArrayLike] | None = None,
    name: str | None = None,
    joints: Sequence[str] | None = None,
    lock: Mapping[str, float] | Sequence[str] | None = None,
    where: str = "URDF text",
) -> Robot:
    """:func:`from_urdf` on URDF XML held in a string (``where`` names it in errors)."""
    p = where
    if not isinstance(xml, str):
        raise ValueError(f"{p}: URDF content must be a string, got {type(xml).__name__}")
    if len(xml) > _MAX_URDF_CHARS:
        raise ValueError(f"{p}: URDF text longer than {_MAX_URDF_CHARS} characters")
    _check_inertial_numbers(xml, p)
    failed: Exception | None = None
    with _native_stderr() as said:
        try:
            model = pin.buildModelFromXML(xml)
        except (RuntimeError, ValueError) as exc:
            failed = exc
    if failed is not None:
        why = _parser_error(said[0]) if said else None
        raise ValueError(f"could not parse URDF {p}: {why or failed}") from failed
    if said and said[0].strip():  # a parser's warning on a model it built: as before
        sys.stderr.write(said[0])
    if joints is not None or lock is not None:
        model = _reduce(model, joints, lock, p)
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


_STDERR_LOCK = threading.Lock()


@contextmanager
def _native_stderr() -> Iterator[list[str]]:
    """Capture what native code writes to file descriptor 2 meanwhile (the URDF parser,
    urdfdom, prints its errors there, several lines each): yields a list that receives
    the text (at most 64 kB) on exit. The CLI's errors are then one line, the parser's
    reason in it. Without a usable descriptor 2 nothing is captured."""
    got: list[str] = []
    with _STDERR_LOCK, tempfile.TemporaryFile() as tmp:
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError, AttributeError):
            yield got
            return
        try:
            os.dup2(tmp.fileno(), 2)
            yield got
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            got.append(tmp.read(1 << 16).decode("utf-8", "replace"))


_PARSER_ERROR = re.compile(r"^\s*Error:\s*(.+?)\s*$", re.M)


_XML_ERROR = re.compile(r"Error=(XML_\w+) ErrorID=\S+ \(\S+\) Line number=(\d+)(?::\s*(.*))?")


def _parser_error(text: str) -> str | None:
    """The first error line urdfdom printed ("Error:   <reason>"), or None; its XML
    parser's codes as "not well-formed XML (CODE at line N: ...)"."""
    m = _PARSER_ERROR.search(text)
    if m is None:
        return None
    x = _XML_ERROR.match(m.group(1))
    if x is None:
        return m.group(1)
    return (f"not well-formed XML ({x.group(1)} at line {x.group(2)}"
            + (f": {x.group(3)})" if x.group(3) else ")"))


_INERTIAL_TAG = re.compile(r"<\s*(mass|inertia)\b([^<>]*)>")
_ATTRIBUTE = re.compile(r"([A-Za-z_:][-\w.:]*)\s*=\s*(?:\"([^\"]*)\"|'([^']*)')")


def _check_inertial_numbers(xml: str, p: str) -> None:
    """Refuse a ``<mass>`` or ``<inertia>`` attribute that is not a finite number: the URDF
    parser only prints a warning for an unreadable inertia and models the link with a zero
    one (a point mass), which would silently be a different robot. A linear scan of the
    tags, before any parsing."""
    for tag in _INERTIAL_TAG.finditer(xml):
        for m in _ATTRIBUTE.finditer(tag.group(2)):
            key, val = m.group(1), m.group(2) if m.group(2) is not None else m.group(3)
            if key not in ("value", "ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                continue
            try:
                x = float(val)
            except ValueError:
                x = math.nan
            if not math.isfinite(x):
                line = xml.count("\n", 0, tag.start()) + 1
                raise ValueError(f"{p}: line {line}: <{tag.group(1)} {key}={val[:40]!r}> is "
                                 "not a finite number")


def _check_inertia(model: pin.Model, p: str) -> None:
    """Refuse a model whose joint-space mass matrix is singular: checked at q = 0 and at
    three seeded configurations within the joint limits (±π where a limit is infinite);
    before that, each body's inertial parameters one by one: finite, mass ≥ 0 and the
    rotational inertia (about the centre of mass) positive semi-definite. A zero mass with
    a non-zero inertia stays allowed: the PUMA 560's link 1 is modelled so (it only turns
    about its axis), and the mass-matrix check catches the massless body that matters."""
    for i in range(1, model.njoints):
        Y = model.inertias[i]
        m, c, inertia = float(Y.mass), np.asarray(Y.lever), np.asarray(Y.inertia)
        bad = None
        if not (math.isfinite(m) and np.isfinite(c).all() and np.isfinite(inertia).all()):
            bad = "non-finite inertial values"
        elif m < 0.0:
            bad = f"a negative mass ({m:g} kg)"
        else:
            ev = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
            if ev[0] < -1e-12 * max(1.0, abs(ev[-1])):
                bad = f"an inertia that is not positive semi-definite (eigenvalue {ev[0]:.3g})"
        if bad is not None:
            raise ValueError(f"{p}: the body moved by joint {model.names[i]!r} has {bad}; "
                             "every moving link needs an <inertial> with a finite mass > 0 "
                             "and a physical inertia")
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


def _reduce(model: pin.Model, joints: Sequence[str] | None,
            lock: Mapping[str, float] | Sequence[str] | None, p: str) -> pin.Model:
    """The model of ``joints`` with every other joint fixed at its ``lock`` position."""
    names = [model.names[i] for i in range(1, model.njoints)]
    listed = f"the URDF's joints, in order: {', '.join(names)}"
    if isinstance(lock, str) or (joints is not None and isinstance(joints, str)):
        raise ValueError(f"{p}: joints and lock take a list of names, not one string")
    lock_at: dict[str, float] = {}
    if lock is not None:
        items = lock.items() if isinstance(lock, Mapping) else ((k, None) for k in lock)
        for k, v in items:
            if k not in names:
                raise ValueError(f"{p}: cannot lock joint {k!r}: no such joint; {listed}")
            if v is not None:
                try:
                    v = float(v)
                except (TypeError, ValueError):
                    raise ValueError(f"{p}: lock position of {k!r} must be a number "
                                     f"[rad or m], got {v!r}") from None
                if not math.isfinite(v):
                    raise ValueError(f"{p}: lock position of {k!r} must be finite, got {v}")
            lock_at[k] = v  # type: ignore[assignment]
    if joints is None:
        keep = [n for n in names if n not in lock_at]
    else:
        keep = [str(j) for j in joints]
        unknown = [j for j in keep if j not in names]
        if unknown:
            raise ValueError(f"{p}: no joint(s) {unknown}; {listed}")
        if len(set(keep)) != len(keep):
            raise ValueError(f"{p}: a joint is named twice in {keep}; {listed}")
        order = [names.index(j) for j in keep]
        if order != sorted(order):
            raise ValueError(f"{p}: joints {keep} are not in the URDF's order; {listed}")
        both = [j for j in keep if j in lock_at]
        if both:
            raise ValueError(f"{p}: joint(s) {both} both kept and locked")
    if not keep:
        raise ValueError(f"{p}: every joint would be locked; {listed}")
    q_ref = np.zeros(model.nq)
    ids = []
    for i, n in enumerate(names, start=1):
        if n in keep:
            continue
        if model.joints[i].nq != 1:
            raise ValueError(f"{p}: joint {n!r} has {model.joints[i].nq} coordinates; only "
                             "1-coordinate joints can be locked")
        k = model.joints[i].idx_q
        lo, hi = model.lowerPositionLimit[k], model.upperPositionLimit[k]
        v = lock_at.get(n)
        if v is None:
            v = float(np.clip(0.0, lo, hi)) if lo <= hi else 0.0
        elif lo <= hi and not lo <= v <= hi:
            raise ValueError(f"{p}: lock position {v:g} of {n!r} is outside its limits "
                             f"[{lo:g}, {hi:g}]")
        q_ref[k] = v
        ids.append(i)
    if not ids:
        return model
    return pin.buildReducedModel(model, ids, q_ref)


def _fmt(v: float) -> str:
    return repr(float(v))


def _xyz(v: ArrayLike) -> str:
    return " ".join(_fmt(a) for a in np.asarray(v, dtype=np.float64).ravel())


def to_urdf(robot: Robot) -> str:
    """URDF text of ``robot``'s kinematic tree, joint limits and link inertias.

    Armature, friction and gravity are not URDF fields and are left out (the
    URDF ``<dynamics damping friction>`` tags carry the viscous coefficient and
    the mean Coulomb magnitude). Every joint becomes a revolute or prismatic
    joint about its own axis; the end-effector frame becomes a fixed child link
    ``ee`` of its joint's link, so that :func:`from_urdf_string` of the text
    gives the same dynamics (``rnea``) and the same end-effector frame.
    """
    m = robot.pin_model
    out = ['<?xml version="1.0"?>', f"<robot name={quoteattr(robot.name)}>",
           '  <link name="world"/>']
    link = ["world"] + [f"link_{i}" for i in range(1, m.njoints)]
    fr = 0.5 * (np.abs(robot.coulomb_pos) + np.abs(robot.coulomb_neg))
    for i in range(1, m.njoints):
        jm = m.joints[i]
        jd = jm.createData()
        jm.calc(jd, np.zeros(m.nq))
        S = np.array(jd.S).ravel()
        if np.linalg.norm(S[3:]) > 0.5:
            kind, axis = "revolute", S[3:]
        else:
            kind, axis = "prismatic", S[:3]
        I = m.inertias[i]
        Ic = np.array(I.inertia)
        pl = m.jointPlacements[i]
        rpy = pin.rpy.matrixToRpy(pl.rotation)
        k = jm.idx_v
        out += [
            f'  <link name="{link[i]}">',
            "    <inertial>",
            f'      <origin xyz="{_xyz(I.lever)}" rpy="0 0 0"/>',
            f'      <mass value="{_fmt(I.mass)}"/>',
            f'      <inertia ixx="{_fmt(Ic[0, 0])}" ixy="{_fmt(Ic[0, 1])}" '
            f'ixz="{_fmt(Ic[0, 2])}" iyy="{_fmt(Ic[1, 1])}" iyz="{_fmt(Ic[1, 2])}" '
            f'izz="{_fmt(Ic[2, 2])}"/>',
            "    </inertial>",
            "  </link>",
            f"  <joint name={quoteattr(m.names[i])} type=\"{kind}\">",
            f'    <parent link="{link[m.parents[i]]}"/><child link="{link[i]}"/>',
            f'    <origin xyz="{_xyz(pl.translation)}" rpy="{_xyz(rpy)}"/>',
            f'    <axis xyz="{_xyz(axis)}"/>',
            f'    <limit lower="{_fmt(robot.qlim[0, k])}" upper="{_fmt(robot.qlim[1, k])}" '
            'effort="1e6" velocity="1e6"/>',
            f'    <dynamics damping="{_fmt(robot.viscous[k])}" friction="{_fmt(fr[k])}"/>',
            "  </joint>",
        ]
    f = m.frames[robot.ee_frame]
    pl = f.placement
    out += ['  <link name="ee"/>',
            '  <joint name="ee_joint" type="fixed">',
            f'    <parent link="{link[f.parentJoint]}"/><child link="ee"/>',
            f'    <origin xyz="{_xyz(pl.translation)}" '
            f'rpy="{_xyz(pin.rpy.matrixToRpy(pl.rotation))}"/>',
            "  </joint>",
            "</robot>", ""]
    return "\n".join(out)
