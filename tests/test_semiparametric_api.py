"""SemiparametricDynamics.jacobian against finite differences of predict and against
Pinocchio's own RNEA derivatives; a recurrent (RLWPR) residual learner through update,
predict, fit, save/load and the CLI; ``rlwpr bench --semiparametric``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")

import pinocchio as pin

from planar_log import PLANAR, planar_log
from rlwpr import load
from rlwpr.cli import main
from rlwpr.robots import puma560
from rlwpr.semiparametric import SemiparametricDynamics


def _data(n: int = 6, rows: int = 600, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Random states of the PUMA and torques of a 10 % heavier, frictionless truth plus a
    smooth unmodelled term (something for the residual learner to learn)."""
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(rows, 3 * n))
    truth = SemiparametricDynamics(puma560().with_scaled_inertias(np.full(6, 1.1)),
                                   residual=None)
    return X, truth.predict(X) + 0.3 * np.sin(X[:, :n])


def _numeric_jacobian(m: SemiparametricDynamics, x: np.ndarray, h: float = 1e-6
                      ) -> np.ndarray:
    J = np.empty((m.n, m.n_in))
    for i in range(m.n_in):
        e = np.zeros(m.n_in)
        e[i] = h
        J[:, i] = (m.predict(x + e) - m.predict(x - e)) / (2 * h)
    return J


@pytest.mark.parametrize("residual, shape, gravity", [
    (None, "ramp", True), (None, "tanh", False), ("lwpr", "ramp", False),
    ("lwpr", "tanh", True), ("rfwr", "ramp", True)])
def test_jacobian_is_the_derivative_of_predict(residual: str | None, shape: str,
                                               gravity: bool) -> None:
    X, Y = _data(rows=300)
    m = SemiparametricDynamics(puma560(), residual=residual, coulomb_shape=shape,
                               coulomb_smoothing=0.05, gravity=gravity)
    m.fit(X, Y)
    for x in (X[7].copy(), X[11].copy()):
        x[6] = 0.01  # joint 1 inside the Coulomb ramp (slope 1/v_s), joint 2.. outside
        J = m.jacobian(x)
        Jn = _numeric_jacobian(m, x)
        assert J.shape == (6, 18)
        assert np.abs(J - Jn).max() <= 1e-6 * np.abs(Jn).max()


def test_jacobian_of_the_prior_is_pinocchios_rnea_derivative() -> None:
    """A model that has learned nothing, of a frictionless PUMA: its jacobian is the RNEA
    derivative of the robot's own Pinocchio model (armature included there, a joint-basis
    column here; link 1's zero mass takes the shifted-body path)."""
    robot = puma560().with_friction(np.zeros(6), np.zeros(6), np.zeros(6))
    m = SemiparametricDynamics(robot, residual=None)
    pm = robot.pin_model
    d = pm.createData()
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, v, a = rng.normal(size=(3, 6))
        pin.computeRNEADerivatives(pm, d, q, v, a)
        M = np.triu(d.M) + np.triu(d.M, 1).T
        ref = np.hstack([d.dtau_dq, d.dtau_dv, M])
        J = m.jacobian(np.concatenate([q, v, a]))
        assert np.abs(J - ref).max() <= 1e-10 * np.abs(ref).max()


def test_jacobian_on_a_urdf_and_bad_input() -> None:
    m = SemiparametricDynamics(PLANAR, residual=None)
    x = np.array([0.3, -0.5, 0.2, 0.4, 1.0, -2.0])
    J = m.jacobian(x)
    Jn = _numeric_jacobian(m, x)
    assert np.abs(J - Jn).max() <= 1e-6 * np.abs(Jn).max()
    before = m.theta
    for bad in (np.full(6, np.nan), np.zeros(5), "abc"):
        with pytest.raises(ValueError):
            m.jacobian(bad)
    assert np.array_equal(m.theta, before)
    ss = SemiparametricDynamics(PLANAR, residual="ssgpr")
    ss.fit(np.tile(x, (5, 1)) + np.arange(5)[:, None] * 0.01, np.ones((5, 2)))
    with pytest.raises(ValueError, match=r"ssgpr.* no jacobian"):
        ss.jacobian(x)


def test_recurrent_residual() -> None:
    """RLWPR as the residual: one-sample predict is the next step without moving the
    state; a batch is one trajectory from a reset state; fit shuffles whole trajectories
    only; jacobian and save/load work."""
    X, Y = _data(rows=400)
    groups = np.repeat(np.arange(8), 50)
    m = SemiparametricDynamics(puma560(), residual="rlwpr")
    with pytest.raises(ValueError, match="time order"):
        m.fit(X, Y, shuffle=True)
    m.fit(X, Y, shuffle=True, groups=groups)
    assert m.is_recurrent and m.residual.n_data == 400
    x = X[5]
    p1, p2 = m.predict(x), m.predict(x)
    assert np.array_equal(p1, p2)  # the state did not move
    seq = X[:50]
    expect = m.physics(seq) + m.residual.predict_sequence(seq)
    assert np.allclose(m.predict(seq), expect, rtol=0, atol=1e-12)
    J = m.jacobian(x)
    assert np.abs(J - _numeric_jacobian(m, x)).max() <= 1e-6 * np.abs(J).max()
    with pytest.raises(ValueError, match="groups must have shape"):
        m.fit(X, Y, groups=groups[:10])


def test_recurrent_residual_save_load(tmp_path: Path) -> None:
    """Also: a model built from a Robot keeps its armature and asymmetric Coulomb prior
    (not URDF fields) through the file."""
    X, Y = _data(rows=300)
    m = SemiparametricDynamics(puma560(), residual="rlwpr")
    m.fit(X, Y)
    m.reset()
    p = tmp_path / "m.npz"
    m.save(p)
    m2 = load(p)
    assert m2.is_recurrent
    # (θ is solved afresh from the stored information matrix: rounding only)
    assert np.allclose(m.predict(X[:40]), m2.predict(X[:40]), rtol=1e-12, atol=1e-12)
    assert np.array_equal(m2.robot.armature, puma560().armature)


def _imported(tmp_path: Path) -> Path:
    data = tmp_path / "d.npz"
    assert main(["import", str(planar_log(tmp_path, 300)), "--out", str(data), "--test", "0.25",
                 "--quiet"]) == 0
    return data


def test_cli_train_rlwpr_residual(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data, model = _imported(tmp_path), tmp_path / "m.npz"
    assert main(["train", str(data), "--model", "semiparametric", "--urdf", str(PLANAR),
                 "--residual", "rlwpr", "--presentations", "1800", "--out", str(model)]) == 0
    assert "test nMSE" in capsys.readouterr().out
    assert main(["evaluate", str(model), str(data), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["test"]["nmse"] < 1e-2


def test_bench_semiparametric_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data, model = _imported(tmp_path), tmp_path / "m.npz"
    assert main(["train", str(data), "--model", "semiparametric", "--urdf", str(PLANAR),
                 "--presentations", "600", "--out", str(model), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["bench", "--semiparametric", str(model), "--data", str(data), "--samples",
                 "100", "--rounds", "1", "--presentations", "200", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    sp = rows["Semiparametric (regressor + joint basis + lwpr)"]
    reg = rows["Semiparametric: its regressor alone (Pinocchio)"]
    assert 0 < reg["predict_us"] < sp["predict_us"] and sp["update_us"] > 0
    # a model of other joints than the data set's, and a file that is no model: one line
    other = tmp_path / "puma.npz"
    SemiparametricDynamics(puma560(), residual=None).save(other)
    for bad in (other, data):
        assert main(["bench", "--semiparametric", str(bad), "--data", str(data)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("rlwpr bench: error:")


def test_peers_semiparametric_row() -> None:
    """The peers table's semiparametric row: trained on-line from a wrong-inertia PUMA
    model, far better than the linear fit on E1's task; its caveat sentence quotes the
    configured factor range."""
    pytest.importorskip("sklearn")
    from rlwpr.datasets import make_dataset
    from rlwpr.experiments.peers import markdown, run_peers
    from rlwpr.experiments.reproduce import load_config

    cfg = dict(load_config(quick=True)["peers"])
    cfg.update(rows=["ridge", "semiparametric"], reference=False,
               semiparametric={"inertia_factors": [0.9, 1.1], "residual": "none"})
    cfg["other_toolbox"] = {**cfg["other_toolbox"], "n_samples": 200}
    res = run_peers(make_dataset(1000, seed=0, n_test=200), cfg, seed=0)
    rows = {r["key"]: r for r in res["rows"]}
    sp, ridge = rows["semiparametric"], rows["ridge"]
    assert sp["test_nmse"] < 0.1 * ridge["test_nmse"]
    assert sp["online"] == "yes" and "90 parameters" in sp["note"]
    text = "\n".join(markdown({"peers": res}))
    assert "scaled by a factor in [0.9, 1.1]" in text
