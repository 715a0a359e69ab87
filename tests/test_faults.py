"""Fault and fuzz campaign: threads, overflow, interrupted and concurrent saves,
hostile files, failing calls, controller faults (see docs/robustness.md).

Each test reproduces one failure that a campaign found and asserts the
documented behaviour. The fuzz tests count their cases in ``CAMPAIGN``
(printed at the end with ``pytest -s``): cases tried, clear errors, lost —
a loaded model that is not a valid model or any other exception; must be 0.
Heavier loops are marked ``slow`` (``RLWPR_SLOW=1``).
"""

from __future__ import annotations

import copy
import io
import json
import os
import pickle
import signal
import subprocess
import sys
import textwrap
import threading
import time
import zipfile

import numpy as np
import pytest

from conftest import assert_same_state, cross, state_snapshot
from rlwpr import LWPR, RFWR, RLWPR, load
from rlwpr import _kernels as K
from rlwpr import _layout as L
from rlwpr._files import NpzReader, atomic_write

CAMPAIGN: dict[str, list[int]] = {}  # name -> [tried, clear errors, loaded fine, lost]


def _count(name: str, outcome: str, n: int = 1) -> None:
    """Record n cases: "error" (a clear error), "loaded" (a valid result) or "lost"."""
    c = CAMPAIGN.setdefault(name, [0, 0, 0, 0])
    c[0] += n
    c[{"error": 1, "loaded": 2, "lost": 3}[outcome]] += n


@pytest.fixture(scope="module", autouse=True)
def _report_campaign():
    yield
    if CAMPAIGN:
        print("\nfault campaign (tried, clear errors, loaded valid, lost):")
        for k, v in CAMPAIGN.items():
            print(f"  {k}: {v}")
        print("  total:", [sum(v[i] for v in CAMPAIGN.values()) for i in range(4)])


def _data(n=2000, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 2))
    return X, cross(X) + rng.normal(0, 0.05, n)


def _trained(cls=LWPR, n=2000, **kw):
    X, y = _data(n)
    m = cls(2, 1, init_D=50.0, init_alpha=250.0, w_gen=0.2, **kw)
    m.partial_fit(X, y)
    return m


# ==================== 1. threads
def _run_threads(fns):
    errors = []

    def wrap(f):
        try:
            f()
        except BaseException as exc:
            errors.append(exc)

    ts = [threading.Thread(target=wrap, args=(f,)) for f in fns]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert not errors, errors


@pytest.mark.parametrize("lookup", ["full", "neighbours"])
@pytest.mark.parametrize("cls", [LWPR, RFWR])
def test_single_predictions_from_threads_equal_one_thread(cls, lookup):
    m = _trained(cls, lookup=lookup)
    P = np.random.default_rng(1).uniform(-1, 1, (1500, 2))
    ref = np.array([m.predict(p) for p in P])
    before = state_snapshot(m)
    results = [np.empty_like(ref) for _ in range(4)]

    def work(i):
        def f():
            for r in range(3):
                for k in range(len(P)):
                    results[i][k] = m.predict(P[k], return_conf=r == 1)[0] if r == 1 \
                        else m.predict(P[k])
        return f

    _run_threads([work(i) for i in range(4)])
    wrong = sum(int((r != ref).any(axis=1).sum()) for r in results)
    _count("threaded single predictions", "lost", wrong)
    _count("threaded single predictions", "loaded", 12 * len(P) - wrong)
    for r in results:
        assert np.array_equal(r, ref)
    assert_same_state(before, state_snapshot(m))  # prediction is read-only (also neighbours)


def test_batch_predictions_from_threads_equal_one_thread():
    m = _trained(LWPR)
    rng = np.random.default_rng(2)
    batches = [rng.uniform(-1, 1, (n, 2)) for n in (50, 500, 5000, 7)]
    refs = [m.predict(b, return_conf=True) for b in batches]
    bad = []

    def f():
        for _ in range(5):
            for b, (ry, rc) in zip(batches, refs, strict=True):
                y, c = m.predict(b, return_conf=True)
                if not (np.array_equal(y, ry) and np.array_equal(c, rc)):
                    bad.append(1)

    _run_threads([f] * 4)
    _count("threaded batch predictions", "lost", len(bad))
    _count("threaded batch predictions", "loaded", 4 * 5 * len(batches) - len(bad))
    assert not bad


def test_jacobian_and_rlwpr_lookahead_from_threads():
    m = _trained(LWPR)
    r = _trained(RLWPR)
    P = np.random.default_rng(3).uniform(-1, 1, (300, 2))
    ref_j = [m.jacobian(p) for p in P]
    ref_r = [r.predict_one(p, advance=False) for p in P]
    before = state_snapshot(r)
    bad = []

    def f():
        for k, p in enumerate(P):
            if not np.array_equal(m.jacobian(p), ref_j[k]):
                bad.append("jac")
            if not np.array_equal(r.predict_one(p, advance=False), ref_r[k]):
                bad.append("rlwpr")

    _run_threads([f] * 4)
    _count("threaded Jacobians / RLWPR look-aheads", "lost", len(bad))
    _count("threaded Jacobians / RLWPR look-aheads", "loaded", 8 * len(P) - len(bad))
    assert not bad
    assert_same_state(before, state_snapshot(r))


_STRESS = """
import sys, threading, numpy as np
from rlwpr import LWPR, RFWR, RLWPR
rounds = int(sys.argv[1])
rng = np.random.default_rng(0)
for cls, lookup in ((LWPR, "full"), (LWPR, "neighbours"), (RFWR, "full"), (RLWPR, "full")):
    m = cls(2, 1, init_D=50.0, init_alpha=250.0, w_gen=0.2, lookup=lookup)
    X = rng.uniform(-1, 1, (rounds, 2))
    y = np.sin(3 * X[:, 0]) * X[:, 1]
    bad = []
    stop = threading.Event()
    def reader(seed):
        r = np.random.default_rng(seed)
        while not stop.is_set():
            p = r.uniform(-1, 1, 2)
            if cls is RLWPR:
                v = m.predict_one(p, advance=False)
            elif seed % 2:
                v = m.predict(r.uniform(-1, 1, (int(r.integers(1, 300)), 2)))
            else:
                v = m.predict(p, return_conf=True)[0]
                m.jacobian(p)
            if not np.isfinite(v).all():
                bad.append(v)
    def writer():
        try:
            for i in range(rounds):   # grows capacity several times while readers run
                m.update(X[i], y[i])
                if i % 500 == 0:
                    m.receptive_fields(); m.num_rfs
                if i % 1000 == 999 and cls is not RLWPR:  # relayout G under the readers
                    m.set_lookup("full" if m.params["lookup"] == "neighbours" else "neighbours")
        finally:
            stop.set()
    ts = [threading.Thread(target=reader, args=(s,)) for s in range(3)]
    ts.append(threading.Thread(target=writer))
    for t in ts: t.start()
    for t in ts: t.join()
    assert not bad, bad[:3]
    # after the run the readers' answer is the single-thread answer of the final state
    P = rng.uniform(-1, 1, (50, 2))
    if cls is not RLWPR:
        ref = m.predict(P)
        out = []
        def again():
            out.append(m.predict(P))
        ts = [threading.Thread(target=again) for _ in range(3)]
        for t in ts: t.start()
        for t in ts: t.join()
        assert all(np.array_equal(o, ref) for o in out)
    print(cls.__name__, lookup, m.num_rfs, "ok")
"""


def _stress(rounds, timeout):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    r = subprocess.run([sys.executable, "-c", _STRESS, str(rounds)], capture_output=True,
                       text=True, timeout=timeout, env=env)
    _count("3 readers + 1 writer (child process, 4 model kinds)",
            "loaded" if r.returncode == 0 else "lost")
    assert r.returncode == 0, (r.returncode, r.stdout[-2000:], r.stderr[-3000:])
    assert r.stdout.count(" ok") == 4


def test_update_while_predicting_never_crashes():
    """3 predicting threads + 1 updating (the segfault of the campaign), in a child
    process so that a crash is a test failure, not the end of the test run."""
    _stress(3000, 240)


@pytest.mark.slow
def test_update_while_predicting_never_crashes_long():
    for _ in range(5):
        _stress(30000, 1200)


def test_pickle_and_copy_keep_working_with_the_lock():
    m = _trained(LWPR)
    for c in (pickle.loads(pickle.dumps(m)), copy.deepcopy(m), copy.copy(m)):
        p = np.array([0.1, -0.2])
        assert np.array_equal(c.predict(p), m.predict(p))
        c.update(p, 0.5)  # each copy has its own lock and scratch
    assert m._lock is not pickle.loads(pickle.dumps(m))._lock


# ==================== 2. non-finite never enters
@pytest.mark.parametrize("cls", [LWPR, RFWR, RLWPR])
def test_huge_sample_is_refused_and_changes_nothing(cls):
    m = _trained(cls, n=500)
    snap = state_snapshot(m)
    for x, y, what in (([0.1, 0.2], 1e78, "y is too large"), ([1e30, 0.0], 0.5, "x is too large"),
                       ([0.0, 0.0], -1e300, "y is too large")):
        with pytest.raises(ValueError, match=what):
            m.update(np.array(x), y)
        assert_same_state(snap, state_snapshot(m))
        _count("huge samples", "error")
    with pytest.raises(ValueError, match="too large in row 3"):
        m.partial_fit(np.zeros((5, 2)), np.array([0, 0, 0, 1e25, 0.0]))
    assert_same_state(snap, state_snapshot(m))


def test_fit_with_an_overflowing_target_is_refused_before_any_change():
    X, y = _data(300)
    y[7] = 1e300
    m = LWPR(2, 1)
    snap = state_snapshot(m)
    with pytest.raises(ValueError, match="standard deviation of Y overflows"):
        m.fit(X, y)
    assert_same_state(snap, state_snapshot(m))
    y[7] = 1e200  # finite std, but with norm_out = 1 the value is beyond VALUE_MAX
    m2 = LWPR(2, 1, norm_out=1.0)
    with pytest.raises(ValueError, match="too large"):
        m2.fit(X, y)


def test_regressor_fit_with_one_huge_target_raises_instead_of_nan():
    pytest.importorskip("sklearn")
    from rlwpr.sklearn import LWPRRegressor

    X, y = _data(300)
    y[5] = 1e300
    est = LWPRRegressor(n_epochs=1)
    with pytest.raises(ValueError, match=r"overflows|too large"):
        est.fit(X, y)
    with pytest.raises(ValueError, match=r"overflows|too large"):
        est.partial_fit(X, y)
    assert not hasattr(est, "model_")  # a failing first call creates no model


def test_metric_stays_bounded_on_many_epochs_of_a_small_data_set():
    """The campaign's overflow: 14+ epochs on a small PUMA data set drove the
    distance metric of joint 4 to inf (D = MᵀM overflowed at epoch 17)."""
    pytest.importorskip("pinocchio")
    from rlwpr.datasets import make_dataset

    ds = make_dataset(n_samples=3000, n_test=300, seed=0)  # as `rlwpr dataset --samples 3000`
    X, Y = ds.train.inputs("q_d,qd_d,qdd_d"), ds.train.targets()[:, 3:4]
    m = LWPR(18, 1, init_D=0.5, w_gen=0.2)
    m.fit(X, Y, epochs=22, seed=0)
    st = m._state()
    assert all(np.isfinite(a).all() for a in st.values())
    o = int(m._lay[L.L_MM])
    assert np.abs(st["F"][..., o:o + 18 * 18]).max() <= K.M_MAX
    assert np.isfinite(m.predict(X[:50])).all()


@pytest.mark.parametrize("cls", [RFWR, LWPR])
def test_rls_covariance_wind_up_stays_finite(cls):
    """An input direction the data never excite: with forgetting λ = 0.9, RFWR's P
    grew by 1/λ per update and overflowed after ~6,600 updates (NaN predictions)."""
    rng = np.random.default_rng(0)
    m = cls(2, 1, init_lambda=0.9, final_lambda=0.9, tau_lambda=0.0, init_D=1.0,
            update_D=False)
    for _ in range(12000):
        x = np.array([rng.uniform(-0.1, 0.1), 0.0])
        m.update(x, 2 * x[0] + 0.01 * rng.normal())
    assert all(np.isfinite(a).all() for a in m._state().values())
    assert m.predict(np.array([0.05, 0.0]))[0] == pytest.approx(0.1, abs=0.01)


def test_trained_model_always_saves_and_loads(tmp_path):
    for cls in (LWPR, RFWR, RLWPR):
        m = _trained(cls, n=3000)
        m.save(tmp_path / "m.npz")
        m2 = load(tmp_path / "m.npz")
        P = np.random.default_rng(0).uniform(-1, 1, (20, 2))
        if cls is RLWPR:
            assert np.array_equal(m2.predict_sequence(P), m.predict_sequence(P))
        else:
            assert np.array_equal(m2.predict(P), m.predict(P))


def test_outliers_bounded_by_robust_mode():
    """One target of 1e6 every 1000 samples: without robust mode LWPR grows RFs
    (documented); robust=5 learns as on clean data. 1e80 is refused."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (8000, 2))
    y = cross(X) + rng.normal(0, 0.05, 8000)
    yo = y.copy()
    yo[500::1000] = 1e6
    Xt = rng.uniform(-1, 1, (1000, 2))
    kw = dict(init_D=50.0, init_alpha=250.0, w_gen=0.2)
    clean = LWPR(2, 1, **kw)
    clean.partial_fit(X, y)
    plain = LWPR(2, 1, **kw)
    plain.partial_fit(X, yo)
    rob = LWPR(2, 1, robust=5.0, **kw)
    rob.partial_fit(X, yo)
    mse = {k: float(np.mean((v.predict(Xt)[:, 0] - cross(Xt)) ** 2))
           for k, v in (("clean", clean), ("plain", plain), ("robust", rob))}
    assert plain.num_rfs[0] > 1.5 * clean.num_rfs[0]  # the failure the robust mode exists for
    assert rob.num_rfs[0] <= clean.num_rfs[0] + 5
    assert mse["robust"] < 1.2 * mse["clean"] + 1e-4
    yo[500::1000] = 1e80
    m = LWPR(2, 1, **kw)
    with pytest.raises(ValueError, match="too large"):
        m.partial_fit(X, yo)
    assert m.n_data == 0
    refused = 0
    for xi, yi in zip(X, yo, strict=True):
        try:
            m.update(xi, yi)
        except ValueError:
            refused += 1
    assert refused == 8 and all(np.isfinite(a).all() for a in m._state().values())


def test_robust_mode_fit_uses_a_robust_scale_and_rlwpr_recovers():
    rng = np.random.default_rng(1)
    t = np.arange(6000) * 0.01
    X = np.c_[np.sin(t), np.cos(0.7 * t)]
    y = np.sin(t) * np.cos(0.7 * t) + 0.01 * rng.normal(size=6000)
    yo = y.copy()
    yo[500::1000] = 1e6
    kw = dict(init_D=50.0, init_alpha=250.0, w_gen=0.2)
    err = {}
    for name, rb, target in (("clean", None, y), ("plain", None, yo), ("robust", 5.0, yo)):
        m = RLWPR(2, 1, robust=rb, **kw)
        p = m.learn_sequence(X, target)[:, 0]
        err[name] = float(np.median(np.abs(p[3000:] - y[3000:])))
    assert err["robust"] < 1.5 * err["clean"] + 1e-3
    m = LWPR(2, 1, robust=3.0)
    m.fit(X, yo, epochs=1)
    assert m.norm_out[0] < 1.0  # median absolute deviation, not the outliers' std (~3e4)


def test_rules_with_tiny_widths_are_refused():
    from rlwpr.fuzzy import from_fis, from_rules

    m = _trained(LWPR, n=500)
    text = m.to_fis()
    # the first membership's sigma replaced by 1e-160
    i = text.index("'gaussmf',[") + len("'gaussmf',[")
    j = text.index(" ", i)
    bad = text[:i] + "1e-160" + text[j:]
    with pytest.raises(ValueError, match="sigma must be >= 1e-150"):
        from_fis(bad)
    rules = {"centre": [[0.0, 0.0]], "sigma": [[1e-12, 1.0]], "slope": [[0.0, 0.0]],
             "intercept": [0.0]}
    with pytest.raises(ValueError, match="narrower than"):
        from_rules(rules, strength=10.0, norm_in=[1.0, 1.0])
    snap = state_snapshot(m)
    params = m.params
    with pytest.raises(ValueError, match="narrower"):
        from_rules(rules, strength=10.0, model=m)
    assert_same_state(snap, state_snapshot(m))
    assert m.params == params


# ==================== 3. atomic saves
def _tmp_files(folder):
    return [f for f in os.listdir(folder) if f.endswith(".tmp")]


def test_interrupted_save_keeps_the_old_file_and_leaves_no_temp(tmp_path, monkeypatch):
    path = tmp_path / "m.npz"
    old = _trained(LWPR, n=300)
    old.save(path)
    ref = path.read_bytes()
    new = _trained(LWPR, n=1500)
    real = np.savez_compressed

    def interrupted(fh, **arrays):
        fh.write(b"PK\x03\x04 partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", interrupted)
    with pytest.raises(KeyboardInterrupt):
        new.save(path)
    monkeypatch.setattr(np, "savez_compressed", real)
    assert path.read_bytes() == ref
    assert _tmp_files(tmp_path) == []
    _count("Ctrl-C during save", "loaded")
    with pytest.raises(IsADirectoryError):
        new.save(tmp_path)


def test_concurrent_writers_leave_one_complete_file(tmp_path):
    path = tmp_path / "same.npz"
    models = [_trained(LWPR, n=300 * (i + 1)) for i in range(4)]
    counts = {m.num_rfs[0] for m in models}

    def f(m):
        def g():
            for _ in range(5):
                m.save(path)
        return g

    _run_threads([f(m) for m in models])
    assert load(path).num_rfs[0] in counts
    assert _tmp_files(tmp_path) == []
    _count("concurrent writers (threads, processes)", "loaded")
    # concurrent processes
    code = textwrap.dedent(f"""
        import sys, numpy as np
        from rlwpr import LWPR
        m = LWPR(2, 1, w_gen=0.2, init_D=50.0)
        rng = np.random.default_rng(int(sys.argv[1]))
        m.partial_fit(rng.uniform(-1, 1, (400, 2)), rng.uniform(size=400))
        for _ in range(5):
            m.save({str(path)!r})
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    ps = [subprocess.Popen([sys.executable, "-c", code, str(i)], env=env) for i in range(4)]
    assert all(p.wait(timeout=300) == 0 for p in ps)
    load(path)
    assert _tmp_files(tmp_path) == []
    _count("concurrent writers (threads, processes)", "loaded")


_SAVER = """
import sys, numpy as np
from rlwpr import LWPR
m = LWPR(6, 2, w_gen=0.3, init_D=2.0)
rng = np.random.default_rng(0)
m.partial_fit(rng.uniform(-1, 1, (3000, 6)), rng.uniform(size=(3000, 2)))
print("ready", flush=True)
while True:
    m.save(sys.argv[1])
"""


def _kill_during_saves(tmp_path, rounds):
    path = tmp_path / "model.npz"
    _trained(LWPR, n=200).save(path)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    rng = np.random.default_rng(0)
    for _ in range(rounds):
        p = subprocess.Popen([sys.executable, "-c", _SAVER, str(path)], env=env,
                             stdout=subprocess.PIPE, text=True)
        assert p.stdout.readline().strip() == "ready"
        time.sleep(float(rng.uniform(0.0, 0.3)))
        p.send_signal(signal.SIGKILL)
        p.wait()
        p.stdout.close()
        m = load(path)  # always a complete model: the old one or a new one
        _count("kill -9 during save", "loaded")
        assert m.n_in in (2, 6)
    _trained(LWPR, n=200).save(path)  # the next save removes the killed writers' temps
    assert _tmp_files(tmp_path) == []


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="POSIX only")
def test_kill_9_during_save_never_loses_the_model(tmp_path):
    _kill_during_saves(tmp_path, 3)


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="POSIX only")
def test_kill_9_during_save_never_loses_the_model_long(tmp_path):
    _kill_during_saves(tmp_path, 30)


def test_dataset_save_is_atomic(tmp_path, monkeypatch):
    from rlwpr import datasets as dsm

    atomic_write(tmp_path / "d.npz", lambda f: f.write(b"old"))
    calls = []

    def boom(f, **kw):
        calls.append(1)
        f.write(b"partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", boom)

    class _DS:
        def __init__(self):
            self.data = {"t": np.zeros(3)}

        def header(self):
            return {}

    with pytest.raises(KeyboardInterrupt):
        dsm.save_dataset(tmp_path / "d.npz", _DS())
    assert calls and (tmp_path / "d.npz").read_bytes() == b"old"
    assert _tmp_files(tmp_path) == []


# ==================== 4. hostile files
def _rewrite(src, dst, **replace):
    with np.load(src, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(replace)
    np.savez_compressed(dst, **arrays)


def _header(path):
    with np.load(path, allow_pickle=False) as z:
        return json.loads(str(z["header"]))


def _load_in_thread(path, timeout=10.0):
    out = {}

    def f():
        try:
            out["model"] = load(path)
        except BaseException as exc:
            out["exc"] = exc

    t = threading.Thread(target=f, daemon=True)
    t.start()
    t.join(timeout)
    assert not t.is_alive(), "load blocked"
    return out


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX only")
def test_fifo_and_directory_are_refused_without_blocking(tmp_path):
    fifo = tmp_path / "model.npz"
    os.mkfifo(fifo)
    out = _load_in_thread(fifo)
    assert isinstance(out.get("exc"), ValueError) and "FIFO" in str(out["exc"])
    out = _load_in_thread(tmp_path)
    assert isinstance(out.get("exc"), ValueError) and "directory" in str(out["exc"])
    from rlwpr.datasets import load_dataset

    done = {}

    def read():
        try:
            load_dataset(fifo)
        except ValueError as exc:
            done["exc"] = exc

    t = threading.Thread(target=read, daemon=True)
    t.start()
    t.join(10.0)
    assert not t.is_alive() and "FIFO" in str(done.get("exc"))
    with pytest.raises(FileNotFoundError):
        load(tmp_path / "missing.npz")


def test_zip_bomb_and_huge_headers_are_refused_before_allocating(tmp_path):
    good = tmp_path / "good.npz"
    m = _trained(LWPR, n=300)
    m.save(good)
    h = _header(good)
    with np.load(good) as z:
        F, G = z["F"], z["G"]
    # 1) F declares 2e6 RFs of zeros: a ~2 MB file that would decompress to ~1 GB
    k = 2_000_000
    bomb = tmp_path / "bomb.npz"
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False,
                                               "shape": (1, k, F.shape[2])})
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as zf:
        with np.load(good) as z:
            for name in ("header", "G", "S", "prm", "lay"):
                b = io.BytesIO()
                np.lib.format.write_array(b, z[name])
                zf.writestr(name + ".npy", b.getvalue())
        with zf.open("F.npy", "w", force_zip64=True) as fh:
            fh.write(buf.getvalue())
            row = bytes(8 * F.shape[2] * 1000)
            for _ in range(k // 1000):
                fh.write(row)
    assert bomb.stat().st_size < 5_000_000
    t = time.perf_counter()
    with pytest.raises(ValueError, match="allowed"):
        load(bomb)
    assert time.perf_counter() - t < 5.0
    # 2) a header declaring n_in = 4000 (the model alone would need ~18 GB)
    _rewrite(good, tmp_path / "wide.npz", header=np.array(json.dumps({**h, "n_in": 4000})))
    t = time.perf_counter()
    with pytest.raises(ValueError, match=r"unexpected shapes|needs"):
        load(tmp_path / "wide.npz")
    assert time.perf_counter() - t < 2.0
    # 3) bzip2 members (unbounded expansion ratio) and encrypted-looking members
    with zipfile.ZipFile(tmp_path / "bz.npz", "w", zipfile.ZIP_BZIP2) as zf:
        zf.writestr("header.npy", b"x" * 100)
    with pytest.raises(ValueError, match="compression method"):
        load(tmp_path / "bz.npz")
    # 4) an explicit budget
    with pytest.raises(ValueError, match="allowed"):
        load(good, max_bytes=1000)
    assert load(good, max_bytes=10 ** 9).num_rfs == m.num_rfs
    del G


def test_inconsistent_state_is_refused(tmp_path):
    good = tmp_path / "good.npz"
    m = _trained(LWPR, n=600)
    m.save(good)
    with np.load(good) as z:
        arr = {k: z[k].copy() for k in z.files}
    n = 2
    od, om = int(m._lay[L.L_DD]), int(m._lay[L.L_MM])
    cases = []
    prm = arr["prm"].copy()
    prm[:] = 0.0
    cases.append(({"prm": prm}, "parameter vector|must be positive"))
    prm = arr["prm"].copy()
    prm[L.P_W_GEN] = 0.9
    cases.append(({"prm": prm}, "differs from the header"))
    F = arr["F"].copy()
    F[0, 0, od] = -3.0
    cases.append(({"F": F}, "not MᵀM|negative"))
    F = arr["F"].copy()
    F[0, 1, om] *= -2.0
    F[0, 1, od] = F[0, 1, om] ** 2
    cases.append(({"F": F}, "match G"))
    F = arr["F"].copy()
    F[0, 0, L.F_NREG] = 7.0
    cases.append(({"F": F}, "projections"))
    S = arr["S"].copy()
    S[0, L.S_NUM_RFS] -= 0.5
    cases.append(({"S": S}, "RF counts"))
    S = arr["S"].copy()
    S[0, L.S_N_UPDATES] = -1
    cases.append(({"S": S}, "counters"))
    for rep, msg in cases:
        _rewrite(good, tmp_path / "bad.npz", **rep)
        with pytest.raises(ValueError, match=msg):
            load(tmp_path / "bad.npz")
        _count("crafted state", "error")
    del n


def test_crafted_headers_give_value_errors(tmp_path):
    good = tmp_path / "good.npz"
    _trained(RLWPR, n=300).save(good)
    h = _header(good)
    deep = "[" * 100000 + "]" * 100000
    headers = [deep, "null", "[]", json.dumps({**h, "n_in": True}),
               json.dumps({**h, "n_in": -1}), json.dumps({**h, "n_in": 10 ** 30}),
               json.dumps({**h, "params": []}), json.dumps({**h, "params": {"order": "x"}}),
               json.dumps({**h, "params": {**h["params"], "order": 10 ** 9}}),
               json.dumps({**h, "norm_auto": []}), json.dumps({**h, "norm_auto": [1, 2, 3]}),
               json.dumps({**h, "class": ["LWPR"]}), json.dumps({**h, "format_version": 1.5}),
               json.dumps({**h, "params": {**h["params"], "lookup": "neighbours",
                                           "max_neighbours": 10 ** 9}}),
               json.dumps({**h, "format": "rlwpr-dataset"})]
    for text in headers:
        _rewrite(good, tmp_path / "bad.npz", header=np.array(text))
        with pytest.raises(ValueError):
            load(tmp_path / "bad.npz")
        _count("crafted header", "error")
    for arr in (np.array(b"bytes"), np.zeros(3), np.array([h], dtype=object)):
        b = io.BytesIO()
        with zipfile.ZipFile(b, "w") as zf:
            a = io.BytesIO()
            np.lib.format.write_array(a, arr, allow_pickle=True)
            zf.writestr("header.npy", a.getvalue())
        (tmp_path / "odd.npz").write_bytes(b.getvalue())
        with pytest.raises(ValueError):
            load(tmp_path / "odd.npz")
        _count("crafted header", "error")


def _fuzz(tmp_path, raw, rng, cases, mode, name):
    bad = tmp_path / "fuzz.npz"
    for _ in range(cases):
        b = bytearray(raw)
        if mode == "flip":
            for _ in range(int(rng.integers(1, 4))):
                i = int(rng.integers(len(b)))
                b[i] ^= 1 << int(rng.integers(8))
        elif mode == "replace":
            i = int(rng.integers(len(b)))
            n = int(rng.integers(1, 9))
            b[i:i + n] = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        else:  # truncate
            b = b[:int(rng.integers(len(b)))]
        bad.write_bytes(bytes(b))
        try:
            m = load(bad)
        except ValueError:
            _count(name, "error")
            continue
        except BaseException:
            _count(name, "lost")
            raise
        # it loaded: it must be a valid, working model
        p = m.predict_one(np.zeros(m.n_in), advance=False) if isinstance(m, RLWPR) \
            else m.predict(np.zeros(m.n_in))
        ok = np.isfinite(p).all()
        m.update(np.full(m.n_in, 0.1), np.zeros(m.n_out))
        ok = ok and all(np.isfinite(a).all() for a in m._state().values())
        _count(name, "loaded" if ok else "lost")
        assert ok


@pytest.mark.parametrize("cls", [LWPR, RLWPR])
def test_fuzzed_model_files_load_or_raise_value_error(tmp_path, cls):
    path = tmp_path / "m.npz"
    _trained(cls, n=400).save(path)
    raw = path.read_bytes()
    rng = np.random.default_rng(0)
    _fuzz(tmp_path, raw, rng, 150, "flip", f"bit flips {cls.__name__}")
    _fuzz(tmp_path, raw, rng, 300, "replace", f"byte replacements {cls.__name__}")
    _fuzz(tmp_path, raw, rng, 50, "truncate", f"truncations {cls.__name__}")
    # the uncompressed form of the same file: flips hit the numbers themselves
    with np.load(path) as z:
        np.savez(tmp_path / "plain.npz", **{k: z[k] for k in z.files})
    raw = (tmp_path / "plain.npz").read_bytes()
    _fuzz(tmp_path, raw, rng, 300, "replace", f"byte replacements, stored {cls.__name__}")


@pytest.mark.slow
def test_fuzzed_model_files_long(tmp_path):
    path = tmp_path / "m.npz"
    _trained(RFWR, n=1000, lookup="neighbours").save(path)
    raw = path.read_bytes()
    rng = np.random.default_rng(1)
    _fuzz(tmp_path, raw, rng, 2000, "flip", "bit flips (long)")
    _fuzz(tmp_path, raw, rng, 5000, "replace", "byte replacements (long)")


def test_fuzzed_dataset_files_raise_value_error(tmp_path):
    from rlwpr.datasets import load_dataset

    with zipfile.ZipFile(tmp_path / "x.npz", "w") as zf:
        zf.writestr("header.npy", b"\x93NUMPY\x01\x00" + b"{" * 200)
    with pytest.raises(ValueError):
        load_dataset(tmp_path / "x.npz")
    model = tmp_path / "m.npz"
    _trained(LWPR, n=200).save(model)
    with pytest.raises(ValueError, match="model file"):
        load_dataset(model)


def test_npz_reader_checks_header_against_member_size(tmp_path):
    b = io.BytesIO()
    np.lib.format.write_array(b, np.arange(10.0))
    raw = b.getvalue().replace(b"(10,)", b"(99,)")  # a header that lies about the size
    with zipfile.ZipFile(tmp_path / "a.npz", "w") as zf:
        zf.writestr("a.npy", raw)  # with a correct CRC
    with NpzReader(tmp_path / "a.npz", "test file") as z, \
            pytest.raises(ValueError, match="does not match"):
        z.read("a", np.float64, (None,))


# ==================== 5. failing calls change nothing
def test_failing_calls_leave_the_model_as_it_was():
    from rlwpr.fuzzy import from_rules

    m = LWPR(2, 1)
    snap, params = state_snapshot(m), m.params
    X, y = _data(200)
    calls = [
        lambda: m.fit(X, y, seed="abc"),
        lambda: m.fit(X, y, seed=-1),
        lambda: m.fit(X, y, epochs=True),
        lambda: m.set_normalisation(norm_in=[1.0, 2.0], norm_out=[-1.0]),
        lambda: m.set_normalisation(norm_in=[1.0, np.nan]),
        lambda: m.partial_fit(X, np.where(np.arange(200) == 150, 1e40, y)),
    ]
    # rules that fail only for the second output / after the normalisation step
    two = LWPR(2, 2)
    ok_rules = {"centre": [[0.0, 0.0]], "sigma": [[0.5, 0.5]], "slope": [[1.0, 0.0]],
                "intercept": [0.0]}
    bad_rules = {**ok_rules, "sigma": [[0.5, 1e-30]]}
    from rlwpr.fuzzy.seed import _as_rule_bases

    rbs = _as_rule_bases(ok_rules) + _as_rule_bases(bad_rules)
    snap2, params2 = state_snapshot(two), two.params
    for call in calls:
        with pytest.raises((ValueError, TypeError)):
            call()
        assert_same_state(snap, state_snapshot(m))
        assert m.params == params
        _count("failing calls", "error")
    with pytest.raises(ValueError):
        from_rules(rbs, model=two, strength=10.0)
    assert_same_state(snap2, state_snapshot(two))
    assert two.params == params2 and two._norm_auto == (True, True)
    r = RLWPR(2, 1)
    snap3 = state_snapshot(r)
    for call in (lambda: r.fit([(X, y)], seed="abc"), lambda: r.fit([(X, y)], epochs=0),
                 lambda: r.learn_sequence(X, np.full(200, 1e30))):
        with pytest.raises((ValueError, TypeError)):
            call()
        assert_same_state(snap3, state_snapshot(r))
        _count("failing calls", "error")


def test_from_rules_is_linear_in_the_number_of_rules(monkeypatch):
    """intercept_raw was recomputed per rule (quadratic: 1e6 rules > 12 min)."""
    from rlwpr.fuzzy import from_rules
    from rlwpr.fuzzy.rules import RuleBase

    calls = []
    prop = RuleBase.intercept_raw

    def counted(self):
        calls.append(1)
        return prop.fget(self)

    monkeypatch.setattr(RuleBase, "intercept_raw", property(counted))
    K_ = 400
    rng = np.random.default_rng(0)
    rules = {"centre": rng.uniform(-1, 1, (K_, 2)), "sigma": np.full((K_, 2), 0.3),
             "slope": rng.normal(size=(K_, 2)), "intercept": rng.normal(size=K_)}
    net = from_rules(rules, strength=10.0)
    assert net.num_rfs == [K_]
    assert len(calls) <= 3


# ==================== 6-7. controller, simulation
def test_fel_with_pd_average_recovers_after_one_nan_sample():
    from rlwpr.control.fel import FELFeedForward

    m = LWPR(2, 2, init_D=5.0, norm_in=[1.0, 1.0], norm_out=[1.0, 1.0])
    fel = FELFeedForward(m, inputs="q_d", period=0.01, pd_average=True)
    q = np.zeros(2)
    desired = (q, q, q)
    failures = 0
    for k in range(60):
        t = k * 0.001
        tau = np.array([np.nan, 0.0]) if k == 25 else np.array([0.1, -0.1])
        fel.learn(t, tau)
        try:
            fel(t, desired)
        except ValueError:
            failures += 1
    assert failures == 1
    assert fel.n_updates >= 3 and np.isfinite(m.predict(np.zeros(2))).all()


def test_simulation_checks_joint_limits_and_stops_unstable_loops_early():
    pytest.importorskip("pinocchio")
    from rlwpr.robots import puma560
    from rlwpr.sim import Plant, SimulationError, simulate
    from rlwpr.sim.controllers import PDFeedforward

    robot = puma560()
    lo, hi = robot.qlim
    qn = np.array(robot.qn)

    def rest_at(q, t_end=0.5):
        def traj(times):
            times = np.atleast_1d(times)
            return (np.tile(q, (len(times), 1)), np.zeros((len(times), 6)),
                    np.zeros((len(times), 6)))
        traj.t_end = t_end
        return traj

    ctl = PDFeedforward(robot, np.full(6, 100.0), np.full(6, 20.0))
    q0 = qn.copy()
    q0[2] = hi[2] + 0.1
    with pytest.raises(ValueError, match="joint 3"):
        simulate(Plant(robot), ctl, rest_at(qn), q0=q0)
    qd = qn.copy()
    qd[1] = lo[1] - 0.2
    with pytest.raises(SimulationError, match=r"joint 2 .* at t=0\.000"):
        simulate(Plant(robot), ctl, rest_at(qd), q0=qn)
    # a loop with a large positive-feedback gain: caught by max_speed within milliseconds
    with pytest.raises(SimulationError, match="unstable") as exc:
        simulate(Plant(robot), lambda t, s, d: 2000.0 * s[1] + 50.0, rest_at(qn, 2.0),
                 joint_limits="ignore")
    t_hit = float(str(exc.value).split("t=")[1].split(" ")[0])
    assert t_hit < 0.5
