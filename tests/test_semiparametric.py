"""rlwpr.SemiparametricDynamics: rigid-body regressor + joint basis by regularised RLS with
forgetting, plus a residual learner.

References: Pinocchio's RNE (the regressor times the URDF's parameters), the batch
regularised least-squares solution computed by numpy (the recursion), the true PUMA 560
parameters (convergence of the identifiable combinations), rlwpr.load (files)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

import rlwpr  # noqa: E402
from rlwpr.robots import example_urdf, from_urdf, puma560  # noqa: E402
from rlwpr.semiparametric import SemiparametricDynamics  # noqa: E402
from rlwpr.sim import Plant  # noqa: E402
from rlwpr.sim.trajectory import Trajectory, reaching_movements  # noqa: E402

PLANAR = Path(example_urdf("planar2"))
_SHARED = Path(__file__).resolve().parents[2] / "shared" / "realdata" / "kuka_lwr"
KUKA_URDF = str(Path(os.environ.get("RLWPR_KUKA_LWR") or _SHARED) / "kuka_lwr.urdf")


def _e1_like(n_mov: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Desired reaching movements of the PUMA 560 and E1's target on them: the gravity-free
    torque with the plant's viscous + (ramp-smoothed, asymmetric) Coulomb friction."""
    r = puma560()
    rng = np.random.default_rng(seed)
    tr = Trajectory(list(reaching_movements(rng, r.qn, r.qlim, n_movements=n_mov)))
    q, qd, qdd = tr(np.arange(tr.t0, tr.t_end, 0.01))
    tau = r.feedforward(q, qd, qdd, viscous=False) + Plant(r, viscous=True,
                                                           coulomb=True).friction(qd)
    return np.hstack([q, qd, qdd]), tau


def _scaled_puma(seed: int) -> tuple[object, np.ndarray]:
    """The PUMA with every link's mass and inertia scaled by a factor in [0.8, 1.25] and no
    friction: the wrong nominal model."""
    f = np.random.default_rng(seed).uniform(0.8, 1.25, size=6)
    zero = np.zeros(6)
    return puma560().with_scaled_inertias(f).with_friction(zero, zero, zero), f


def _true_theta(model: SemiparametricDynamics) -> np.ndarray:
    """The true PUMA's θ in the layout of ``model`` (kinds viscous, coulomb, coulomb_even,
    armature)."""
    r = puma560()
    th = [r.pin_model.inertias[i].toDynamicParameters() for i in range(1, 7)]
    cp, cn = r.coulomb_pos, r.coulomb_neg
    per = {"viscous": r.viscous, "coulomb": 0.5 * (cp - cn), "coulomb_even": 0.5 * (cp + cn),
           "armature": r.armature}
    kinds = model._kind_names
    joint = [per[k][j] for j in range(6) for k in kinds]
    return np.concatenate([np.concatenate(th), joint])


def test_regressor_times_urdf_parameters_is_rne() -> None:
    r = puma560()
    m = SemiparametricDynamics(r, residual=None, friction=("viscous",))
    X = np.random.default_rng(0).normal(size=(5, 18))
    ref = r.inverse_dynamics(X[:, :6], X[:, 6:12], X[:, 12:], viscous=True)
    np.testing.assert_allclose(m.physics(X), ref, rtol=1e-10, atol=1e-10)
    m0 = SemiparametricDynamics(r, residual=None, friction=("viscous",), gravity=False)
    np.testing.assert_allclose(m0.physics(X), r.feedforward(X[:, :6], X[:, 6:12], X[:, 12:]),
                               rtol=1e-10, atol=1e-10)
    assert m.n_params == 60 + 6 * 2
    assert m.parameter_names[0] == "joint1.m" and m.parameter_names[-1] == "joint6.armature"


@pytest.mark.parametrize("lam", [1.0, 0.99])
def test_recursion_equals_the_batch_regularised_solution(lam: float) -> None:
    """θ after N updates = argmin Σ λ^(N-s)‖W½(τ_s − A_s θ)‖² + (θ−θ₀)ᵀΛ₀(θ−θ₀), by numpy."""
    robot = from_urdf(PLANAR)
    m = SemiparametricDynamics(robot, residual=None, forgetting=lam, torque_scale=[2.0, 0.5])
    rng = np.random.default_rng(1)
    X = rng.normal(size=(200, 6))
    Y = rng.normal(size=(200, 2))
    m.fit(X, Y)
    P = m.n_params
    R = np.diag(1.0 / m.prior_sd ** 2)
    b = R @ m.theta0
    w = np.array([1 / 4.0, 1 / 0.25])
    N = len(X)
    for s in range(N):
        A = m.regressor(X[s])
        R += lam ** (N - 1 - s) * A.T @ (w[:, None] * A)
        b += lam ** (N - 1 - s) * A.T @ (w * Y[s])
    np.testing.assert_allclose(m.theta, np.linalg.solve(R, b), rtol=1e-8, atol=1e-10)
    assert P == 20 + 2 * 5


def test_wrong_nominal_model_converges_on_e1_targets() -> None:
    """Scaled masses/inertias, no friction in the prior: the identifiable (base) parameter
    combinations converge to the true ones and the test nMSE falls below 1e-4."""
    nom, f = _scaled_puma(3)
    assert np.all((f >= 0.8) & (f <= 1.25)) and np.ptp(f) > 0.1
    Xtr, Ytr = _e1_like(25, 1)
    Xte, Yte = _e1_like(8, 2)
    m = SemiparametricDynamics(nom, residual=None, gravity=False, forgetting=1.0,
                               friction=("viscous", "coulomb", "coulomb_even"),
                               coulomb_shape="ramp")
    before = np.mean(np.mean((m.predict(Xte) - Yte) ** 2, 0) / Yte.var(0))
    m.fit(Xtr, Ytr)
    after = np.mean(np.mean((m.predict(Xte) - Yte) ** 2, 0) / Yte.var(0))
    assert before > 0.1 and after < 1e-4, (before, after)
    # base parameters: the row space of the stacked regressor over the training states
    A = np.vstack([m.regressor(x) for x in Xtr[::5]])
    _, s, Vt = np.linalg.svd(A, full_matrices=False)
    r = int(np.sum(s > 1e-8 * s[0]))
    B = Vt[:r]
    true = B @ _true_theta(m)
    est = B @ m.theta
    prior = B @ m.theta0
    # what is left of the prior's error in each base combination: the data (about 2,500
    # samples against the prior's ±50 %) remove 99 % of it where the singular value is
    # above 1 % of the largest, 99.9 % above 10 %
    left = np.abs(est - true) / np.abs(prior - true)
    rel = s[:r] / s[0]
    assert np.all(left[rel > 1e-2] < 1e-2), left[rel > 1e-2].max()
    assert np.all(left[rel > 1e-1] < 1e-3), left[rel > 1e-1].max()
    assert np.sum(rel > 1e-2) >= 50  # of the 56 combinations the regressor has here


def _repeated(n_updates: int, m: SemiparametricDynamics) -> float:
    """A poorly exciting movement (joint 1 only, a small sine), repeated; returns the
    largest weighted misfit of the prior, max ‖W½(τ − Aθ₀)‖²."""
    t = np.arange(200) * 0.01
    q = np.zeros((200, 6))
    q[:, 0] = 0.1 * np.sin(2 * np.pi * t / 2.0)
    qd = np.gradient(q, 0.01, axis=0)
    qdd = np.gradient(qd, 0.01, axis=0)
    X = np.hstack([q, qd, qdd])
    Y = 1.3 * puma560().feedforward(q, qd, qdd) + 0.01 * np.random.default_rng(0).normal(
        size=(200, 6))
    for k in range(n_updates):
        m.update(X[k % 200], Y[k % 200])
    return float(max(np.sum((Y[k] - m.regressor(X[k]) @ m.theta0) ** 2) for k in range(200)))


def _check_bounded(m: SemiparametricDynamics, misfit: float, lam: float) -> None:
    R = m._cur[0]
    lam0 = 1.0 / m.prior_sd ** 2
    # R >= Λ0: the covariance R⁻¹ never exceeds the prior's, in any direction
    ev = np.linalg.eigvalsh(R - np.diag(lam0))
    assert ev.min() > -1e-9 * np.abs(ev).max()
    # and R stays bounded above: Λ0 + max‖AᵀA‖/(1−λ)
    assert np.linalg.eigvalsh(R).max() < lam0.max() + 1e6 / (1 - lam)
    assert np.all(np.isfinite(m.theta))
    # J(θ̂) <= J(θ₀): the prior term cannot exceed the prior's misfit over the window,
    # however long the run (no drift in the directions the movement does not excite)
    d = m.theta - m.theta0
    assert d @ (lam0 * d) <= misfit / (1 - lam)
    # a fixed point: one more period of the movement changes nothing
    th = m.theta
    _repeated(200, m)
    np.testing.assert_allclose(m.theta, th, rtol=1e-6, atol=1e-9)


def test_no_wind_up_along_a_repeated_movement_short() -> None:
    m = SemiparametricDynamics(puma560(), residual=None, gravity=False, forgetting=0.999)
    misfit = _repeated(20_000, m)
    _check_bounded(m, misfit, 0.999)


@pytest.mark.slow
def test_no_wind_up_along_a_repeated_movement_1e6() -> None:
    m = SemiparametricDynamics(puma560(), residual=None, gravity=False, forgetting=0.999)
    misfit = _repeated(1_000_000, m)
    _check_bounded(m, misfit, 0.999)


def _state(m: SemiparametricDynamics) -> tuple:
    res = m.residual
    return (m._cur[0].copy(), m._cur[1].copy(), m.theta, m.n_data,
            None if res is None else res.n_data)


def test_bad_input_is_refused_and_changes_nothing() -> None:
    m = SemiparametricDynamics(PLANAR, residual="lwpr")
    rng = np.random.default_rng(0)
    m.fit(rng.normal(size=(20, 6)), rng.normal(size=(20, 2)))
    s0 = _state(m)
    x = np.zeros(6)
    for bad_x, bad_y, match in [
        (np.full(6, np.nan), np.zeros(2), "x contains NaN"),
        (np.zeros(5), np.zeros(2), r"x must have shape \(6,\)"),
        (x, np.array([0.0, np.inf]), "tau contains NaN"),
        (x, np.zeros(3), r"tau must have shape \(2,\)"),
        (np.array(["a"] * 6), np.zeros(2), "numeric"),
    ]:
        with pytest.raises(ValueError, match=match):
            m.update(bad_x, bad_y)
    with pytest.raises(ValueError, match="NaN or inf"):
        m.fit(np.vstack([np.zeros(6), np.full(6, np.nan)]), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="different numbers of rows"):
        m.fit(np.zeros((3, 6)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="N >= 1"):
        m.predict(np.zeros((0, 6)))
    # the residual refuses a target out of its range: the physics is not updated either
    with pytest.raises(ValueError):
        m.update(x, np.array([1e200, 0.0]))
    for a, b in zip(_state(m), s0, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("kw, match", [
    ({"friction": ("viscous", "stiction")}, "friction must be"),
    ({"forgetting": 0.0}, "forgetting"),
    ({"order": "random"}, "order must be"),
    ({"residual": "gp"}, "residual must be"),
    ({"prior_floor": {"masses": 1.0}}, "unknown kind"),
    ({"torque_scale": [1.0, -1.0]}, "torque_scale"),
    ({"coulomb_shape": "sigmoid"}, "coulomb_shape"),
    # residual_params are checked when the model is made, not at its first update
    ({"residual_params": {"w_gen": 2.0}}, r"residual_params for the lwpr residual: w_gen "
                                          r"must be <= 1.0, got 2.0"),
    ({"residual": "rlwpr", "residual_params": {"nope": 1}},
     r"residual_params for the rlwpr residual: unknown parameter\(s\) for RLWPR: nope"),
    ({"residual": "ssgpr", "residual_params": {"n_features": 0}}, "n_features must be"),
    ({"residual": None, "residual_params": {"w_gen": 0.1}}, "not to none"),
    ({"residual": rlwpr.LWPR(6, 2), "residual_params": {"w_gen": 0.1}}, "not to an instance"),
    ({"residual_params": [("w_gen", 0.1)]}, "residual_params must be None or a mapping"),
    ({"prior_floor": 0.1}, "prior_floor must be None or a mapping"),
])
def test_bad_parameters(kw: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        SemiparametricDynamics(PLANAR, **kw)


@pytest.mark.parametrize("residual", ["lwpr", "ssgpr", "none"])
def test_save_load_round_trip(tmp_path: Path, residual: str) -> None:
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(PLANAR.read_text())
    m = SemiparametricDynamics(urdf, residual=residual, torque_scale="auto")
    rng = np.random.default_rng(2)
    X = rng.normal(size=(60, 6))
    Y = np.sin(X[:, :2]) + X[:, 2:4]
    m.fit(X, Y)
    p = tmp_path / "m.npz"
    rlwpr.save(m, p)
    os.remove(urdf)  # the file holds the URDF's content, not its path
    back = rlwpr.load(p)
    assert isinstance(back, SemiparametricDynamics)
    np.testing.assert_array_equal(back.predict(X), m.predict(X))
    np.testing.assert_array_equal(back.theta, m.theta)
    assert back.n_data == m.n_data and back.params == m.params
    # learning goes on identically
    back.update(X[0], Y[0])
    m.update(X[0], Y[0])
    np.testing.assert_array_equal(back.predict(X[:3]), m.predict(X[:3]))


@pytest.mark.parametrize("residual", list(rlwpr.semiparametric.RESIDUALS))
def test_fresh_model_save_load(tmp_path: Path, residual: str) -> None:
    """A model saved before any update (its named residual learner not built yet) loads
    back equal: same parameters, predictions and confidence, still without a residual
    learner, which the first fit then builds as it would have in the saved model."""
    m = SemiparametricDynamics(PLANAR, residual=residual, torque_scale="auto",
                               residual_params={"seed": 3} if residual == "ssgpr" else None)
    p = tmp_path / "m.npz"
    m.save(p)
    back = rlwpr.load(p)
    rng = np.random.default_rng(4)
    X = rng.normal(size=(40, 6))
    Y = np.sin(X[:, :2]) + X[:, 2:4]
    assert back.residual is None and back.params == m.params and back.n_data == 0
    np.testing.assert_array_equal(back.theta, m.theta)
    for a, b in zip(back.predict(X, return_conf=True), m.predict(X, return_conf=True),
                    strict=True):
        np.testing.assert_array_equal(a, b)
    groups = np.repeat([0, 1], 20)
    back.fit(X, Y, epochs=2, groups=groups)
    m.fit(X, Y, epochs=2, groups=groups)
    assert (back.residual is None) == (residual == "none")
    np.testing.assert_array_equal(back.predict(X[:5]), m.predict(X[:5]))
    np.testing.assert_array_equal(back.theta, m.theta)
    if residual != "none":  # a learned model whose file lacks its residual is refused
        m.save(p)
        data = dict(np.load(p))
        np.savez(tmp_path / "bad.npz", **{k: v for k, v in data.items() if k != "residual"})
        with pytest.raises(ValueError, match="does not match the file's entries"):
            rlwpr.load(tmp_path / "bad.npz")
        with pytest.raises(ValueError, match="learned nothing yet"):
            SemiparametricDynamics(PLANAR, residual=residual).rules()


@pytest.mark.parametrize("residual", ["lwpr", "rlwpr", "ssgpr", "none"])
@pytest.mark.parametrize("outside", ["fade", "clip", "extrapolate"])
def test_one_sample_predict_is_the_batch_row(residual: str, outside: str) -> None:
    """predict(x) of one float64 sample (its own path: the residual's one-sample call) is,
    bit for bit, the row of a batch of one, the mean of predict(x, return_conf=True), and
    what the next update returns; inside and outside the residual's input box. Bad
    samples are refused as before, and change nothing."""
    rng = np.random.default_rng(9)
    X = rng.normal(size=(80, 6))
    Y = np.sin(X[:, :2]) + X[:, 2:4]
    m = SemiparametricDynamics(PLANAR, residual=residual, residual_outside=outside,
                               residual_params={"seed": 2} if residual == "ssgpr" else None)
    m.fit(X, Y, groups=np.repeat([0, 1], 40))
    for x in np.vstack([X[:5], 4.0 * X[5:10]]):
        p = m.predict(x)
        assert p.shape == (2,) and np.array_equal(p, m.predict(x[None])[0])
        assert np.array_equal(p, m.predict(x, return_conf=True)[0])
        assert np.array_equal(p, m.predict(list(x)))  # (the general path)
        strided = np.repeat(x[:, None], 2, axis=1)[:, 0]  # a strided view, and read-only
        ro = x.copy()
        ro.flags.writeable = False
        assert np.array_equal(p, m.predict(strided)) and np.array_equal(p, m.predict(ro))
    p = m.predict(X[11])
    assert np.array_equal(m.update(X[11], Y[11]), p)
    s0 = _state(m)
    for bad, match in [(np.array([np.nan, 0, 0, 0, 0, 0.0]), "X contains NaN or inf"),
                       (np.array([0, 0, np.inf, 0, 0, 0.0]), "X contains NaN or inf"),
                       (np.zeros(5), r"shape \(N, 6\)"),
                       (np.zeros(6, dtype=np.float32) + np.float32(np.nan), "NaN or inf"),
                       (np.array(["a"] * 6), "numeric")]:
        with pytest.raises(ValueError, match=match):
            m.predict(bad)
    for a, b in zip(_state(m), s0, strict=True):
        np.testing.assert_array_equal(a, b)


def test_corrupt_files_are_refused(tmp_path: Path) -> None:
    m = SemiparametricDynamics(PLANAR, residual="none")
    p = tmp_path / "m.npz"
    m.save(p)
    data = dict(np.load(p))
    bad = tmp_path / "bad.npz"
    R = data["R"].copy()
    R[0, 0] = -1.0
    np.savez(bad, **{**data, "R": R})
    with pytest.raises(ValueError, match="not positive definite"):
        rlwpr.load(bad)
    np.savez(bad, **{**data, "theta0": data["theta0"] * 2})
    with pytest.raises(ValueError, match="stored prior differs"):
        rlwpr.load(bad)
    np.savez(bad, **{**data, "urdf": np.array("<robot")})
    with pytest.raises(ValueError, match="could not parse URDF"):
        rlwpr.load(bad)
    np.savez(bad, **{k: v for k, v in data.items() if k != "R"})
    with pytest.raises(ValueError, match="missing entries"):
        rlwpr.load(bad)
    bad.write_bytes(p.read_bytes()[:100])
    with pytest.raises(ValueError):
        rlwpr.load(bad)


@pytest.mark.parametrize("order", ["physics_first", "residual_first", "joint"])
def test_update_orders(order: str) -> None:
    m = SemiparametricDynamics(PLANAR, residual="lwpr", order=order)
    rng = np.random.default_rng(3)
    X = rng.normal(size=(300, 6))
    robot = from_urdf(PLANAR)
    Y = robot.inverse_dynamics(X[:, :2], X[:, 2:4], X[:, 4:]) * 1.2 + 0.3 * np.sin(X[:, :2])
    first = m.predict(X)
    m.fit(X, Y, epochs=2)
    err = np.mean((m.predict(X) - Y) ** 2)
    assert err < 0.2 * np.mean((first - Y) ** 2)


def test_confidence_rules_and_consistency() -> None:
    m = SemiparametricDynamics(PLANAR, residual="lwpr")
    rng = np.random.default_rng(4)
    X = rng.normal(size=(200, 6))
    m.fit(X, np.sin(X[:, :2]))
    y, c = m.predict(X[:3], return_conf=True)
    assert y.shape == c.shape == (3, 2) and np.all(np.isfinite(c)) and np.all(c > 0)
    y1, _ = m.predict(X[0], return_conf=True)
    np.testing.assert_allclose(y1, y[0])
    assert 1 <= m.rules(output=1).centre.shape[0] <= m.residual.num_rfs[1]
    # a model fitted to noise can lose physical consistency; the projection restores it
    rep = m.physical_consistency()
    assert {"mass", "min_eig_inertia_com", "consistent"} <= set(rep[0])
    mc = SemiparametricDynamics(PLANAR, residual=None, consistent=True, prior_std=10.0)
    mc.fit(X, -5 * np.abs(X[:, :2]))
    assert all(b["fully_consistent"] for b in mc.physical_consistency("used"))


def test_prior_puma_consistency_report() -> None:
    """The consensus PUMA 560 of the paper has a massless link 1 (only its I_zz matters):
    reported as not consistent; the other links are."""
    rep = SemiparametricDynamics(puma560(), residual=None).physical_consistency("prior")
    assert not rep[0]["consistent"] and rep[0]["mass"] == 0.0
    assert all(b["consistent"] for b in rep[1:])


@pytest.mark.skipif(not os.path.isfile(KUKA_URDF), reason="KUKA LWR URDF not present")
def test_kuka_urdf_model() -> None:
    m = SemiparametricDynamics(KUKA_URDF, residual=None)
    r = from_urdf(KUKA_URDF)
    X = np.random.default_rng(0).normal(size=(3, 21))
    np.testing.assert_allclose(m.physics(X), r.inverse_dynamics(X[:, :7], X[:, 7:14],
                                                                 X[:, 14:], viscous=False),
                               rtol=1e-9, atol=1e-9)
    assert m.n_params == 70 + 7 * 5  # 4 friction columns and the armature per joint


def test_sklearn_wrapper() -> None:
    pytest.importorskip("sklearn")
    from sklearn.base import clone

    est = rlwpr.SemiparametricRegressor(urdf=str(PLANAR), residual="none", n_epochs=2)
    rng = np.random.default_rng(5)
    X = rng.normal(size=(100, 6))
    robot = from_urdf(PLANAR)
    Y = robot.inverse_dynamics(X[:, :2], X[:, 2:4], X[:, 4:]) * 0.9
    est2 = clone(est)
    assert est.fit(X, Y).score(X, Y) > 0.999
    est2.partial_fit(X[:50], Y[:50]).partial_fit(X[50:], Y[50:])
    assert est2.predict(X).shape == (100, 2)
    assert est2.predict_one(X[0]).shape == (2,)


def test_residual_inputs(tmp_path: Path) -> None:
    m = SemiparametricDynamics(PLANAR, residual="lwpr", residual_inputs="q")
    rng = np.random.default_rng(6)
    X = rng.normal(size=(100, 6))
    m.fit(X, np.cos(X[:, :2]))
    assert m.residual.n_in == 2
    m.save(tmp_path / "m.npz")
    back = rlwpr.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(back.predict(X), m.predict(X))
    with pytest.raises(ValueError, match="residual_inputs"):
        SemiparametricDynamics(PLANAR, residual_inputs="qd")
    with pytest.raises(ValueError, match="n_in = 4"):
        SemiparametricDynamics(PLANAR, residual=rlwpr.LWPR(6, 2), residual_inputs="q,qd")


def test_residual_outside_its_data_box(tmp_path: Path) -> None:
    """Beyond the box of the inputs the residual learner has seen: "clip" gives its
    prediction at the box's nearest point, "fade" that times exp(-|d|^2/2) (d per input in
    quarters of the box's width), "extrapolate" the learner's own; inside the box all
    three agree. The box is kept in the file; a file without it (written before) loads
    with "extrapolate"."""
    rng = np.random.default_rng(8)
    X = rng.uniform(-0.5, 0.5, size=(300, 6))
    Y = np.c_[np.sin(3 * X[:, 0]) + 0.5 * X[:, 1], np.cos(2 * X[:, 1])]
    fits = {}
    for mode in ("fade", "clip", "extrapolate"):
        m = SemiparametricDynamics(PLANAR, residual="lwpr", residual_outside=mode)
        m.fit(X, Y)
        fits[mode] = m
    fade, clip, ext = fits["fade"], fits["clip"], fits["extrapolate"]
    assert fade.params["residual_outside"] == "fade"  # the default
    for m in (clip, ext):
        np.testing.assert_array_equal(m.predict(X[:50]), fade.predict(X[:50]))
    lo, hi = X.min(axis=0), X.max(axis=0)
    far = np.array([0.9, -0.7, 0.6, 0.0, -0.8, 0.1])
    edge = np.clip(far, lo, hi)
    d = (far - edge) / (0.25 * (hi - lo))
    r_edge = clip.residual.predict(edge)
    np.testing.assert_allclose(clip.predict(far) - clip.physics(far), r_edge, atol=1e-12)
    np.testing.assert_allclose(fade.predict(far) - fade.physics(far),
                               np.exp(-0.5 * d @ d) * r_edge, atol=1e-12)
    np.testing.assert_allclose(ext.predict(far) - ext.physics(far),
                               ext.residual.predict(far), atol=1e-12)
    assert not np.allclose(ext.residual.predict(far), r_edge)
    very_far = far * 10  # the physics alone
    np.testing.assert_allclose(fade.predict(very_far), fade.physics(very_far), atol=1e-12)
    # the prediction update returns (made before learning) is the one predict made
    before = fade.predict(far)
    np.testing.assert_array_equal(fade.update(far, np.zeros(2)), before)
    assert fade._rbox[1, 0] == far[0] and fade._rbox[0, 1] == far[1]  # the box grew
    p = tmp_path / "m.npz"
    fade.save(p)
    back = rlwpr.load(p)
    np.testing.assert_array_equal(back.predict(far * 1.5), fade.predict(far * 1.5))
    data = dict(np.load(p))
    old = tmp_path / "old.npz"
    np.savez(old, **{k: v for k, v in data.items() if k not in ("residual_lo", "residual_hi")})
    assert rlwpr.load(old).params["residual_outside"] == "extrapolate"
    lo_bad = data["residual_lo"].copy()
    lo_bad[0] = data["residual_hi"][0] + 1.0
    np.savez(old, **{**data, "residual_lo": lo_bad})
    with pytest.raises(ValueError, match="input box"):
        rlwpr.load(old)
    with pytest.raises(ValueError, match="residual_outside"):
        SemiparametricDynamics(PLANAR, residual_outside="zero")


def test_residual_start() -> None:
    m = SemiparametricDynamics(PLANAR, residual="lwpr", residual_start=30)
    X = np.random.default_rng(7).normal(size=(80, 6))
    m.fit(X, np.cos(X[:, :2]))
    assert m.n_data == 80 and m.residual.n_data == 50
    with pytest.raises(ValueError, match="residual_start"):
        SemiparametricDynamics(PLANAR, residual_start=-1)


def test_docs_page_code_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every python block of docs/semiparametric.md runs as written (from the repo root)."""
    import re

    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "semiparametric.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    monkeypatch.chdir(root)
    for code in blocks:
        exec(compile(code, "semiparametric.md", "exec"), {"__name__": "__doc__"})


def test_with_scaled_inertias() -> None:
    r = puma560()
    q = np.random.default_rng(8).normal(size=6)
    arm = np.diag(r.armature)
    M2 = r.with_scaled_inertias(np.full(6, 2.0)).mass_matrix(q)
    np.testing.assert_allclose(M2 - arm, 2 * (r.mass_matrix(q) - arm), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="positive"):
        r.with_scaled_inertias(np.zeros(6))


def test_recurrent_residual_follows_residual_outside() -> None:
    """An RLWPR residual learner: "extrapolate" means its local models carried on, so it
    is built with its own ``outside="extrapolate"`` (its default would clip into its own
    box); with "fade"/"clip" it keeps its default, and a value given in
    ``residual_params`` is kept either way."""
    rng = np.random.default_rng(3)
    X = rng.uniform(-0.5, 0.5, size=(120, 6))
    Y = np.c_[np.sin(3 * X[:, 0]), np.cos(2 * X[:, 1])]
    seen = {}
    for mode, given in (("extrapolate", {}), ("fade", {}), ("extrapolate", {"outside": "clip"})):
        m = SemiparametricDynamics(PLANAR, residual="rlwpr", residual_outside=mode,
                                   residual_params=given)
        m.fit(X, Y)
        seen[mode, bool(given)] = m.residual.params["outside"]
    assert seen == {("extrapolate", False): "extrapolate", ("fade", False): "clip",
                    ("extrapolate", True): "clip"}
