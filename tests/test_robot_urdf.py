"""``rlwpr.robots.from_urdf`` on a 2-link planar arm, against its closed-form dynamics."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from rlwpr.robots import from_urdf

L1, L2 = 0.5, 0.4  # link lengths [m]
LC1, LC2 = 0.2, 0.15  # COM distances from the joints [m]
M1, M2 = 3.0, 1.5  # masses [kg]
I1, I2 = 0.08, 0.03  # inertia about the COM, axis z [kg m²]
G = 9.81

URDF = f"""<?xml version="1.0"?>
<robot name="planar2">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="{LC1} 0 0" rpy="0 0 0"/>
      <mass value="{M1}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="{I1}"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="{LC2} 0 0" rpy="0 0 0"/>
      <mass value="{M2}"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="{I2}"/>
    </inertial>
  </link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.5" effort="100" velocity="10"/>
    <dynamics damping="0.5" friction="0.2"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="{L1} 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="50" velocity="10"/>
    <dynamics damping="0.25" friction="0.1"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/><child link="tool"/>
    <origin xyz="{L2} 0 0" rpy="0 0 0"/>
  </joint>
</robot>
"""


def closed_form(q, qd, qdd):
    """Textbook 2-link planar arm, gravity along −y: τ = M q̈ + C q̇ + g."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    m11 = I1 + I2 + M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2)
    m12 = I2 + M2 * (LC2**2 + L1 * LC2 * c2)
    m22 = I2 + M2 * LC2**2
    h = M2 * L1 * LC2 * s2
    c = np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])
    g1 = (M1 * LC1 + M2 * L1) * G * np.cos(q[0]) + M2 * LC2 * G * np.cos(q[0] + q[1])
    g2 = M2 * LC2 * G * np.cos(q[0] + q[1])
    M = np.array([[m11, m12], [m12, m22]])
    return M @ qdd + c + np.array([g1, g2]), M


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "planar2.urdf"
    path.write_text(URDF)
    return from_urdf(path, ee_frame="tool", gravity=(0.0, -G, 0.0))


def test_inverse_dynamics_matches_closed_form(arm):
    rng = np.random.default_rng(7)
    q = rng.uniform(-2, 2, (200, 2))
    qd = rng.uniform(-3, 3, (200, 2))
    qdd = rng.uniform(-10, 10, (200, 2))
    tau = arm.inverse_dynamics(q, qd, qdd, viscous=False, coulomb=False)
    for i in range(200):
        ref, M = closed_form(q[i], qd[i], qdd[i])
        np.testing.assert_allclose(tau[i], ref, atol=1e-10)
        np.testing.assert_allclose(arm.mass_matrix(q[i]), M, atol=1e-12)
    np.testing.assert_allclose(
        arm.forward_dynamics(q, qd, tau, viscous=False), qdd, atol=1e-9
    )


def test_urdf_limits_friction_and_kinematics(arm):
    assert arm.n == 2
    np.testing.assert_allclose(arm.qlim, [[-2.0, -2.8], [2.5, 2.8]])
    # URDF <dynamics damping friction> become the default viscous / Coulomb terms
    np.testing.assert_allclose(arm.viscous, [0.5, 0.25])
    np.testing.assert_allclose(arm.friction([1.0, -2.0]), [0.5 + 0.2, -0.5 - 0.1])
    np.testing.assert_allclose(arm.friction([0.0, 0.0]), [0.0, 0.0])
    q = np.array([0.3, -0.7])
    x = L1 * np.cos(q[0]) + L2 * np.cos(q.sum())
    y = L1 * np.sin(q[0]) + L2 * np.sin(q.sum())
    np.testing.assert_allclose(arm.position(q), [x, y, 0.0], atol=1e-12)
    np.testing.assert_allclose(arm.gravity(q), closed_form(q, np.zeros(2), np.zeros(2))[0])


def test_urdf_overrides_and_errors(tmp_path):
    path = tmp_path / "planar2.urdf"
    path.write_text(URDF)
    r = from_urdf(path, viscous=[0.0, 0.0], coulomb_pos=[0, 0], coulomb_neg=[0, 0],
                  armature=[0.1, 0.2])
    np.testing.assert_array_equal(r.friction([1.0, 1.0]), [0.0, 0.0])
    np.testing.assert_allclose(r.armature, [0.1, 0.2])
    # default gravity is −z, perpendicular to this arm's plane: no gravity torque
    np.testing.assert_allclose(r.gravity([0.3, 0.2]), [0.0, 0.0], atol=1e-12)
    with pytest.raises(ValueError, match="not found"):
        from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(ValueError, match="no frame"):
        from_urdf(path, ee_frame="nope")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'></robot")
    with pytest.raises(ValueError, match="could not parse"):
        from_urdf(bad)


def test_urdf_without_inertial_is_refused(tmp_path):
    """A link without <inertial> gets zero mass in Pinocchio: a singular mass matrix, refused
    with a message naming the joint, instead of a simulation failing at t = 0.001 s."""
    start = URDF.index('  <link name="link2">')
    end = URDF.index("</link>", start) + len("</link>")
    path = tmp_path / "no_inertial.urdf"
    path.write_text(URDF[:start] + '  <link name="link2"/>' + URDF[end:])
    with pytest.raises(ValueError, match=r"mass matrix is singular.*elbow.*<inertial>"):
        from_urdf(path)
