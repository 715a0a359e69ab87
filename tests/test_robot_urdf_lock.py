"""``from_urdf(joints=..., lock=...)``: a model of some joints, the others locked; and
``to_urdf`` round trips. The reference is the full model with the locked joints held
at their positions (zero velocity and acceleration): its torques on the kept joints must
be those of the reduced model."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from rlwpr.robots import from_urdf, from_urdf_string, puma560, to_urdf

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
KUKA_URDF = "/work/shared/realdata/kuka_lwr/kuka_lwr.urdf"

FINGERS = """
  <link name="finger_l"><inertial><origin xyz="0 0.01 0.02"/><mass value="0.3"/>
    <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="finger_r"><inertial><origin xyz="0 -0.01 0.02"/><mass value="0.2"/>
    <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <joint name="finger_l_joint" type="prismatic">
    <parent link="tool"/><child link="finger_l"/><origin xyz="0.05 0 0"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="10" velocity="1"/></joint>
  <joint name="finger_r_joint" type="prismatic">
    <parent link="tool"/><child link="finger_r"/><origin xyz="0.05 0 0"/>
    <axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="10" velocity="1"/></joint>
</robot>"""


def _gripper_urdf(tmp_path: Path) -> Path:
    xml = (EXAMPLES / "planar2.urdf").read_text().replace("</robot>", FINGERS)
    p = tmp_path / "planar2_gripper.urdf"
    p.write_text(xml)
    return p


def _states(n: int, rows: int = 5, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(3, rows, n))


def test_fingers_locked_match_the_full_model(tmp_path: Path) -> None:
    path = _gripper_urdf(tmp_path)
    full = from_urdf(path, gravity=(0.0, -9.81, 0.0))
    assert full.n == 4
    arm = from_urdf(path, joints=["shoulder", "elbow"],
                    lock={"finger_l_joint": 0.03, "finger_r_joint": 0.01},
                    gravity=(0.0, -9.81, 0.0))
    assert arm.n == 2
    q, qd, qdd = _states(2)
    pad = np.array([0.03, 0.01])
    zero = np.zeros((q.shape[0], 2))
    ref = full.inverse_dynamics(np.hstack([q, np.broadcast_to(pad, zero.shape)]),
                                np.hstack([qd, zero]), np.hstack([qdd, zero]),
                                viscous=False)[:, :2]
    got = arm.inverse_dynamics(q, qd, qdd, viscous=False)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)
    # the fingers' masses matter: without them the torques differ
    bare = from_urdf(EXAMPLES / "planar2.urdf", gravity=(0.0, -9.81, 0.0))
    assert np.abs(bare.inverse_dynamics(q, qd, qdd, viscous=False) - got).max() > 0.1
    # joint friction of the kept joints comes from the URDF
    np.testing.assert_allclose(arm.viscous, [0.5, 0.25])
    # lock by name only: at 0 (inside the limits [0, 0.04])
    arm0 = from_urdf(path, lock=["finger_l_joint", "finger_r_joint"], gravity=(0.0, -9.81, 0.0))
    assert arm0.n == 2
    ref0 = full.inverse_dynamics(np.hstack([q, zero]), np.hstack([qd, zero]),
                                 np.hstack([qdd, zero]), viscous=False)[:, :2]
    np.testing.assert_allclose(arm0.inverse_dynamics(q, qd, qdd, viscous=False), ref0,
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("joints, match", [
    (["shoulder", "wrist"], r"no joint\(s\) \['wrist'\].*shoulder, elbow, finger_l_joint"),
    (["elbow", "shoulder"], "not in the URDF's order.*shoulder, elbow, finger_l_joint"),
    (["shoulder", "shoulder"], "named twice"),
])
def test_mismatched_joint_names_are_refused_with_the_names(tmp_path: Path, joints: list[str],
                                                           match: str) -> None:
    with pytest.raises(ValueError, match=match):
        from_urdf(_gripper_urdf(tmp_path), joints=joints)


def test_bad_lock_arguments(tmp_path: Path) -> None:
    path = _gripper_urdf(tmp_path)
    with pytest.raises(ValueError, match="cannot lock joint 'thumb'"):
        from_urdf(path, lock={"thumb": 0.0})
    with pytest.raises(ValueError, match="must be finite"):
        from_urdf(path, lock={"finger_l_joint": float("nan")})
    with pytest.raises(ValueError, match="both kept and locked"):
        from_urdf(path, joints=["shoulder", "elbow"], lock=["elbow"])
    with pytest.raises(ValueError, match="every joint would be locked"):
        from_urdf(path, joints=[])
    with pytest.raises(ValueError, match="not one string"):
        from_urdf(path, joints="shoulder")


@pytest.mark.skipif(not os.path.isfile(KUKA_URDF), reason="KUKA LWR URDF not present")
def test_kuka_lock_one_joint() -> None:
    full = from_urdf(KUKA_URDF)
    names = [full.pin_model.names[i] for i in range(1, full.pin_model.njoints)]
    same = from_urdf(KUKA_URDF, joints=names)
    q, qd, qdd = _states(7)
    np.testing.assert_allclose(same.inverse_dynamics(q, qd, qdd),
                               full.inverse_dynamics(q, qd, qdd), rtol=1e-12, atol=1e-12)
    six = from_urdf(KUKA_URDF, joints=names[:2] + names[3:], lock={names[2]: 0.3})
    q6, qd6, qdd6 = _states(6)
    ref = full.inverse_dynamics(np.insert(q6, 2, 0.3, axis=1), np.insert(qd6, 2, 0.0, axis=1),
                                np.insert(qdd6, 2, 0.0, axis=1))
    np.testing.assert_allclose(six.inverse_dynamics(q6, qd6, qdd6), np.delete(ref, 2, axis=1),
                               rtol=1e-10, atol=1e-10)


def test_to_urdf_round_trip_puma() -> None:
    r = puma560()
    back = from_urdf_string(to_urdf(r), armature=r.armature, viscous=r.viscous,
                            coulomb_pos=r.coulomb_pos, coulomb_neg=r.coulomb_neg)
    q, qd, qdd = _states(6)
    np.testing.assert_allclose(back.inverse_dynamics(q, qd, qdd, coulomb=True),
                               r.inverse_dynamics(q, qd, qdd, coulomb=True),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(back.fkine(q), r.fkine(q), atol=1e-12)
    np.testing.assert_allclose(back.qlim, r.qlim)


def test_from_urdf_string_refuses_garbage() -> None:
    with pytest.raises(ValueError, match="could not parse URDF"):
        from_urdf_string("<robot name='x'><link name='a'/><joint", where="inline")
