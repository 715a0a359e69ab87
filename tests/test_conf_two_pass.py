"""predict(conf_form="two_pass"): the confidence of lwpr.md §7 without the one-pass
formula's cancellation, against closed-form values; the default stays the C library's."""

from __future__ import annotations

import numpy as np
import pytest

from rlwpr import LWPR
from rlwpr import _layout as L


@pytest.fixture(scope="module")
def line_model():
    """One RF on a noise-free line (no RF is added: w_gen tiny, wide kernel)."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-0.5, 0.5, (400, 1))
    m = LWPR(1, 1, init_D=1.0, w_gen=1e-6).fit(X, 2.0 * X[:, 0] + 1.0)
    assert m.num_rfs[0] == 1
    return m


@pytest.fixture(scope="module")
def sine_model():
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (3000, 1))
    return LWPR(1, 1, init_D=20.0, w_gen=0.2).fit(X, np.sin(3 * X[:, 0]))


def _s2(m):
    """s² of the one RF (normalised units) far away, where w·Σs²/… vanishes:
    Σe²_cv/(Σw − ssp) of its one projection (n_in = 1)."""
    rf = m.receptive_fields(0)
    assert rf["n_reg"][0] == 1
    ssp = m._F[0, 0, L.F_SSP]
    return rf["sum_e_cv2"][0, 0] / (rf["sum_w"][0] - ssp)


@pytest.mark.parametrize("w", [1e-20, 1e-30])
def test_one_rf_far_away_closed_form(line_model, w):
    """1 RF: ŷ = ŷ_1, the spread term is exactly 0, so conf = sqrt(s²/w)·norm_out.
    The one-pass form loses w·s² beside w·ŷ_1² (≈ 1e-25 of it): rounding noise."""
    m = line_model
    rf = m.receptive_fields(0)
    c, D = rf["centre"][0, 0], rf["D"][0, 0, 0]
    x = np.array([c + np.sqrt(-2.0 * np.log(w) / D)])  # exp(-½ D (x-c)²) = w
    true = np.sqrt(_s2(m) / w) * m.norm_out[0]
    _, c1 = m.predict(x, cutoff=0.0, return_conf=True)
    y2, c2 = m.predict(x, cutoff=0.0, return_conf=True, conf_form="two_pass")
    assert np.isclose(y2[0], rf["intercept"][0] + rf["slope"][0, 0] * x[0], rtol=1e-12)
    assert c2[0] == pytest.approx(true, rel=1e-9)  # w itself is computed to ~1e-14
    assert abs(c1[0] / true - 1) > 0.5  # the C library's formula: rounding noise


def test_shift_invariance(sine_model):
    """The true confidence does not change when every local model's intercept moves by
    the same constant (Σw s² and Σw (ŷ_k − ŷ)² are unchanged). On the shifted model the
    two-pass form gives the unshifted value; the one-pass one loses digits to
    cancellation (Σw ŷ_k² ≈ (Σw) ŷ² ≈ 1e8·Σw)."""
    m = sine_model
    assert m.num_rfs[0] >= 5
    X = np.linspace(-0.9, 0.9, 37)[:, None]
    y0, c0 = m.predict(X, return_conf=True)
    y0t, c0t = m.predict(X, return_conf=True, conf_form="two_pass")
    np.testing.assert_allclose(c0t, c0, rtol=1e-8)  # ordinary model: both forms agree
    np.testing.assert_allclose(y0t, y0, rtol=0, atol=0)  # ŷ is the same either way
    shift = 1e4
    k = m.num_rfs[0]
    m._F[0, :k, L.F_BETA0] += shift / m.norm_out[0]
    try:
        y1, c1 = m.predict(X, return_conf=True)
        _, c2 = m.predict(X, return_conf=True, conf_form="two_pass")
    finally:
        m._F[0, :k, L.F_BETA0] -= shift / m.norm_out[0]
    np.testing.assert_allclose(y1, y0 + shift, rtol=1e-12)
    err2 = np.abs(c2 / c0 - 1).max()
    err1 = np.abs(c1 / c0 - 1).max()
    assert err2 < 1e-7
    assert err1 > 100 * err2  # the reason for the option


def test_default_and_single_sample_paths(sine_model):
    """conf_form="c" is the default, bit for bit; one sample and a batch agree."""
    m = sine_model
    X = np.linspace(-0.9, 0.9, 11)[:, None]
    _, cd = m.predict(X, return_conf=True)
    _, cc = m.predict(X, return_conf=True, conf_form="c")
    _, ct = m.predict(X, return_conf=True, conf_form="two_pass")
    assert np.array_equal(cd, cc)
    for i in range(len(X)):
        assert np.array_equal(m.predict(X[i], return_conf=True)[1], cd[i])
        assert np.array_equal(m.predict(X[i], return_conf=True, conf_form="two_pass")[1], ct[i])
    # without return_conf the form changes nothing
    assert np.array_equal(m.predict(X, conf_form="two_pass"), m.predict(X))


@pytest.mark.parametrize("bad", ["C", "two-pass", 2, None, b"c"])
def test_bad_conf_form(sine_model, bad):
    with pytest.raises(ValueError, match="conf_form"):
        sine_model.predict(np.zeros(1), return_conf=True, conf_form=bad)


def test_recurrent_model_both_forms():
    """RLWPR: predict_sequence, predict(sequence=True) and predict_one take conf_form;
    the two forms agree to rounding, the predictions bit for bit, and the trajectory
    (recurrent state) is the same."""
    from rlwpr import RLWPR
    from rlwpr.problems.dynamic import make_sequences

    train = make_sequences(5, seed=1)
    m = RLWPR(1, 1, init_D=10.0).fit(train)
    X = make_sequences(1, seed=2)[0][0]
    y1, c1 = m.predict_sequence(X, return_conf=True)
    y2, c2 = m.predict(X, return_conf=True, sequence=True, conf_form="two_pass")
    assert np.array_equal(y1, y2)
    np.testing.assert_allclose(c2, c1, rtol=1e-8)
    m.reset()
    for t in range(5):
        ya, ca = m.predict_one(X[t], return_conf=True, conf_form="two_pass")
        assert np.array_equal(ya, y1[t]) and ca == pytest.approx(c1[t], rel=1e-8)
    with pytest.raises(ValueError, match="conf_form"):
        m.predict_one(X[0], return_conf=True, conf_form="C")
