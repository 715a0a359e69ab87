"""A ridge prior for RFs created on-line: ``set_init_S2`` on a trained network and
``FELFeedForward(init_S2=)``.

An RF created on-line along one path learns its slopes from inputs that hardly vary; with
the library's init_S2 = 1e-10 they are the ratio of two tiny numbers, and such RFs broke
the torque limits in E3 (``rlwpr.control.fel``).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from rlwpr import LWPR, RLWPR, load


@pytest.fixture(scope="module")
def trained():
    rng = np.random.default_rng(0)
    X = rng.uniform(0.0, 1.0, size=(1500, 2))
    Y = np.sin(3 * X[:, :1]) + X[:, 1:] ** 2
    net = LWPR(2, 1, init_D=25.0, w_gen=0.2, norm_in=[1.0, 1.0], norm_out=[1.0])
    net.fit(X, Y, epochs=2, seed=0)
    return net


def _path():
    """The start of a minimum-jerk-like movement outside the trained square: the input
    moves ∝ t³ (hardly at all at first), the target grows ∝ t (as a torque ∝ q̈)."""
    t = np.arange(0.0, 0.6, 0.01)
    return np.column_stack([2.0 + 0.5 * t**3, 0.5 + 0.3 * t**3]), (1.0 + 3.0 * t)[:, None]


def test_ridge_keeps_the_slopes_of_an_rf_created_on_a_path_bounded(trained):
    P, Y = _path()
    out = {}
    for s2 in (None, 1.0):
        net = copy.deepcopy(trained)
        if s2 is not None:
            net.set_init_S2(s2)
        n0 = net.num_rfs[0]
        for x, y in zip(P[:40], Y[:40], strict=True):
            net.update(x, y)
        assert net.num_rfs[0] > n0  # the path is not covered: RFs are created
        slope = np.abs(net.receptive_fields(0)["slope"][n0:]).max()
        err = np.abs(net.predict(P[40:]) - Y[40:]).max()  # further along the path
        old = net.receptive_fields(0)
        out[s2] = slope, err, old
    (s_a, e_a, rf_a), (s_b, e_b, rf_b) = out[None], out[1.0]
    assert s_a > 10.0  # without the prior: slopes from an input that moved ~0.03
    assert s_b < 1.0 and e_b < e_a
    # the trained RFs learn alike (the prior is for new projections only)
    n0 = trained.num_rfs[0]
    for key in ("slope", "beta", "n_data"):
        np.testing.assert_array_equal(rf_b[key][:n0], rf_a[key][:n0])


def test_set_init_s2_validates_and_is_saved(trained, tmp_path):
    net = copy.deepcopy(trained)
    for bad in (0.0, -1.0, float("nan"), float("inf"), "1", True):
        with pytest.raises(ValueError, match="init_S2"):
            net.set_init_S2(bad)
        assert net.params["init_S2"] == 1e-10
    net.set_init_S2(1.0)
    assert net.params["init_S2"] == 1.0
    net.save(tmp_path / "n.npz")
    back = load(tmp_path / "n.npz")
    assert back.params["init_S2"] == 1.0
    P, Y = _path()
    for x, y in zip(P[:30], Y[:30], strict=True):
        back.update(x, y)
        net.update(x, y)
    assert back.num_rfs == net.num_rfs
    np.testing.assert_array_equal(back.predict(P[30:]), net.predict(P[30:]))


def test_fel_feedforward_sets_init_s2_on_its_model():
    from rlwpr.control import FELFeedForward

    net = RLWPR(12, 6, init_D=0.5)
    ff = FELFeedForward(net, "q_d,qd_d", init_S2=1.0)
    assert ff.model.params["init_S2"] == 1.0 and ff.init_S2 == 1.0
    other = RLWPR(12, 6, init_D=0.5)
    FELFeedForward(other, "q_d,qd_d")  # default: the network's own
    assert other.params["init_S2"] == 1e-10
    with pytest.raises(ValueError, match="init_S2"):
        FELFeedForward(RLWPR(12, 6), "q_d,qd_d", init_S2=-1.0)

    class NoProjections:  # e.g. an SSGPR
        n_in, n_out = 18, 6

        def update(self, x, y):
            return y

        def predict(self, x, cutoff=0.001):
            return np.zeros(6)

    with pytest.raises(TypeError, match="set_init_S2"):
        FELFeedForward(NoProjections(), "q_d,qd_d,qdd_d", init_S2=1.0)
