"""RLWPR outside the inputs it learned from: ``outside="clip"`` (rlwpr.md §1c)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from rlwpr import RLWPR
from rlwpr import io as rio
from rlwpr.fuzzy import tsk_predict_sequence


def _sequences(n: int, seed: int, scale: float = 1.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """y = x0² + 0.5·x1 along smooth paths of amplitude ``scale``."""
    rng = np.random.default_rng(seed)
    t = np.arange(200) * 0.02
    out = []
    for _ in range(n):
        f, ph = rng.uniform(0.2, 1.0, 2), rng.uniform(0, 2 * np.pi, 2)
        X = scale * np.sin(2 * np.pi * f[None, :] * t[:, None] + ph[None, :])
        out.append((X, (X[:, 0] ** 2 + 0.5 * X[:, 1])[:, None]))
    return out


def _extrapolating(m: RLWPR) -> RLWPR:
    """The same network predicting with ``outside="extrapolate"`` (its box unused)."""
    e = copy.deepcopy(m)
    e._clip = False
    return e


@pytest.fixture(scope="module")
def trained() -> RLWPR:
    return RLWPR(2, 1, init_D=4.0, w_gen=0.2, input_history=[0]).fit(_sequences(8, 0), 2)


def test_box_is_the_learned_network_inputs(trained):
    seqs = _sequences(8, 0)
    Xa = np.vstack([trained.with_input_history(X) for X, _ in seqs])
    lo, hi = trained.input_box
    np.testing.assert_array_equal(lo, Xa.min(0))
    np.testing.assert_array_equal(hi, Xa.max(0))
    assert lo.shape == (3,)  # the input-history difference has its range too


def test_clip_predicts_at_the_nearest_point_of_the_box(trained):
    lo, hi = trained.input_box
    X = _sequences(1, 5, scale=3.0)[0][0]  # leaves the box by far
    Xa = trained.with_input_history(X)
    assert ((Xa < lo) | (Xa > hi)).any()
    P = trained.predict_sequence(X)
    ext = _extrapolating(trained)
    # the same network with its inputs clipped by hand, the box left unused
    Pc = ext._predict_seq(np.clip(Xa, lo, hi), 0.001, False, None, None)
    np.testing.assert_allclose(P, Pc, rtol=0, atol=1e-12)
    # far outside, the extrapolating network has no receptive field active (it predicts
    # 0); the clipping one predicts what it has learned at the box's edge
    Pe = ext._predict_seq(Xa, 0.001, False, None, None)
    out = ((Xa < lo) | (Xa > hi)).any(1)
    assert (Pe[out] == 0.0).any() and (P[out] != 0.0).all()
    # in the box, nothing changes
    Xin = _sequences(1, 0)[0][0]
    np.testing.assert_array_equal(trained.predict_sequence(Xin),
                                  ext._predict_seq(trained.with_input_history(Xin), 0.001,
                                                   False, None, None))


def test_step_by_step_equals_sequence_and_rules_clip_too(trained):
    X = _sequences(1, 7, scale=2.0)[0][0]
    P = trained.predict_sequence(X)
    trained.reset()
    one = np.array([trained.predict_one(x).copy() for x in X])
    trained.reset()
    np.testing.assert_allclose(one, P, rtol=0, atol=1e-12)
    lists = np.array([trained.predict_one(list(x)).copy() for x in X])  # not arrays
    trained.reset()
    np.testing.assert_allclose(lists, P, rtol=0, atol=1e-12)
    rb = trained.rules()
    assert rb.input_box is not None
    R = np.asarray(tsk_predict_sequence(rb, trained.with_input_history(X))).reshape(P.shape)
    np.testing.assert_allclose(R, P, rtol=0, atol=1e-9)


def test_streamed_update_widens_the_box_and_bad_input_changes_nothing():
    m = RLWPR(2, 1, norm_warmup=0)
    lo, hi = m.input_box
    assert (lo > hi).all()  # nothing learned: nothing clipped
    np.testing.assert_array_equal(m.predict_one([5.0, -5.0], advance=False), [0.0])
    m.update(np.array([0.1, 0.2]), np.array([1.0]))
    m.update([0.3, -0.2], [1.0])
    np.testing.assert_array_equal(m.input_box[0], [0.1, -0.2])
    np.testing.assert_array_equal(m.input_box[1], [0.3, 0.2])
    for bad in ([np.nan, 0.0], [np.inf, 0.0], [0.1, 0.2, 0.3]):
        with pytest.raises(ValueError):
            m.update(bad, [0.0])
        with pytest.raises(ValueError):
            m.predict_one(bad)
    for bad in ([np.inf, 0.0], [0.0, -np.inf]):  # not clipped into the box: refused
        with pytest.raises(ValueError, match="NaN or inf"):
            m.jacobian(bad)
        with pytest.raises(ValueError, match="NaN or inf"):
            m.predict_sequence([bad, [0.0, 0.0]])
    np.testing.assert_array_equal(m.input_box[0], [0.1, -0.2])
    # the warm-up: the box grows when the held-back samples are learned
    w = RLWPR(1, 1, norm_warmup=3)
    w.update([1.0], [1.0])
    assert (w.input_box[0] > w.input_box[1]).all()
    w.update([2.0], [1.0])
    w.update([3.0], [1.0])
    np.testing.assert_array_equal(w.input_box[0], [1.0])
    np.testing.assert_array_equal(w.input_box[1], [3.0])


def test_box_saved_and_old_files_clip_nothing(trained, tmp_path):
    X = _sequences(1, 5, scale=3.0)[0][0]
    P = trained.predict_sequence(X)
    f = tmp_path / "m.npz"
    trained.save(f)
    back = rio.load(f)
    np.testing.assert_array_equal(back.input_box[0], trained.input_box[0])
    np.testing.assert_array_equal(back.predict_sequence(X), P)
    # a file written without the box (before it was kept): loads, clips nothing
    z = dict(np.load(f))
    for k in ("box_lo", "box_hi"):
        z.pop(k)
    old = tmp_path / "old.npz"
    np.savez(old, **z)
    o = rio.load(old)
    assert np.isneginf(o.input_box[0]).all() and np.isposinf(o.input_box[1]).all()
    Xa = trained.with_input_history(X)
    ext = _extrapolating(trained)
    np.testing.assert_array_equal(o.predict_sequence(X),
                                  ext._predict_seq(Xa, 0.001, False, None, None))
    # a corrupt box is refused with its name
    z["box_lo"], z["box_hi"] = trained.input_box[1], trained.input_box[0]
    np.savez(tmp_path / "bad.npz", **z)
    with pytest.raises(ValueError, match="box_lo > box_hi"):
        rio.load(tmp_path / "bad.npz")
    z["box_lo"] = np.zeros(2)
    np.savez(tmp_path / "bad2.npz", **z)
    with pytest.raises(ValueError, match="box_lo"):
        rio.load(tmp_path / "bad2.npz")


def test_guard_verdict_saved_and_old_files_load_without_it(trained, tmp_path):
    """recurrence_kept_ (the guard's last verdict) goes through a model file; a file
    without it loads with the attribute unset; a corrupt verdict is refused by name."""
    assert trained.recurrence_kept_ is not None
    f = tmp_path / "m.npz"
    trained.save(f)
    assert rio.load(f).recurrence_kept_ == trained.recurrence_kept_
    z = dict(np.load(f))
    flipped = {**z, "recurrence_kept": 1.0 - z["recurrence_kept"]}
    np.savez(tmp_path / "flip.npz", **flipped)
    assert rio.load(tmp_path / "flip.npz").recurrence_kept_ == [
        not v for v in trained.recurrence_kept_]
    z.pop("recurrence_kept")
    np.savez(tmp_path / "old.npz", **z)
    assert getattr(rio.load(tmp_path / "old.npz"), "recurrence_kept_", None) is None
    for bad in (np.array([2.0]), np.array([np.nan]), np.zeros(2)):
        np.savez(tmp_path / "bad.npz", **z, recurrence_kept=bad)
        with pytest.raises(ValueError, match="recurrence_kept"):
            rio.load(tmp_path / "bad.npz")
    streamed = RLWPR(2, 1, init_D=4.0)  # never judged by the guard: nothing saved
    streamed.update([0.1, 0.2], [0.3])
    streamed.save(tmp_path / "s.npz")
    assert "recurrence_kept" not in np.load(tmp_path / "s.npz").files
    assert getattr(rio.load(tmp_path / "s.npz"), "recurrence_kept_", None) is None


def test_outside_is_checked():
    with pytest.raises(ValueError, match="outside"):
        RLWPR(2, 1, outside="fade")


def test_jacobian_is_that_of_the_clipped_network(trained):
    lo, hi = trained.input_box
    x = np.array([0.5 * (lo[0] + hi[0]), hi[1] + 1.0, 0.5 * (lo[2] + hi[2])])  # x1 outside
    J = trained.jacobian(x)
    assert J[0, 1] == 0.0
    ext = _extrapolating(trained)
    xc = np.clip(x, lo, hi)
    np.testing.assert_allclose(J[:, [0, 2]], ext.jacobian(xc)[:, [0, 2]], rtol=0, atol=1e-12)
    # inside the box: the network's own derivative, checked by central differences
    h = 1e-6
    for i in (0, 2):
        e = np.zeros(3)
        e[i] = h
        fd = (trained._predict(xc + e, 0.001, False, advance=False)  # network inputs
              - trained._predict(xc - e, 0.001, False, advance=False)) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd, rtol=1e-4, atol=1e-6)


def test_one_sample_clip_is_the_batch_clip_and_refuses_nan():
    """The compiled one-sample path (K.clip_to_box) predicts what np.clip and the
    extrapolating network give at the clipped input; every input kind (strided, list,
    float32) clips alike; a NaN or inf is refused with nothing changed, not clipped."""
    m = RLWPR(2, 1, init_D=4.0, w_gen=0.2).fit(_sequences(6, 1), 2)
    lo, hi = m.input_box
    ext = _extrapolating(m)
    rng = np.random.default_rng(3)
    X = rng.uniform(-3.0, 3.0, (40, 2))
    for x in X:
        want = ext.predict_one(np.clip(x, lo, hi), advance=False)
        np.testing.assert_array_equal(m.predict_one(x, advance=False), want)
        np.testing.assert_array_equal(m.predict_one(list(x), advance=False), want)
        strided = np.repeat(x, 2)[::2]
        np.testing.assert_array_equal(m.predict_one(strided, advance=False), want)
    np.testing.assert_array_equal(m.predict_sequence(X), ext.predict_sequence(np.clip(X, lo, hi)))
    before = copy.deepcopy(m)
    for bad in ([np.nan, 0.0], [0.0, np.inf]):
        with pytest.raises(ValueError, match="NaN or inf"):
            m.predict_one(np.array(bad))
    np.testing.assert_array_equal(m.predict_one(X[0], advance=False),
                                  before.predict_one(X[0], advance=False))
    # a streamed update widens the box by exactly its input, whatever the input's kind
    for x in (np.array([5.0, -5.0]), [6.0, 0.0], np.array([0.0, -7.0], np.float32)):
        m.update(x, [0.0])
    lo2, hi2 = m.input_box
    np.testing.assert_array_equal(lo2, [lo[0], -7.0])
    np.testing.assert_array_equal(hi2, [6.0, hi[1]])
