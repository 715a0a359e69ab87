"""Simulation: minimum-jerk profiles, the integrator, closed-loop tracking, safety."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from rlwpr.robots import puma560
from rlwpr.sim import (
    MinimumJerk,
    PDFeedforward,
    Plant,
    SimulationError,
    Trajectory,
    bandwidth_gains,
    minimum_jerk,
    reaching_movements,
    shrunk_limits,
    simulate,
)


@pytest.fixture(scope="module")
def robot():
    return puma560()


def zero_torque(t, state, desired):
    return np.zeros(6)


def rest(q, duration):
    return Trajectory([MinimumJerk(q, q, 0.0, duration)])


# ------------------------------------------------------------ minimum jerk


def test_minimum_jerk_boundary_conditions():
    q0, q1, T = np.array([0.1, -0.5, 2.0]), np.array([1.1, 0.5, -1.0]), 1.7
    pos, vel, acc = minimum_jerk(q0, q1, T, np.array([0.0, T, 0.5 * T, -1.0, T + 1.0]))
    np.testing.assert_allclose(pos[0], q0, atol=1e-15)
    np.testing.assert_allclose(pos[1], q1, atol=1e-15)
    np.testing.assert_allclose(vel[[0, 1]], 0.0, atol=1e-15)
    np.testing.assert_allclose(acc[[0, 1]], 0.0, atol=1e-15)
    # mid-course: half-way, peak speed 1.875 Δ/T, zero acceleration
    np.testing.assert_allclose(pos[2], 0.5 * (q0 + q1), atol=1e-15)
    np.testing.assert_allclose(vel[2], 1.875 * (q1 - q0) / T, rtol=1e-12)
    np.testing.assert_allclose(acc[2], 0.0, atol=1e-12)
    # at rest outside [0, T]
    np.testing.assert_allclose(pos[3], q0)
    np.testing.assert_allclose(pos[4], q1)
    np.testing.assert_allclose(vel[[3, 4]], 0.0)
    # a scalar time gives (n,)
    assert minimum_jerk(q0, q1, T, 0.3)[0].shape == (3,)
    with pytest.raises(ValueError, match="duration"):
        minimum_jerk(q0, q1, 0.0, 0.1)


def test_minimum_jerk_derivatives_match_finite_differences():
    q0, q1, T = np.array([0.0, 1.0]), np.array([2.0, -1.0]), 1.3
    t = np.linspace(0.01, T - 0.01, 57)
    h = 1e-5
    pos, vel, acc = minimum_jerk(q0, q1, T, t)
    pp, vp, _ = minimum_jerk(q0, q1, T, t + h)
    pm, vm, _ = minimum_jerk(q0, q1, T, t - h)
    np.testing.assert_allclose((pp - pm) / (2 * h), vel, atol=1e-8)
    np.testing.assert_allclose((vp - vm) / (2 * h), acc, atol=1e-7)
    np.testing.assert_allclose((pp - 2 * pos + pm) / h**2, acc, atol=2e-4)


def test_trajectory_matches_its_movements_and_is_continuous(robot):
    rng = np.random.default_rng(4)
    movs = list(reaching_movements(rng, robot.qn, robot.qlim, n_movements=6))
    traj = Trajectory(movs)
    t = np.linspace(traj.t0, traj.t_end, 2001)
    q, qd, qdd = traj(t)
    for m in movs:
        sel = (t >= m.t0) & (t < m.t1)
        for a, b in zip((q, qd, qdd), m(t[sel]), strict=True):
            np.testing.assert_allclose(a[sel], b, atol=1e-12)
    # continuous position (steps bounded by the peak speed times dt)
    assert np.abs(np.diff(q, axis=0)).max() < 1.875 * 2 * np.pi * (t[1] - t[0]) * 5
    with pytest.raises(ValueError, match="contiguous"):
        Trajectory([movs[0], movs[2]])


def test_reaching_movements_seeded_and_inside_shrunk_limits(robot):
    lim = shrunk_limits(robot.qlim, 0.1)
    np.testing.assert_allclose(lim[1] - lim[0], 0.9 * (robot.qlim[1] - robot.qlim[0]))
    a = list(reaching_movements(np.random.default_rng(9), robot.qn, robot.qlim, n_movements=200))
    b = list(reaching_movements(np.random.default_rng(9), robot.qn, robot.qlim, n_movements=200))
    targets = np.array([m.q1 for m in a])
    durations = np.array([m.duration for m in a])
    assert np.all(targets >= lim[0]) and np.all(targets <= lim[1])
    assert np.all((durations >= 1.0) & (durations <= 3.0))
    assert durations.min() < 1.2 and durations.max() > 2.8  # spread over the range
    np.testing.assert_array_equal(targets, np.array([m.q1 for m in b]))
    np.testing.assert_array_equal(a[0].q0, robot.qn)
    for x, y in itertools.pairwise(a):
        np.testing.assert_array_equal(x.q1, y.q0)
        assert x.t1 == y.t0


# ------------------------------------------------------------- integrator


def test_kinetic_energy_conserved_without_control_friction_gravity(robot):
    """RK4 at 1 kHz: |ΔE|/E < 1e-9 over 10 s (measured ~1e-14); semi-implicit Euler ~1e-4."""
    plant = Plant(robot, viscous=False, coulomb=False, gravity=False)
    qd0 = np.random.default_rng(0).uniform(-1.0, 1.0, 6)
    drift = {}
    for integrator in ("rk4", "euler"):
        # a free-swinging arm passes its joint limits: this tests the integrator only
        rec = simulate(plant, zero_torque, rest(robot.qn, 10.0), q0=robot.qn, qd0=qd0,
                       integrator=integrator, joint_limits="ignore")
        assert rec.t[-1] == pytest.approx(9.99)
        E = robot.kinetic_energy(rec.q, rec.qd)
        drift[integrator] = np.abs(E / E[0] - 1.0).max()
        # the robot really moved: energy is exchanged between joints
        assert np.abs(rec.q[-1] - rec.q[0]).max() > 0.5
    assert drift["rk4"] < 1e-9
    assert drift["euler"] < 1e-2
    assert drift["rk4"] < 1e-4 * drift["euler"]


def test_gravity_compensation_holds_pose(robot):
    ctl = PDFeedforward(robot, kp=0.0, kd=0.0, feedforward=False, gravity_compensation=True)
    rec = simulate(Plant(robot, coulomb=True), ctl, rest(robot.qn, 1.0))
    np.testing.assert_allclose(rec.q, np.broadcast_to(robot.qn, rec.q.shape), atol=1e-12)
    # without it the arm falls
    ctl0 = PDFeedforward(robot, kp=0.0, kd=0.0, feedforward=False, gravity_compensation=False)
    rec0 = simulate(Plant(robot), ctl0, rest(robot.qn, 0.2))
    assert np.abs(rec0.q[-1] - robot.qn).max() > 0.01


def test_coulomb_smoothing(robot):
    """The exact sign law chatters and drifts at rest; the default ramp holds still."""
    ctl = PDFeedforward(robot, kp=0.0, kd=0.0, feedforward=False, gravity_compensation=True)
    exact = simulate(Plant(robot, coulomb=True, coulomb_smoothing=0.0), ctl, rest(robot.qn, 1.0))
    assert np.abs(exact.q - robot.qn).max() > 1e-5
    plant = Plant(robot, coulomb=True)
    assert plant.coulomb_smoothing == 0.01
    qd = np.array([[0.02, -0.02, 0.5, -0.5, 1.0, -1.0], [0.005, -0.005, 0, 0, 0, 0]])
    f = plant.friction(qd)
    np.testing.assert_allclose(f[0], robot.friction(qd[0]), atol=1e-12)
    np.testing.assert_allclose(
        f[1, :2], [robot.viscous[0] * 0.005 + 0.5 * robot.coulomb_pos[0],
                   -robot.viscous[1] * 0.005 + 0.5 * robot.coulomb_neg[1]]
    )
    np.testing.assert_array_equal(f[1, 2:], 0.0)


# --------------------------------------------------------------- tracking


def test_feedforward_tracking_on_exact_model(robot):
    """RNE feed-forward + PD + ĝ on the exact plant: |q − q_d| < 1e-3 rad (measured ~1e-4)."""
    rng = np.random.default_rng(1)
    traj = Trajectory(list(reaching_movements(rng, robot.qn, robot.qlim, n_movements=4)))
    kp, kd = bandwidth_gains(robot, bandwidth_hz=3.0, damping_ratio=0.7)
    rec = simulate(Plant(robot), PDFeedforward(robot, kp, kd), traj)
    err = np.abs(rec.q - rec.q_d).max()
    assert err < 1e-3
    # the feed-forward is what makes it good: PD + ĝ alone is far worse
    rec_pd = simulate(Plant(robot), PDFeedforward(robot, kp, kd, feedforward=False), traj)
    assert np.abs(rec_pd.q - rec_pd.q_d).max() > 10 * err
    # recording at 100 Hz, torque recorded = torque applied
    np.testing.assert_allclose(np.diff(rec.t), 0.01, atol=1e-12)
    assert len(rec) == round(traj.t_end * 100)
    np.testing.assert_array_equal(rec.tau, rec.tau_cmd)
    np.testing.assert_allclose(
        rec.qdd, robot.forward_dynamics(rec.q, rec.qd, rec.tau), atol=1e-9
    )


def test_bandwidth_gains(robot):
    kp, kd = bandwidth_gains(robot, bandwidth_hz=2.0, damping_ratio=0.5)
    b = robot.nominal_inertia()
    np.testing.assert_allclose(np.sqrt(kp / b) / (2 * np.pi), 2.0)
    np.testing.assert_allclose(kd / (2 * np.sqrt(kp * b)), 0.5)


# ------------------------------------------------------------- the plant


def test_plant_saturation_and_wrench_hook(robot):
    plant = Plant(robot, torque_limit=10.0)
    np.testing.assert_array_equal(plant.saturate(np.array([20.0, -20, 5, 0, -5, 11])),
                                  [10, -10, 5, 0, -5, 10])
    rec = simulate(plant, lambda t, s, d: np.full(6, 50.0), rest(robot.qn, 0.05))
    assert np.all(rec.tau == 10.0) and np.all(rec.tau_cmd == 50.0)

    h = np.array([5.0, -3.0, 10.0, 0.2, 0.0, -0.1])
    q, qd, tau = robot.qn, np.full(6, 0.3), np.ones(6)
    for frame in ("local", "world"):
        p = Plant(robot, coulomb=True, external_wrench=lambda t, q, qd: h, wrench_frame=frame)
        np.testing.assert_allclose(
            p.acceleration(0.0, q, qd, tau),
            robot.forward_dynamics(q, qd, tau, coulomb=True, wrench=h, wrench_frame=frame),
            atol=1e-10,
        )
    heavy = Plant(robot.with_payload(5.0))
    assert not np.allclose(heavy.acceleration(0.0, q, qd, tau), Plant(robot).acceleration(
        0.0, q, qd, tau))


# ------------------------------------------------------------------ safety


def test_nan_torque_raises_simulation_error(robot):
    def bad(t, state, desired):
        return np.full(6, np.nan) if t >= 0.1 else np.zeros(6)

    with pytest.raises(SimulationError, match=r"non-finite torque at t=0\.100"):
        simulate(Plant(robot), bad, rest(robot.qn, 1.0))
    with pytest.raises(SimulationError, match="shape"):
        simulate(Plant(robot), lambda t, s, d: np.zeros(3), rest(robot.qn, 1.0))
    assert issubclass(SimulationError, RuntimeError)


def test_non_finite_state_raises_simulation_error(robot):
    plant = Plant(robot, external_wrench=lambda t, q, qd: np.array([np.inf, 0, 0, 0, 0, 0]))
    with pytest.raises(SimulationError, match="state became non-finite"):
        simulate(plant, zero_torque, rest(robot.qn, 1.0))


def test_simulate_argument_checks(robot):
    with pytest.raises(ValueError, match="integrator"):
        simulate(Plant(robot), zero_torque, rest(robot.qn, 1.0), integrator="rk2")
    with pytest.raises(ValueError, match="finite"):
        simulate(Plant(robot), zero_torque, rest(robot.qn, 1.0), qd0=np.full(6, np.nan))
