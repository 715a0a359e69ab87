"""The second fault campaign (docs/robustness.md): what it broke, one test per item.

Each test failed on rlwpr 0.2.0 as released and passes now. Cases that would need a
lot of memory run in a child process under a memory cap (``RLIMIT_AS``), never by
allocating on the machine running the tests; cases that could hang run in a child
with a timeout.
"""

from __future__ import annotations

import copyreg
import gzip
import json
import os
import pickle
import stat
import struct
import subprocess
import sys
import textwrap
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

import rlwpr
from conftest import needs_sigint
from rlwpr import LWPR, RFWR, RLWPR, SSGPR, load, lwpr_c

V1 = Path(__file__).parent / "data" / "format-v1"
SRC = str(Path(rlwpr.__file__).parent.parent)


def _data(n=600, seed=0, d=2):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, d))
    return X, np.sin(3 * X[:, 0]) + X[:, 1] ** 2


def _trained(cls=LWPR, n=600, **kw):
    X, y = _data(n)
    if cls is RLWPR:  # learn from the first sample (no held-back norm estimation)
        kw.setdefault("norm_warmup", 0)
    m = cls(2, 1, **kw)
    if cls is RLWPR:
        for i in range(n):
            m.update(X[i], y[i])
        m.end_warmup()  # fewer samples than norm_warmup: estimate the norms and learn them
    else:
        m.fit(X, y, seed=0)
    return m


def _child(code: str, timeout: float = 120.0, mem_mb: int | None = None,
           env: dict | None = None) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter (this worktree's rlwpr), optionally with its
    address space capped at ``mem_mb`` MB above what it has after importing rlwpr."""
    pre = "import resource, rlwpr, numpy as np\n"
    if mem_mb is not None:
        pre += textwrap.dedent(f"""
            def _vm():
                with open('/proc/self/status') as fh:
                    for line in fh:
                        if line.startswith('VmSize:'):
                            return int(line.split()[1]) * 1024
            _cap = _vm() + {mem_mb} * 2 ** 20
            resource.setrlimit(resource.RLIMIT_AS, (_cap, _cap))
        """)
    e = {**os.environ, "PYTHONPATH": SRC, "NUMBA_NUM_THREADS": "1",
         "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", **(env or {})}
    return subprocess.run([sys.executable, "-c", pre + textwrap.dedent(code)],
                          capture_output=True, text=True, timeout=timeout, env=e)


# ============================================================== crash / hang
class _OldPickle:
    """Pickles as an object of ``cls`` with the given ``__dict__``: what unpickling a
    model pickled by an earlier version hands to ``__setstate__``."""

    def __init__(self, cls, state):
        self.cls, self.state = cls, state

    def __reduce_ex__(self, protocol):
        return (copyreg._reconstructor, (self.cls, object, None), self.state)


def _v1_state(name):
    """The ``__dict__`` a model of rlwpr 0.1.0 had (rebuilt from its file in
    tests/data/format-v1: the same arrays, grown to a capacity as 0.1.0 grew them;
    0.1.0's pickles held exactly these attributes, without a version)."""
    z = np.load(V1 / f"{name}.npz")
    h = json.loads(str(z["header"]))
    k, cap = z["F"].shape[1], 64
    F = np.zeros((h["n_out"], cap, z["F"].shape[2]))
    G = np.zeros((h["n_out"], cap, z["G"].shape[2]))
    F[:, :k], G[:, :k] = z["F"], z["G"]
    st = {"n_in": h["n_in"], "n_out": h["n_out"], "_params": h["params"], "_prm": z["prm"],
          "_norm_auto": tuple(h.get("norm_auto", [False, False])), "_lay": z["lay"],
          "_ws": np.zeros(200), "_F": F, "_G": G, "_S": z["S"], "_out": np.zeros(2),
          "_conf": np.zeros(2)}
    if name == "rlwpr":
        st.update(_m=1, _LM=0)
    return st


def test_pickles_of_0_1_convert_or_are_refused():
    """0.2.0: an RLWPR of 0.1.0 crashed the interpreter on predict_one (SIGSEGV), an LWPR
    or RFWR raised AttributeError '_LW'. Now converted as their files are, or refused."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (400, 2))
    expected = np.load(V1 / "predictions.npz")
    for name, cls in (("lwpr", LWPR), ("rfwr", RFWR)):
        m = pickle.loads(pickle.dumps(_OldPickle(cls, _v1_state(name))))
        assert type(m) is cls
        np.testing.assert_array_equal(m.predict(X[:50]), expected[name])
        m.update(X[0], [0.0, 0.0])  # learns, and pickles again in this version's form
        m2 = pickle.loads(pickle.dumps(m))
        np.testing.assert_array_equal(m2.predict(X[:50]), m.predict(X[:50]))
    with pytest.raises(ValueError, match=r"rlwpr 0\.1.*retrain"):
        pickle.loads(pickle.dumps(_OldPickle(RLWPR, _v1_state("rlwpr"))))
    # a pickle of an unknown layout is refused, not run
    st = _v1_state("lwpr")
    st["_lay"] = st["_lay"][:40]
    with pytest.raises(ValueError, match="layout of 40 entries"):
        pickle.loads(pickle.dumps(_OldPickle(LWPR, st)))


def test_fork_while_another_thread_updates_does_not_deadlock():
    """0.2.0: the child of os.fork() (or of a fork-context multiprocessing.Process) taken
    while a thread updated deadlocked on the model's lock (7/8 LWPR, 8/8 RLWPR runs)."""
    r = _child("""
        import os, threading, time, multiprocessing as mp
        from rlwpr import LWPR, RFWR, RLWPR
        X = np.random.default_rng(0).uniform(-1, 1, (500, 2)); y = np.sin(3 * X[:, 0])

        def child_work(m):
            m.update(X[0], y[0])
            m.predict_one(X[0], advance=False) if isinstance(m, RLWPR) else m.predict(X[0])

        def wait(pid):
            t0 = time.time()
            while time.time() - t0 < 20:
                p, st = os.waitpid(pid, os.WNOHANG)
                if p:
                    return os.waitstatus_to_exitcode(st) == 0
                time.sleep(0.005)
            os.kill(pid, 9); os.waitpid(pid, 0)
            return False

        res = {}
        for cls in (LWPR, RFWR, RLWPR):
            m = cls(2, 1)
            for i in range(200):
                m.update(X[i], y[i])
            stop = []
            def loop():
                i = 0
                while not stop:
                    m.update(X[i % 500], y[i % 500]); i += 1
            t = threading.Thread(target=loop); t.start()
            ok = 0
            for r in range(6):
                time.sleep(0.003)
                pid = os.fork()
                if pid == 0:
                    child_work(m); os._exit(0)
                ok += wait(pid)
            ctx = mp.get_context("fork")
            for r in range(2):
                p = ctx.Process(target=child_work, args=(m,)); p.start(); p.join(20)
                ok += p.exitcode == 0
                if p.is_alive():
                    p.kill()
            stop.append(1); t.join()
            res[cls.__name__] = ok
        print(res)
    """, timeout=240)
    assert r.returncode == 0, r.stderr[-2000:]
    res = eval(r.stdout.strip().splitlines()[-1])
    _tally("fork while updating (children finishing)", 24, 0, sum(res.values()),
           24 - sum(res.values()))
    assert res == {"LWPR": 8, "RFWR": 8, "RLWPR": 8}



def test_fork_after_a_parallel_batch_prediction_the_child_predicts_one():
    """0.3.0: large batches ran numba's parallel kernel; with its OpenMP layer a forked
    child (a multiprocessing worker, say) of a process that had predicted one was killed
    as soon as it predicted a large batch itself ("Terminating: fork() called from a
    process already using GNU OpenMP", exit -15). Python threads now split the rows: the
    parent's threaded batch equals the row-by-row one, and the child's too."""
    r = _child("""
        import os, time, numba
        from rlwpr import LWPR
        from rlwpr import network
        X = np.random.default_rng(0).uniform(-1, 1, (6000, 2)); y = np.sin(3 * X[:, 0])
        m = LWPR(2, 1); m.fit(X[:800], y[:800])
        assert numba.get_num_threads() >= 2 and len(X) >= 2 * network.ROWS_PER_THREAD
        numba.set_num_threads(1)
        one = m.predict(X)
        numba.set_num_threads(2)
        two = m.predict(X)
        rows = np.array([m.predict(x) for x in X[:50]])
        pid = os.fork()
        if pid == 0:
            os._exit(0 if np.array_equal(m.predict(X), one) else 3)
        t0 = time.time()
        while time.time() - t0 < 60:
            p, st = os.waitpid(pid, os.WNOHANG)
            if p:
                break
            time.sleep(0.01)
        else:
            os.kill(pid, 9); os.waitpid(pid, 0); st = None
        print(np.array_equal(one, two), np.array_equal(rows, one[:50]),
              os.waitstatus_to_exitcode(st) if st is not None else "timeout")
    """, timeout=300, env={"NUMBA_NUM_THREADS": "2"})
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split()[-3:] == ["True", "True", "0"], (r.stdout, r.stderr[-2000:])

# ============================================================== consistency of saves
@pytest.mark.parametrize("fmt", ["lwpr-binary", "lwpr-xml"])
def test_c_format_save_writes_one_state_while_another_thread_updates(fmt, tmp_path,
                                                                     monkeypatch):
    """0.2.0: the record of a C-format save held views of the RF arrays, formatted after
    the lock was released: an update in between wrote a mix of two states (8/14 XML
    saves). Made deterministic here: an update runs between the snapshot and the
    formatting."""
    m = _trained()
    clean = tmp_path / "clean"
    m.save(clean, format=fmt)
    X, y = _data(50, seed=5)
    name = "format_binary" if fmt == "lwpr-binary" else "format_xml"
    real = getattr(lwpr_c, name)

    def update_then_format(cm):
        for i in range(50):  # the other thread's updates, after the lock was released
            m.update(X[i], y[i])
        return real(cm)

    monkeypatch.setattr(lwpr_c, name, update_then_format)
    m.save(tmp_path / "raced", format=fmt)
    assert (tmp_path / "raced").read_bytes() == clean.read_bytes()


def test_xml_models_save_to_every_format_and_load_again(tmp_path):
    """0.2.0: load(xml).save(npz) wrote files load refused (init_M checked against
    init_D at 1e-12 while XML keeps 7 digits; SSs2 written as 0.000000): 12/63."""
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (300, 3))
    y = np.sin(X[:, 0]) * X[:, 1]
    failed = 0
    for i in range(8):
        if i % 2:
            A = rng.normal(size=(3, 3))
            kw = {"init_D": A @ A.T + 3 * np.eye(3), "diag_only": False}
        else:
            kw = {"init_D": rng.uniform(1, 60, 3).tolist()}
        m = LWPR(3, 1, **kw)
        m.fit(X, y, seed=0)
        m.save(tmp_path / "a.xml", format="lwpr-xml")
        m2 = load(tmp_path / "a.xml")
        for fmt in ("npz", "lwpr-binary", "lwpr-xml"):
            m2.save(tmp_path / "b", format=fmt)
            try:
                m3 = load(tmp_path / "b")
            except ValueError:
                failed += 1
                continue
            np.testing.assert_allclose(m3.predict(X[:20]), m2.predict(X[:20]), atol=1e-4)
    _tally("XML round trips (npz, binary, XML)", 24, 0, 24 - failed, failed)
    assert failed == 0


def test_init_D_beyond_the_metric_bound_is_refused_at_construction():
    """0.2.0: init_D=1e21 trained and saved a file that did not load (√init_D > M_MAX)."""
    for cls in (LWPR, RFWR, RLWPR):
        with pytest.raises(ValueError, match="init_D must be at most 1e"):
            cls(2, 1, init_D=1e21)
    LWPR(2, 1, init_D=1e20)  # the bound itself is allowed


def test_negative_n_pruned_in_xml_is_refused(tmp_path):
    m = _trained()
    m.save(tmp_path / "a.xml", format="lwpr-xml")
    text = (tmp_path / "a.xml").read_text()
    i = text.index("<integer name='n_pruned'>")
    j = text.index("</integer>", i)
    (tmp_path / "b.xml").write_text(text[:i] + "<integer name='n_pruned'> -3 " + text[j:])
    with pytest.raises(ValueError, match="n_pruned=-3"):
        load(tmp_path / "b.xml")


# ============================================================== bounded memory and time
def _ssgpr_bomb(path, n_features=20000, n_out=3):
    """A 2 kB SSGPR file whose header declares n_features features and n_out outputs
    with shared length-scales; its arrays are tiny except Om (zeros, compressed)."""
    g = SSGPR(1, n_out, n_features=4)
    g.save(path)
    z = np.load(path)
    h = json.loads(str(z["header"]))
    h["params"]["n_features"] = n_features
    arrays = {k: z[k] for k in z.files if k != "header"}
    arrays["Om"] = np.zeros((1, n_features, 1))
    arrays["W"] = np.zeros((1, 8, n_out))
    np.savez_compressed(path, header=np.array(json.dumps(h)), **arrays)


def test_ssgpr_file_declaring_huge_sizes_is_refused_before_building(tmp_path):
    """0.2.0: a 2 kB file declaring n_features=20000 built the model from the header first
    (128 s, 18.8 GB) before refusing its shapes. In a child capped at 400 MB."""
    path = tmp_path / "bomb.npz"
    _ssgpr_bomb(path)
    assert path.stat().st_size < 5000
    r = _child(f"""
        import time
        t0 = time.perf_counter()
        try:
            rlwpr.load({str(path)!r})
        except ValueError as exc:
            print("ValueError", exc)
        print("seconds", time.perf_counter() - t0)
    """, mem_mb=400, timeout=60)
    assert "ValueError" in r.stdout and "do not match its arrays" in r.stdout, r.stderr[-800:]
    assert float(r.stdout.split("seconds")[1]) < 5.0


#: hostile loads measured in capped children: name -> (seconds, peak MB above baseline)
LOADS: dict[str, tuple[float, float]] = {}
#: cases of the round: name -> [tried, clear errors, valid results, crashes/hangs/lost]
ROUND: dict[str, list[int]] = {}


def _tally(name: str, tried: int, errors: int, valid: int, bad: int = 0) -> None:
    c = ROUND.setdefault(name, [0, 0, 0, 0])
    for i, v in enumerate((tried, errors, valid, bad)):
        c[i] += v


@pytest.fixture(scope="module", autouse=True)
def _report_round():
    yield
    if LOADS:
        print("\nhostile files (seconds, peak MB above the baseline after import):")
        for k, (dt, peak) in LOADS.items():
            print(f"  {k}: {dt:.2f} s, {peak:.0f} MB")
        print(f"  worst: {max(v[0] for v in LOADS.values()):.2f} s, "
              f"{max(v[1] for v in LOADS.values()):.0f} MB")
    if ROUND:
        print("round 2 cases (tried, clear errors, valid results, crash/hang/lost):")
        for k, v in ROUND.items():
            print(f"  {k}: {v}")
        print("  total:", [sum(v[i] for v in ROUND.values()) for i in range(4)])


def _peak_child(code, mem_mb=600, timeout=60):
    """Run ``code`` (which sets ``msg``) in a capped child; returns (msg, seconds, peak MB
    of resident memory above the baseline after importing rlwpr)."""
    r = _child(f"""
        import time

        def _status(key):
            with open('/proc/self/status') as fh:
                for line in fh:
                    if line.startswith(key):
                        return int(line.split()[1])  # kB

        try:  # reset the peak resident size (Linux >= 4.0), so that it counts from here
            with open('/proc/self/clear_refs', 'w') as fh:
                fh.write('5')
        except OSError:
            pass
        base = _status('VmRSS:')
        t0 = time.perf_counter()
        try:
{textwrap.indent(textwrap.dedent(code), ' ' * 12)}
            msg = "loaded"
        except ValueError as exc:
            msg = "ValueError " + str(exc)
        except MemoryError as exc:
            msg = "MemoryError " + str(exc)
        dt = time.perf_counter() - t0
        peak = (_status('VmHWM:') - base) / 1024
        print(repr(msg)); print(dt); print(peak)
    """, mem_mb=mem_mb, timeout=timeout)
    assert r.returncode == 0, r.stderr[-1500:]
    msg, dt, peak = r.stdout.strip().splitlines()[-3:]
    name = os.environ.get("PYTEST_CURRENT_TEST", "?").split("::")[-1].split(" ")[0]
    LOADS[f"{name} #{sum(k.startswith(name) for k in LOADS)}"] = (float(dt), float(peak))
    return eval(msg), float(dt), float(peak)


def test_xml_flood_of_elements_is_refused_while_parsing(tmp_path):
    """0.2.0: 16 MB of <a/> built a 1.2 GB tree (24 s) before any check. Here 4 MB."""
    path = tmp_path / "flood.xml"
    path.write_bytes(b"<?xml version='1.0'?><LWPR nIn='2' nOut='1'>" + b"<a/>" * (1 << 20)
                     + b"</LWPR>")
    msg, dt, peak = _peak_child(f"rlwpr.load({str(path)!r})", mem_mb=300)
    assert msg.startswith("ValueError") and "unexpected <a>" in msg
    assert dt < 5 and peak < 100


def test_xml_field_with_millions_of_tokens_is_refused_while_parsing(tmp_path):
    """0.2.0: a 70 kB gzip with 21 M tokens in one vector took 1.8 GB (the token list was
    built before the count was checked). Here a gzip of 8 M tokens, capped at 400 MB."""
    body = b"0 " * (8 << 20)
    path = tmp_path / "tokens.xml.gz"
    path.write_bytes(gzip.compress(b"<?xml version='1.0'?><LWPR nIn='2' nOut='1'>"
                                   b"<vector name='mean_x' length='2'>" + body
                                   + b"</vector></LWPR>", compresslevel=9))
    assert path.stat().st_size < 100_000
    msg, dt, peak = _peak_child(f"rlwpr.load({str(path)!r})", mem_mb=400)
    assert msg.startswith("ValueError") and "longer than any value" in msg
    assert dt < 5 and peak < 150


def _compressed_zeros(path, head, nbytes, level=9):
    """A gzip file of ``head`` + ``nbytes`` zero bytes, compressed in chunks (the zeros
    are never held in memory)."""
    c = zlib.compressobj(level, zlib.DEFLATED, 16 + zlib.MAX_WBITS)
    zero = bytes(1 << 20)
    with open(path, "wb") as fh:
        fh.write(c.compress(head))
        for _ in range(nbytes >> 20):
            fh.write(c.compress(zero))
        fh.write(c.flush())


def test_gzip_inflation_stops_at_max_bytes(tmp_path):
    """0.2.0 ignored max_bytes for C files: a gzip inflated to 100 × its size whatever the
    caller asked (14.6 MB → 1.4 GB before refusal)."""
    path = tmp_path / "bomb.gz"
    _compressed_zeros(path, b"LWPR", 200 << 20)
    msg, dt, peak = _peak_child(f"rlwpr.load({str(path)!r}, max_bytes=16 << 20)", mem_mb=500)
    assert msg.startswith("ValueError") and "more than 16777216 bytes" in msg
    assert dt < 5 and peak < 100


def test_incompressible_gzip_is_not_reserved_up_front(tmp_path):
    """0.2.0 reserved the whole decompression limit (100 × the compressed size) before
    inflating: a 6 MB file starting with the gzip magic needed 600 MB (a 1 GB one:
    MemoryError). Now inflated in chunks; under a 300 MB cap the file is refused."""
    path = tmp_path / "noise.gz"
    rng = np.random.default_rng(0)
    path.write_bytes(gzip.compress(b"LWPR" + rng.bytes(6 << 20), compresslevel=1))
    assert path.stat().st_size > 6 << 20
    msg, dt, _ = _peak_child(f"rlwpr.load({str(path)!r})", mem_mb=300)
    assert msg.startswith("ValueError") and "format version" in msg, msg
    assert dt < 5


def test_sparse_c_binary_file_is_not_read_whole(tmp_path):
    """0.2.0 read a C file whole before parsing it: a sparse 2 GB file starting 'LWPR'
    took 30 s and 2 GB. Now mapped and parsed where its sizes say (capped at 300 MB)."""
    path = tmp_path / "sparse.bin"
    with open(path, "wb") as fh:
        fh.write(b"LWPR" + struct.pack("<5i", -1, 1, 1, 0, 0))
        fh.truncate(2 << 30)
    if os.stat(path).st_blocks * 512 > 100 << 20:
        pytest.skip("the file system does not keep sparse files sparse")
    msg, dt, peak = _peak_child(f"rlwpr.load({str(path)!r})", mem_mb=300)
    assert msg.startswith("ValueError"), msg
    assert dt < 5 and peak < 100


@pytest.mark.parametrize("bad", [float("inf"), float("nan"), -1, 0, 1.5, "100", True])
def test_max_bytes_is_validated(bad, tmp_path):
    """0.2.0: int(inf) OverflowError, int(nan) ValueError from deep inside, "100" and
    -1 accepted."""
    m = _trained()
    m.save(tmp_path / "m.npz")
    m.save(tmp_path / "m.bin", format="lwpr-binary")
    for f in ("m.npz", "m.bin"):
        with pytest.raises((TypeError, ValueError), match="max_bytes must be"):
            load(tmp_path / f, max_bytes=bad)


def test_max_bytes_is_honoured_for_c_files(tmp_path):
    m = _trained()
    for fmt in ("lwpr-binary", "lwpr-xml"):
        m.save(tmp_path / "m", format=fmt)
        with pytest.raises(ValueError, match="max_bytes"):
            load(tmp_path / "m", max_bytes=1000)
        load(tmp_path / "m", max_bytes=1 << 30)


# ============================================================== numerics
def test_automatic_normalisation_is_relative_to_the_data_scale():
    """0.2.0 floored the spread at an absolute 1e-12: inputs × 1e-13 gave one RF and
    nMSE 1.00, silently."""
    X, y = _data(2000)
    res = []
    for s in (1.0, 1e-13):
        m = LWPR(2, 1)
        m.fit(X * s, y, seed=0)
        p = m.predict(X[:400] * s).ravel()
        res.append((m.num_rfs[0], np.mean((p - y[:400]) ** 2) / np.var(y[:400])))
    assert res[1][0] == res[0][0] and res[1][1] == pytest.approx(res[0][1], rel=1e-6)
    assert res[1][1] < 0.05


def test_parameters_that_put_nan_into_the_state_are_refused():
    for cls in (LWPR, RFWR, RLWPR):
        for kw in ({"init_lambda": 1e-300}, {"final_lambda": 1e-300}, {"init_lambda": 0.4}):
            with pytest.raises(ValueError, match=r"lambda must be >= 0\.5"):
                cls(2, 1, **kw)
    for kw, match in (({"forgetting": 0.5}, "too small for 400 basis"),
                      ({"forgetting": 1e-300}, "too small"),
                      ({"noise_var": 1e-300}, "noise_var must be finite, in"),
                      ({"signal_var": 1e300}, "signal_var must be finite, in"),
                      ({"noise_var": 1e-20, "signal_var": 1e20}, "noise_var / signal_var")):
        with pytest.raises(ValueError, match=match):
            SSGPR(2, 1, **kw)


def test_the_extremes_still_allowed_stay_finite():
    X, y = _data(1500)
    for kw in ({"init_lambda": 0.5, "final_lambda": 0.5},):
        for cls in (LWPR, RFWR):
            m = cls(2, 1, **kw)
            m.fit(X, y, seed=0)
            assert all(np.isfinite(a).all() for a in m._state().values())
    lam = 1e-16 ** (1 / 80)  # the smallest forgetting allowed with 40 features
    for kw in ({"n_features": 40, "forgetting": lam},
               {"n_features": 40, "noise_var": 1e-16, "signal_var": 1.0},
               {"n_features": 40, "noise_var": 1e100, "signal_var": 1e100}):
        g = SSGPR(2, 1, length_scales=0.5, **kw)
        p = g.partial_fit(X, y)
        assert np.isfinite(p).all() and np.isfinite(g._W).all() and np.isfinite(g._Rp).all()


def _predicts_and_learns(m, X, y):
    """The loader's promise: finite predictions at RF centres and data points, and 4
    updates that are accepted and leave a finite state. Returns what broke, or None."""
    pts = np.vstack([m._G[0, :m.num_rfs[0], :2][:8] * m.norm_in, X[:8]])
    rec = isinstance(m, RLWPR)
    try:
        for x in pts:
            if not np.isfinite(m.predict_one(x, advance=False) if rec else m.predict(x)).all():
                return "predicts inf/NaN"
        for i in range(4):
            m.update(pts[i], y[i])
    except ValueError:
        return "refuses an update"
    if not all(np.isfinite(a).all() for a in m._state().values()):
        return "NaN after 4 updates"
    return None


@pytest.mark.parametrize("cls", [LWPR, RFWR, RLWPR])
def test_mutated_files_load_into_a_model_that_learns_or_are_refused(cls, tmp_path):
    """0.2.0: 185 of 2,345 mutated files that loaded predicted ±inf, reached NaN within 4
    updates or refused every update (an F entry of 1e300 or 1e-310, norm_in ≈ 1e-320).
    Here 80 single-value mutations per class with such values: each one refused or a
    model that predicts and learns."""
    X, y = _data()
    m = _trained(cls)
    m.save(tmp_path / "base.npz")
    z = dict(np.load(tmp_path / "base.npz"))
    rng = np.random.default_rng(7)
    broken, refused = [], 0
    for trial in range(80):
        zz = {k: v.copy() for k, v in z.items()}
        val = [1e300, -1e300, 1e-310, -1e-310, 1e200, 0.0, 1e-300, 1e-320][trial % 8]
        name = ("F", "G", "prm")[rng.integers(3)]
        a = zz[name]
        a.reshape(-1)[rng.integers(a.size)] = val
        np.savez(tmp_path / "mut.npz", **zz)
        try:
            m2 = load(tmp_path / "mut.npz")
        except ValueError:
            refused += 1
            continue
        why = _predicts_and_learns(m2, X, y)
        if why:
            broken.append((name, val, why))
    _tally(f"mutated {cls.__name__} files", 80, refused, 80 - refused - len(broken),
           len(broken))
    assert broken == []
    assert 0 < refused < 80


@pytest.mark.parametrize("cls", [LWPR, RLWPR])
def test_trained_models_with_subnormal_metric_entries_load(cls, tmp_path):
    """Training can leave tiny and subnormal entries in M (an RLWPR trained on the KUKA
    log had 12): such a model must save and load (a first version of the range checks
    refused it)."""
    X, y = _data()
    m = cls(2, 1, diag_only=False, **({"norm_warmup": 0} if cls is RLWPR else {}))
    for i in range(600):
        m.update(X[i], y[i])
    lay, n, k = m._lay, 2, m.num_rfs[0]
    om, od = int(lay[rlwpr._layout.L_MM]), int(lay[rlwpr._layout.L_DD])
    for r in range(0, k, max(1, k // 12))[:12]:  # M's upper off-diagonal entry, and D = MᵀM
        M = m._F[0, r, om:om + n * n].reshape(n, n)
        M[0, 1] = 3e-320
        m._F[0, r, od:od + n * n] = (M.T @ M).ravel()
        m._G[0, r, n:2 * n] = np.diag(M.T @ M)  # D's diagonal, mirrored in G
    assert np.sum((m._F != 0) & (np.abs(m._F) < np.finfo(float).tiny)) >= 12
    m.save(tmp_path / "m.npz")
    m2 = load(tmp_path / "m.npz")
    rec = cls is RLWPR
    for x in X[:20]:
        a = m.predict_one(x, advance=False) if rec else m.predict(x)
        b = m2.predict_one(x, advance=False) if rec else m2.predict(x)
        np.testing.assert_array_equal(a, b)


# ============================================================== files
def test_save_refuses_what_it_would_destroy_and_follows_links(tmp_path):
    """0.2.0: save() onto a FIFO or device replaced it with a regular file; onto a 0444
    file it succeeded; through a symlink it replaced the link."""
    m = _trained()
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(OSError, match="is a FIFO"):
        m.save(fifo)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    ro = tmp_path / "ro.npz"
    ro.write_bytes(b"old")
    ro.chmod(0o444)
    for fmt in ("npz", "lwpr-xml"):
        with pytest.raises(PermissionError, match="read-only"):
            m.save(ro, format=fmt)
    assert ro.read_bytes() == b"old"
    if os.path.exists("/dev/null") and os.access("/dev", os.W_OK):
        with pytest.raises(OSError, match="is a device"):
            m.save("/dev/null")
        assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    (tmp_path / "d").mkdir()
    link = tmp_path / "link.npz"
    link.symlink_to(tmp_path / "d" / "target.npz")
    m.save(link)  # the link is followed: the file it points to is written, the link kept
    assert link.is_symlink() and (tmp_path / "d" / "target.npz").is_file()
    assert load(link).num_rfs == m.num_rfs
    g = SSGPR(2, 1, n_features=4)
    with pytest.raises(OSError, match="is a FIFO"):
        g.save(fifo)


def test_long_file_names_save_and_errors_name_the_destination(tmp_path):
    """0.2.0: a 249-character name could not be saved (the temporary name exceeded 255
    bytes) and every error named the hidden temporary file."""
    m = _trained()
    long = tmp_path / ("m" * 245 + ".npz")
    m.save(long)
    assert load(long).num_rfs == m.num_rfs
    assert sorted(p.name for p in tmp_path.iterdir()) == [long.name]
    with pytest.raises(FileNotFoundError) as exc:
        m.save(tmp_path / "nodir" / "x.npz")
    assert "x.npz" in str(exc.value) and ".tmp" not in str(exc.value)
    assert "does not exist" in str(exc.value)


def test_unreadable_and_unrecognised_files_are_clear_errors(tmp_path):
    """0.2.0: a symlink to /proc/self/mem raised OSError EIO; an empty file or a C file
    with a damaged magic was "not an .npz (zip) archive" only."""
    if os.path.exists("/proc/self/mem"):
        (tmp_path / "mem").symlink_to("/proc/self/mem")
        with pytest.raises(ValueError, match="cannot read"):
            load(tmp_path / "mem")
    (tmp_path / "empty").write_bytes(b"")
    with pytest.raises(ValueError, match=r"not recognised.*LWPR C library.*\(empty file\)"):
        load(tmp_path / "empty")
    m = _trained()
    m.save(tmp_path / "m.bin", format="lwpr-binary")
    data = bytearray((tmp_path / "m.bin").read_bytes())
    data[:4] = b"LWPX"
    (tmp_path / "bad.bin").write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"neither an \.npz.*nor a model file of the LWPR C"):
        load(tmp_path / "bad.bin")


def test_utf16_xml_is_read(tmp_path):
    m = _trained()
    m.save(tmp_path / "a.xml", format="lwpr-xml")
    text = (tmp_path / "a.xml").read_text("ascii")
    (tmp_path / "a16.xml").write_bytes(text.encode("utf-16"))
    X, _ = _data(50, seed=3)
    np.testing.assert_array_equal(load(tmp_path / "a16.xml").predict(X),
                                  load(tmp_path / "a.xml").predict(X))


# ============================================================== API misuse
def test_advance_must_be_a_bool():
    r = _trained(RLWPR, n=200)
    snap = pickle.dumps(r)
    with pytest.raises(TypeError, match="advance must be True or False"):
        r.predict_one([0.1, 0.2], advance="no")
    assert pickle.dumps(r) == snap


def test_masked_arrays_are_refused():
    m = _trained()
    snap = pickle.dumps(m)
    x = np.ma.masked_array([0.1, 5.0], mask=[False, True])
    with pytest.raises(ValueError, match="masked"):
        m.update(x, 1.0)
    with pytest.raises(ValueError, match="masked"):
        m.predict(x)
    with pytest.raises(ValueError, match="masked"):
        m.fit(np.ma.masked_array(np.zeros((3, 2)), mask=[[0, 1], [0, 0], [0, 0]]),
              np.zeros(3))
    assert pickle.dumps(m) == snap
    m.update(np.ma.masked_array([0.1, 0.2]), 1.0)  # nothing masked: fine


def test_learn_one_refuses_unknown_keys():
    pytest.importorskip("sklearn")
    from rlwpr.sklearn import LWPRRegressor

    r = LWPRRegressor()
    r.learn_one({"a": 0.1, "b": 0.2}, 1.0)
    with pytest.raises(ValueError, match=r"unknown feature\(s\) \['c'\]"):
        r.learn_one({"a": 0.1, "b": 0.2, "c": 3.0}, 1.0)


class _Table:
    """What rlwpr reads of a pandas DataFrame: ``columns`` and ``__array__`` (pandas is not
    a dependency of the tests)."""

    def __init__(self, data, columns):
        self._a, self.columns = np.asarray(data, dtype=float), list(columns)

    def __array__(self, dtype=None, copy=None):
        return self._a if dtype is None else self._a.astype(dtype)

    def __getitem__(self, cols):
        return _Table(self._a[:, [self.columns.index(c) for c in cols]], cols)


def test_fit_on_a_table_then_predict_with_reordered_columns_is_refused():
    """0.2.0: LWPR.fit(DataFrame), then predict with the columns reordered, gave
    positional results without a warning (the scikit-learn wrappers do raise)."""
    X, y = _data()
    t = _Table(X, ["a", "b"])
    m = LWPR(2, 1).fit(t, y, seed=0)
    np.testing.assert_array_equal(m.predict(t[["a", "b"]]), m.predict(X))
    with pytest.raises(ValueError, match="feature names"):
        m.predict(t[["b", "a"]])
    m.predict(X)  # plain arrays: positional, as before


def test_read_only_and_strided_inputs_compile_nothing_new():
    """0.2.0: a read-only or strided float64 input made numba compile a new
    specialisation of the kernels (8.5 s on the first call)."""
    from rlwpr import _kernels as K

    m = _trained()
    x = np.array([0.1, 0.2])
    m.update(x, 1.0)
    m.predict(x)
    m.predict(np.zeros((3, 2)))
    before = {name: len(getattr(K, name).signatures) for name in ("update", "predict_one")}
    ro = x.copy()
    ro.flags.writeable = False
    strided = np.zeros(4)[::2]
    for a in (ro, strided):
        m.update(a, 1.0)
        m.predict(a)
    Xro = np.zeros((3, 2))
    Xro.flags.writeable = False
    m.predict(Xro)
    m.predict(np.zeros((3, 4))[:, ::2])
    assert {name: len(getattr(K, name).signatures) for name in before} == before


# ============================================================== CLI
def _cli(args, timeout=120, preexec=None):
    e = {**os.environ, "PYTHONPATH": SRC, "NUMBA_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-c",
                           "import sys; sys.argv[0] = 'rlwpr'; from rlwpr.cli import main; "
                           "sys.exit(main())", *args], capture_output=True, text=True,
                          timeout=timeout, env=e, preexec_fn=preexec)


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    pytest.importorskip("pinocchio")
    from rlwpr.datasets import make_dataset, save_dataset

    path = tmp_path_factory.mktemp("cli27") / "puma.npz"
    save_dataset(path, make_dataset(400, seed=0, n_test=100))
    return path


def test_train_refuses_an_unsavable_out_before_training(tmp_path):
    """0.2.0: --out with a too-long name trained to the end, then exited 1 with a
    traceback, the model lost."""
    out = tmp_path / ("m" * 300 + ".npz")
    t0 = time.perf_counter()
    r = _cli(["train", str(tmp_path / "none.npz"), "--out", str(out)])
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "too long" in r.stderr
    assert time.perf_counter() - t0 < 30


def test_train_inputs_empty_or_the_target_are_refused(tiny_dataset, tmp_path):
    for inputs, match in (("", "empty field"), ("q,,qd", "empty field"),
                          ("tau_ff", "learning target")):
        r = _cli(["train", str(tiny_dataset), "--inputs", inputs, "--out",
                  str(tmp_path / "m.npz")])
        assert r.returncode == 2 and match in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "m.npz").exists()


def test_train_on_a_full_disk_is_one_line(tiny_dataset, tmp_path):
    """0.2.0: `ulimit -f 20` → exit 1 with an OSError traceback."""
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (20 * 1024, 20 * 1024))

    r = _cli(["train", str(tiny_dataset), "--model", "lwpr", "--presentations", "300",
              "--quiet", "--out", str(tmp_path / "m.npz")], timeout=300, preexec=limit)
    assert r.returncode == 1, r.stderr[-1500:]
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "File too large" in r.stderr and "no model written" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_ctrl_c_during_start_up_exits_130_quietly():
    """0.2.0: Ctrl-C while the imports ran gave a KeyboardInterrupt traceback (19/26)."""
    needs_sigint()
    import signal

    e = {**os.environ, "PYTHONPATH": SRC}
    code = ("import sys, time; sys.argv[0] = 'rlwpr'; import rlwpr; time.sleep(30); "
            "from rlwpr.cli import main; sys.exit(main())")
    p = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True,
                         env=e)
    time.sleep(4.0)  # the imports done or under way; the command not started
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130 and "Traceback" not in err and err.strip() == \
        "rlwpr: interrupted"


# ============================================================== robot logs (rlwpr import)
def test_hostile_logs_are_refused_fast_and_bounded(tmp_path):
    """The new log reader (rlwpr.data.read_log, `rlwpr import`) inside the same contract:
    a FIFO named .csv blocked the open for ever, a symlink to /dev/zero read without
    end, /proc/self/mem raised OSError (EIO), a CSV without line breaks was read whole
    as its header. Each is now a one-line LogError (a ValueError), in a capped child."""
    os.mkfifo(tmp_path / "fifo.csv")
    (tmp_path / "zero.csv").symlink_to("/dev/zero")
    if os.path.exists("/proc/self/mem"):
        (tmp_path / "mem.csv").symlink_to("/proc/self/mem")
    (tmp_path / "long.csv").write_text("t" * (3 << 20))
    (tmp_path / "u16.csv").write_bytes("t,q1,tau1\n0,1,2\n".encode("utf-16"))
    for name, match in (("fifo.csv", "is a FIFO"), ("zero.csv", "is a device"),
                        ("mem.csv", "cannot read"), ("long.csv", "longer than"),
                        ("u16.csv", "UTF-16")):
        path = tmp_path / name
        if not os.path.lexists(path):
            continue
        msg, dt, peak = _peak_child(f"""
            from rlwpr.data.logs import read_log
            read_log({str(path)!r})""", mem_mb=400, timeout=30)
        assert msg.startswith("ValueError") and match in msg, (name, msg)
        assert dt < 5 and peak < 100


def test_import_of_a_fifo_is_one_line_exit_2(tmp_path):
    os.mkfifo(tmp_path / "log.csv")
    r = _cli(["import", str(tmp_path / "log.csv"), "--out", str(tmp_path / "d.npz")],
             timeout=60)
    assert r.returncode == 2 and "is a FIFO" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "d.npz").exists()


@pytest.mark.slow
def test_sweep_interrupted_while_its_cluster_starts_prints_one_line(tmp_path):
    """0.2.0: Ctrl-C while the local Dask cluster started exited 130 followed by 28 lines
    of "AssertionError: Status.init" (distributed's exit hook closing the cluster whose
    constructor was interrupted). Interrupted at several moments of the start."""
    pytest.importorskip("distributed")
    import signal

    from rlwpr.datasets import save_dataset
    from test_sweep import GRID, _synthetic

    save_dataset(tmp_path / "d.npz", _synthetic())
    (tmp_path / "grid.json").write_text(json.dumps(GRID))
    e = {**os.environ, "PYTHONPATH": SRC}
    for delay in (8.0, 12.0, 16.0, 20.0):
        out = tmp_path / f"out{delay:.0f}"
        p = subprocess.Popen([sys.executable, "-c", "import sys; sys.argv[0] = 'rlwpr'; "
                              "from rlwpr.cli import main; sys.exit(main())", "sweep",
                              str(tmp_path / "d.npz"), "--grid", str(tmp_path / "grid.json"),
                              "--out", str(out), "--workers", "1"],
                             stderr=subprocess.PIPE, text=True, env=e)
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
        assert p.returncode in (0, 130), err[-1500:]
        assert "Traceback" not in err and "AssertionError" not in err, err[-1500:]
        if p.returncode == 130:  # the progress lines of a started sweep, then one line
            assert "interrupted" in err.strip().splitlines()[-1], err[-1500:]


# ============================================================== the semiparametric model's files
def test_semiparametric_files_fuzzed_load_or_raise_value_error(tmp_path):
    """SemiparametricDynamics files (new this turn) inside the file contract: 60 corrupted
    copies (40 bit flips, 20 truncations) and one whose URDF declares entities: each a ValueError
    or a model that predicts finite values; nothing else escapes."""
    pytest.importorskip("pinocchio")
    from rlwpr.robots import from_urdf
    from rlwpr.semiparametric import SemiparametricDynamics

    urdf = Path(rlwpr.__file__).parent / "robots" / "data" / "planar2.urdf"
    if not urdf.exists():
        pytest.skip("planar2.urdf not in the package")
    m = SemiparametricDynamics(from_urdf(urdf), residual=None)
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (40, 3 * m.n_out)) if hasattr(m, "n_out") else None
    if X is None:
        pytest.skip("no n_out")
    for x in X:
        m.update(x, np.sin(x[:m.n_out]))
    m.save(tmp_path / "s.npz")
    raw = (tmp_path / "s.npz").read_bytes()
    cases = []
    for _ in range(40):
        b = bytearray(raw)
        b[rng.integers(len(b))] ^= 1 << rng.integers(8)
        cases.append(bytes(b))
    cases += [raw[:int(c)] for c in np.linspace(0, len(raw) - 1, 20)]
    z = dict(np.load(tmp_path / "s.npz"))
    z["urdf"] = np.array("<?xml version='1.0'?><!DOCTYPE r [<!ENTITY a 'aaaaaaaaaa'>"
                         "<!ENTITY b '&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;'>]><robot name='&b;'/>")
    np.savez(tmp_path / "ent.npz", **z)
    cases.append((tmp_path / "ent.npz").read_bytes())
    errors = valid = 0
    for data in cases:
        (tmp_path / "c.npz").write_bytes(data)
        try:
            m2 = load(tmp_path / "c.npz")
        except ValueError:
            errors += 1
            continue
        assert np.isfinite(m2.predict(X[:5])).all()
        valid += 1
    _tally("semiparametric files (fuzzed)", len(cases), errors, valid)
    assert errors + valid == len(cases)
