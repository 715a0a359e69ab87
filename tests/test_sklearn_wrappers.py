"""The scikit-learn / River-style wrappers against the models they wrap: ``conf_form``
passed through every ``predict``/``predict_one`` (same name, values and message; nothing
changed on a bad one), and SemiparametricRegressor's parameters those of
SemiparametricDynamics."""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest

pytest.importorskip("sklearn")
pytest.importorskip("pinocchio")

from sklearn.base import clone

import rlwpr
from conftest import assert_same_state, state_snapshot
from rlwpr.network import CONF_FORMS
from rlwpr.robots import example_urdf, from_urdf
from rlwpr.semiparametric import SemiparametricDynamics
from rlwpr.sklearn import (
    LWPRRegressor,
    RFWRRegressor,
    RLWPRRegressor,
    SemiparametricRegressor,
    SSGPRRegressor,
)

PLANAR = example_urdf("planar2")
#: the message of a bad form, as the networks give it
BAD_FORM = re.escape("conf_form must be one of ['c', 'two_pass'], got 'C'")


def _sine(n: int = 400, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 2))
    return X, np.sin(3 * X[:, 0]) + X[:, 1] ** 2  # noise-free: the forms differ


def _planar(n: int = 120, seed: int = 5) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, 6))
    tau = from_urdf(PLANAR).inverse_dynamics(X[:, :2], X[:, 2:4], X[:, 4:])
    return X, 1.1 * tau + 0.3 * np.sin(X[:, :2])


# ------------------------------------------------------------------ conf_form
@pytest.mark.parametrize("cls", [LWPRRegressor, RFWRRegressor])
def test_network_regressors_pass_conf_form(cls: type) -> None:
    X, y = _sine()
    est = cls(n_epochs=2).fit(X, y)
    got = {}
    for form in CONF_FORMS:
        mean, conf = est.predict(X[:50], return_conf=True, conf_form=form)
        ym, cm = est.model_.predict(X[:50], return_conf=True, conf_form=form)
        assert mean.shape == conf.shape == (50,)
        assert np.array_equal(mean, ym[:, 0]) and np.array_equal(conf, cm[:, 0])
        one = est.predict_one({"a": X[3, 0], "b": X[3, 1]}, return_conf=True, conf_form=form)
        assert one == (float(mean[3]), float(conf[3]))
        got[form] = conf
    assert not np.array_equal(got["c"], got["two_pass"])  # the form did reach the model
    assert np.array_equal(est.predict(X[:50]), est.model_.predict(X[:50])[:, 0])
    before = state_snapshot(est.model_)
    for call in (lambda: est.predict(X[:5], return_conf=True, conf_form="C"),
                 lambda: est.predict(X[:5], conf_form="C"),
                 lambda: est.predict_one(X[0], return_conf=True, conf_form="C")):
        with pytest.raises(ValueError, match=BAD_FORM):
            call()
    assert_same_state(before, state_snapshot(est.model_))
    with pytest.raises(ValueError, match=BAD_FORM):  # checked before anything is learned
        cls().predict_one(X[0], conf_form="C")
    assert cls().predict_one(X[0], return_conf=True) == (0.0, np.inf)


def test_ssgpr_regressor_predict_one_std() -> None:
    X, y = _sine(200)
    est = SSGPRRegressor(n_features=30, optimize=False).fit(X, y)
    mean, std = est.predict(X[:4], return_std=True)
    assert est.predict_one(X[2], return_std=True) == (float(mean[2]), float(std[2]))
    assert est.predict_one(X[2]) == float(mean[2])


def test_rlwpr_regressor_passes_conf_form() -> None:
    from rlwpr.problems.dynamic import make_sequences

    seqs = make_sequences(4, seed=1)
    X = np.concatenate([s[0] for s in seqs])
    y = np.concatenate([s[1] for s in seqs])[:, 0]
    g = np.concatenate([np.full(len(s[0]), k) for k, s in enumerate(seqs)])
    est = RLWPRRegressor(init_D=10.0, n_epochs=1).fit(X, y, groups=g)
    for form in CONF_FORMS:
        mean, conf = est.predict(X, groups=g, return_conf=True, conf_form=form)
        ref = [est.model_.predict_sequence(s[0], return_conf=True, conf_form=form)
               for s in seqs]
        assert np.array_equal(mean, np.concatenate([r[0] for r in ref])[:, 0])
        assert np.array_equal(conf, np.concatenate([r[1] for r in ref])[:, 0])
    # the stream: predict_one is the next step without learning; a bad form leaves the
    # stream and the network as they were (the pending step is not committed)
    est.new_trajectory()
    for t in range(3):
        est.learn_one(X[t], y[t])
    p, c = est.predict_one(X[3], return_conf=True, conf_form="two_pass")
    before, pending = state_snapshot(est.model_), est._pending_.copy()
    with pytest.raises(ValueError, match=BAD_FORM):
        est.predict_one(X[4], return_conf=True, conf_form="C")
    with pytest.raises(ValueError, match=BAD_FORM):
        est.predict(X, groups=g, conf_form="C")
    assert_same_state(before, state_snapshot(est.model_))
    assert np.array_equal(est._pending_, pending) and not est._stream_reset_
    yr, cr = est.model_.predict_one(X[3], advance=False, return_conf=True,
                                    conf_form="two_pass")
    assert (p, c) == (float(yr[0]), float(cr[0]))


@pytest.mark.parametrize("residual", ["lwpr", "rlwpr", "ssgpr", "none"])
def test_semiparametric_predict_conf_form(residual: str) -> None:
    """SemiparametricDynamics.predict(conf_form=): the residual's confidence of that form
    (its square added to the parameters' variance), the prediction itself unchanged;
    SSGPR and no residual: one form. The regressor wrapper passes it on."""
    X, Y = _planar()
    est = SemiparametricRegressor(urdf=PLANAR, residual=residual, random_state=1,
                                  residual_params={"seed": 1} if residual == "ssgpr" else None)
    est.fit(X, Y, groups=np.repeat([0, 1, 2], len(X) // 3))  # (RLWPR: trajectories)
    m = est.model_
    Xq = X[:20]  # training points: inside the residual's box (its gate is 1)
    y_c, c_c = m.predict(Xq, return_conf=True)
    y_t, c_t = m.predict(Xq, return_conf=True, conf_form="two_pass")
    assert np.array_equal(y_c, y_t) and np.array_equal(y_c, m.predict(Xq))
    if residual in ("lwpr", "rlwpr"):
        res = m.residual
        if residual == "lwpr":
            (_, r_c), (_, r_t) = (res.predict(Xq, return_conf=True, conf_form=f)
                                  for f in CONF_FORMS)
        else:  # a batch is one trajectory from a reset state
            (_, r_c), (_, r_t) = (res.predict_sequence(Xq, return_conf=True, conf_form=f)
                                  for f in CONF_FORMS)
        assert np.all(np.isfinite(r_c)) and not np.array_equal(r_c, r_t)
        phys_var = c_c ** 2 - r_c ** 2
        np.testing.assert_allclose(c_t ** 2, phys_var + r_t ** 2, rtol=1e-9, atol=1e-12)
        assert not np.array_equal(c_c, c_t)
    else:
        assert np.array_equal(c_c, c_t)
    for form in CONF_FORMS:  # the wrapper: the model's output, batch and one sample
        a, b = est.predict(Xq, return_conf=True, conf_form=form)
        ra, rb = m.predict(Xq, return_conf=True, conf_form=form)
        assert np.array_equal(a, ra) and np.array_equal(b, rb)
        a1, b1 = est.predict_one(Xq[0], return_conf=True, conf_form=form)
        ra1, rb1 = m.predict(Xq[0], return_conf=True, conf_form=form)
        assert np.array_equal(a1, ra1) and np.array_equal(b1, rb1)
    theta, n_data = m.theta, m.n_data
    res_state = None if m.residual is None else state_snapshot(m.residual)
    for call in (lambda: m.predict(Xq, return_conf=True, conf_form="C"),
                 lambda: m.predict(Xq[0], conf_form="C"),
                 lambda: est.predict(Xq, return_conf=True, conf_form="C"),
                 lambda: est.predict_one(Xq[0], conf_form="C")):
        with pytest.raises(ValueError, match=BAD_FORM):
            call()
    assert np.array_equal(m.theta, theta) and m.n_data == n_data
    if res_state is not None:
        assert_same_state(res_state, state_snapshot(m.residual))


def test_semiparametric_predict_one_is_the_next_step() -> None:
    """With a recurrent residual, predict_one is the step the next learn_one learns
    (the model's predict of one x), not a one-step trajectory from a reset state."""
    X, Y = _planar(300)
    est = SemiparametricRegressor(urdf=PLANAR, residual="rlwpr").partial_fit(X[:200], Y[:200])
    for i in range(200, 210):
        est.learn_one(X[i], Y[i])
    assert min(est.model_.residual.num_rfs) > 0
    p = est.predict_one(X[210])
    assert np.array_equal(p, est.model_.predict(X[210]))
    assert np.array_equal(est.model_.update(X[210], Y[210]), p)


# ------------------------------------------------------------------ parameters
def test_semiparametric_regressor_has_the_models_parameters() -> None:
    """Every constructor parameter of SemiparametricDynamics (the robot as ``urdf``) is
    one of the estimator's, with the same default; the estimator's own: n_epochs,
    random_state."""
    model = inspect.signature(SemiparametricDynamics.__init__).parameters
    est = inspect.signature(SemiparametricRegressor.__init__).parameters
    want = {k: p.default for k, p in model.items() if k not in ("self", "robot")}
    got = {k: p.default for k, p in est.items()
           if k not in ("self", "urdf", "n_epochs", "random_state")}
    assert got == want


def test_semiparametric_regressor_residual_parameters() -> None:
    X, Y = _planar()
    est = SemiparametricRegressor(urdf=PLANAR, residual_inputs="q", residual_start=30,
                                  residual_outside="clip", n_epochs=1).fit(X, Y)
    m = est.model_
    assert m.params["residual_inputs"] == "q" and m.params["residual_outside"] == "clip"
    assert m.params["residual_start"] == 30 and m.residual.n_in == 2
    # the residual learned the samples after the first 30 only
    assert m.residual.n_data == len(X) - 30
    assert clone(est).get_params() == est.get_params()
    for kw, msg in [({"residual_outside": "wrap"}, "residual_outside must be one of"),
                    ({"residual_inputs": "qd"}, "residual_inputs must be"),
                    ({"residual_start": -1}, "residual_start must be a non-negative"),
                    ({"residual_start": 2.5}, "residual_start must be a non-negative")]:
        bad = clone(est).set_params(**kw)
        with pytest.raises(ValueError, match=msg):
            bad.fit(X, Y)
        assert not hasattr(bad, "model_")
        est.set_params(**kw)  # a refit with a bad value keeps the fitted model
        with pytest.raises(ValueError, match=msg):
            est.fit(X, Y)
        assert est.model_ is m
        est.set_params(residual_inputs="q", residual_start=30, residual_outside="clip")


def test_semiparametric_regressor_parameter_conventions() -> None:
    """scikit-learn's checks of the parameter conventions (the rest of check_estimator
    feeds widths a URDF cannot have)."""
    from sklearn.utils import estimator_checks as ec

    est = SemiparametricRegressor(urdf=PLANAR, residual_start=5, residual_outside="clip")
    name = type(est).__name__
    for check in ("check_no_attributes_set_in_init", "check_parameters_default_constructible",
                  "check_get_params_invariance", "check_set_params",
                  "check_estimator_cloneable", "check_estimator_repr",
                  "check_do_not_raise_errors_in_init_or_set_params"):
        getattr(ec, check)(name, est)
    assert isinstance(rlwpr.SemiparametricRegressor(), SemiparametricRegressor)
