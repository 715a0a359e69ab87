"""Save/load: exact round trip, continued learning, clear errors on bad files."""

from __future__ import annotations

import json
import pickle
import zipfile

import numpy as np
import pytest

import rlwpr
from conftest import assert_same_state, state_snapshot
from rlwpr import LWPR, RFWR, RLWPR, load


def _data(n=1500, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 3))
    Y = np.column_stack([np.sin(2 * X[:, 0]) * X[:, 1], X[:, 2] ** 2])
    return X, Y


def _train(cls, X, Y):
    m = cls(3, 2, init_D=5.0, meta=True)
    if cls is RLWPR:
        m.fit([(X[:700], Y[:700]), (X[700:], Y[700:])])
    else:
        m.fit(X, Y)
    return m


@pytest.mark.parametrize("cls", [LWPR, RFWR, RLWPR])
def test_round_trip_is_exact_and_learning_continues(cls, tmp_path):
    X, Y = _data()
    m = _train(cls, X, Y)
    path = tmp_path / "model.npz"
    m.save(path)
    m2 = load(path)
    assert type(m2) is cls and m2.num_rfs == m.num_rfs and m2.n_data == m.n_data
    Xt, Yt = _data(200, seed=1)
    if cls is RLWPR:
        assert np.array_equal(m.predict_sequence(Xt), m2.predict_sequence(Xt))
        m.reset()
        m2.reset()
    else:
        assert np.array_equal(m.predict(Xt), m2.predict(Xt))
        assert np.array_equal(m.predict(Xt, return_conf=True)[1],
                              m2.predict(Xt, return_conf=True)[1])
    # learning continues as if no save had happened
    for i in range(200):
        assert np.array_equal(m.update(Xt[i], Yt[i]), m2.update(Xt[i], Yt[i]))
    a, b = m._state(), m2._state()
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_rlwpr_recurrent_state_is_saved(tmp_path):
    X, Y = _data()
    m = _train(RLWPR, X, Y)
    for i in range(10):  # mid-trajectory
        m.predict_one(X[i])
    m.save(tmp_path / "m.npz")
    m2 = load(tmp_path / "m.npz")
    for i in range(10, 30):
        assert np.array_equal(m.predict_one(X[i]), m2.predict_one(X[i]))


def test_file_is_code_free_npz_with_json_header(tmp_path):
    X, Y = _data(300)
    m = _train(LWPR, X, Y)
    m.save(tmp_path / "m.npz")
    with np.load(tmp_path / "m.npz", allow_pickle=False) as z:
        header = json.loads(str(z["header"]))
        assert header["format"] == "rlwpr-model" and header["format_version"] == 2
        assert header["class"] == "LWPR" and header["params"]["meta"] is True
        assert all(z[k].dtype != object for k in z.files)


def _rewrite(src, dst, **changes):
    with np.load(src, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    d.update(changes)
    np.savez(dst, **d)


def test_bad_files_raise_clear_errors(tmp_path):
    X, Y = _data(300)
    m = _train(LWPR, X, Y)
    good = tmp_path / "good.npz"
    m.save(good)
    raw = good.read_bytes()
    # truncated
    (tmp_path / "trunc.npz").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ValueError, match="not a readable rlwpr model file"):
        load(tmp_path / "trunc.npz")
    # garbage
    (tmp_path / "garbage.npz").write_bytes(b"hello world" * 10)
    with pytest.raises(ValueError):
        load(tmp_path / "garbage.npz")
    # a foreign npz
    np.savez(tmp_path / "foreign.npz", a=np.arange(3))
    with pytest.raises(ValueError, match="missing entries"):
        load(tmp_path / "foreign.npz")
    # a pickle disguised as a model
    with open(tmp_path / "pickle.npz", "wb") as fh:
        pickle.dump(m, fh)
    with pytest.raises(ValueError):
        load(tmp_path / "pickle.npz")
    with np.load(good, allow_pickle=False) as z:
        h = json.loads(str(z["header"]))
    # wrong format name, newer version, unknown class, corrupt JSON
    for hh, msg in [({**h, "format": "other"}, "not an rlwpr model"),
                    ({**h, "format_version": 99}, "newer than this library"),
                    ({**h, "class": "Evil"}, "unknown model class"),
                    ({**h, "params": {**h["params"], "w_gen": 7}}, "invalid parameters")]:
        _rewrite(good, tmp_path / "bad.npz", header=np.array(json.dumps(hh)))
        with pytest.raises(ValueError, match=msg):
            load(tmp_path / "bad.npz")
    _rewrite(good, tmp_path / "bad.npz", header=np.array("{not json"))
    with pytest.raises(ValueError, match="corrupt model header"):
        load(tmp_path / "bad.npz")
    # corrupted state
    with np.load(good, allow_pickle=False) as z:
        F = z["F"].copy()
        S = z["S"].copy()
        lay = z["lay"].copy()
    F[0, 0, 3] = np.nan
    _rewrite(good, tmp_path / "bad.npz", F=F)
    with pytest.raises(ValueError, match="NaN or inf"):
        load(tmp_path / "bad.npz")
    _rewrite(good, tmp_path / "bad.npz", F=F[:, :, :-1])
    with pytest.raises(ValueError, match="unexpected shapes"):
        load(tmp_path / "bad.npz")
    lay[5] += 1
    _rewrite(good, tmp_path / "bad.npz", lay=lay)
    with pytest.raises(ValueError, match="layout"):
        load(tmp_path / "bad.npz")
    S[0, 0] = 1e6
    _rewrite(good, tmp_path / "bad.npz", S=S)
    with pytest.raises(ValueError, match="RF counts"):
        load(tmp_path / "bad.npz")
    with pytest.raises(FileNotFoundError):
        load(tmp_path / "missing.npz")
    # zip with a member that is not an array
    with zipfile.ZipFile(tmp_path / "zip.npz", "w") as zf:
        zf.writestr("header.npy", b"junk")
    with pytest.raises(ValueError):
        load(tmp_path / "zip.npz")


def test_pickle_works_but_is_not_the_format():
    X, Y = _data(300)
    m = _train(RFWR, X, Y)
    m2 = pickle.loads(pickle.dumps(m))
    assert np.array_equal(m.predict(X[:20]), m2.predict(X[:20]))
    assert_same_state(state_snapshot(m), state_snapshot(m2))
    assert rlwpr.io.FORMAT_VERSION == 2


@pytest.mark.parametrize("cls", [LWPR, RLWPR])
def test_load_allocates_the_rf_arrays_once_and_trials_on_the_rfs_in_use(cls, tmp_path,
                                                                        monkeypatch):
    """A loaded model with K RFs per output reaches its capacity in one reallocation (not
    log2(K/16) doublings), and the loader's trial copies the RFs in use, not the arrays'
    whole capacity: for a 1 kHz real-arm model (F of 3.9 GB) this took the load's peak
    memory from 12.2 to 4.8 GB (with the trial checked without a copy). That the model
    is the one saved, every other test of this file checks; here its arrays' sizes and
    the grow calls."""
    from rlwpr import _layout as L
    from rlwpr.network import Network

    rng = np.random.default_rng(5)
    X = rng.uniform(-1, 1, (3000, 2))
    Y = np.sin(6 * X[:, :1]) * np.cos(5 * X[:, 1:])
    m = cls(2, 1, init_D=200.0, w_gen=0.3, norm_in=[1.0, 1.0], norm_out=[1.0])  # narrow
    for x, y in zip(X, Y, strict=True):  # RFs: over 64 of them
        m.update(x, y)
    if cls is RLWPR:
        m.reset()
    k = m.num_rfs[0]
    assert k > 64, k
    path = tmp_path / "m.npz"
    m.save(path)
    grows: list[int] = []
    orig = Network._grow

    def counting(self, cap=None):
        grows.append(self.capacity if cap is None else cap)
        return orig(self) if cap is None else orig(self, cap)

    monkeypatch.setattr(Network, "_grow", counting)
    back = load(path)
    # the model: one growth to the first power-of-two multiple of 16 above k; the trial:
    # none (it has room for the RFs its updates may make)
    want = 16
    while want <= k:
        want *= 2
    assert grows == [want]
    assert back.capacity == want and back._F.shape[1] == want
    assert back._ws.shape[0] == int(back._lay[L.L_WS]) + 4 * want
    np.testing.assert_array_equal(back.predict(X[:50]) if cls is LWPR else
                                  back.predict_sequence(X[:50]),
                                  m.predict(X[:50]) if cls is LWPR else m.predict_sequence(X[:50]))


def test_deepcopy_copies_the_arrays_once_and_is_independent():
    """copy.deepcopy of a network copies its arrays once (the default protocol copied the
    state __getstate__ had already copied: twice the model's size at its peak), and the
    copy is a separate model with the same state."""
    import copy
    import tracemalloc

    m = LWPR(6, 2, init_D=8.0)
    m._ensure_capacity(1000)  # arrays of ~1,000 RF slots: the copy dominates the trace
    X = np.random.default_rng(2).uniform(-1, 1, (50, 6))
    m.fit(X, X[:, :2] ** 2, epochs=1)
    size = sum(a.nbytes for a in (m._F, m._G, m._S, m._prm, m._ws))
    tracemalloc.start()
    try:
        c = copy.deepcopy(m)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1.3 * size, (peak, size)
    assert_same_state(state_snapshot(c), state_snapshot(m))
    c.update(X[0], np.zeros(2))
    assert c.n_data == m.n_data + 1 and c._F is not m._F
