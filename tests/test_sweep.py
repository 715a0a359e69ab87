"""rlwpr sweep: the grid file, and sweeps on a real Dask LocalCluster (2 worker processes).

The cluster tests share one module-scoped LocalCluster (its start costs seconds)
except the first, which lets the command start its own. The numba kernels are
compiled (or loaded from the on-disk cache) in this process first, so the
worker processes load them from the same cache instead of compiling.
"""

from __future__ import annotations

import csv
import itertools
import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from conftest import needs_sigint
from rlwpr.datasets import FIELDS, Dataset, save_dataset
from rlwpr.sweep import GridError, build_tasks, load_grid, parse_grid, read_rows, train_row

GRID = {"learner": "lwpr", "params": {"init_D": [0.5, 2.0], "w_gen": [0.1, 0.3]},
        "seeds": [0, 1], "presentations": 1500, "eval_train_samples": 300,
        "eval_test_samples": 300}
N_ROWS = 8


def _synthetic(n_mov: int = 14, length: int = 100, seed: int = 0) -> Dataset:
    """A small data set with the E1 fields: smooth random joint trajectories, tau_ff a
    nonlinear function of the desired state (no robot simulation needed)."""
    rng = np.random.default_rng(seed)
    n = n_mov * length
    t = np.arange(n) * 0.01
    s = np.linspace(0, 1, length)
    q = np.concatenate([a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
                        for a, b in rng.uniform(-1, 1, (n_mov, 2, 6))])
    qd = np.gradient(q, 0.01, axis=0)
    qdd = np.gradient(qd, 0.01, axis=0)
    tau = np.sin(2 * q) + 0.3 * qd * np.cos(q) + 0.02 * qdd
    movement = np.repeat(np.arange(n_mov), length).astype(np.int64)
    data = {"t": t, "movement": movement, "is_test": movement % 5 == 4,
            "q_d": q, "qd_d": qd, "qdd_d": qdd, "q": q, "qd": qd, "qdd": qdd,
            "tau": tau, "g": np.zeros_like(q), "tau_ff": tau}
    assert set(data) == set(FIELDS)
    return Dataset(data, {"synthetic": True})


@pytest.fixture(scope="module")
def data_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweep") / "small.npz"
    save_dataset(path, _synthetic())
    return path


@pytest.fixture(scope="module")
def grid_file(data_file):
    path = data_file.parent / "grid.json"
    path.write_text(json.dumps(GRID))
    return path


@pytest.fixture(scope="module")
def warm(data_file):
    """Compile (or load from the cache) the kernels here, before any worker needs them."""
    from rlwpr.datasets import load_dataset
    from rlwpr.sweep import file_sha256

    ds = load_dataset(data_file)
    tasks = build_tasks(parse_grid(GRID), ds, file_sha256(data_file))
    return {t.id: train_row(ds, t) for t in tasks[:1]}


@pytest.fixture(scope="module")
def cluster(warm):
    pytest.importorskip("distributed")
    from rlwpr.sweep import local_cluster

    with local_cluster(2) as c:  # the command's own cluster configuration
        yield c


def _main(argv):
    from rlwpr.cli import main

    return main(argv)


def _csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _check_table(out, n=N_ROWS, presentations=GRID["presentations"]):
    """Every grid row exactly once, in CSV, JSON and rows/ alike."""
    rows = _csv(out / "results.csv")
    assert len(rows) == n
    ids = [r["id"] for r in rows]
    assert len(set(ids)) == n
    assert sorted(os.listdir(out / "rows")) == sorted(f"{i}.json" for i in ids)
    want = set(itertools.product(["0.5", "2.0"], ["0.1", "0.3"], ["0", "1"]))
    assert {(r["init_D"], r["w_gen"], r["seed"]) for r in rows} == want
    doc = json.loads((out / "results.json").read_text())
    assert [r["id"] for r in doc["rows"]] == ids and doc["n_done"] == n
    for r in doc["rows"]:
        assert 0 < r["train_nmse"] and 0 < r["test_nmse_full"] < 10 and r["rfs_total"] > 0
        assert r["presentations"] == presentations
    return doc["rows"]


# --------------------------------------------------------------------------- no Dask needed


def test_import_rlwpr_does_not_import_dask():
    code = ("import sys, rlwpr, rlwpr.sweep, rlwpr.commands.sweep, rlwpr.cli; "
            "rlwpr.cli.build_parser(); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_grid_cartesian_product_and_base_params(data_file):
    from rlwpr.datasets import load_dataset

    ds = load_dataset(data_file)
    g = parse_grid({"grids": [{"learner": "lwpr", "params": GRID["params"]},
                              {"learner": "rlwpr", "params": {"order": [1, 2]}}],
                    "seeds": [0, 1], "presentations": 100})
    tasks = build_tasks(g, ds, "sha")
    assert len(tasks) == 4 * 2 + 2 * 2
    lw = [t for t in tasks if t.learner == "lwpr"]
    assert {(t.params["init_D"], t.params["w_gen"], t.seed) for t in lw} == set(
        itertools.product([0.5, 2.0], [0.1, 0.3], [0, 1]))
    rl = [t for t in tasks if t.learner == "rlwpr"]
    # parameters not in the grid are the E1 ones of paper.json, as for rlwpr train
    assert all(t.params["recurrence"] == "local" and t.params["init_D"] == 0.5 for t in rl)
    assert {t.inputs for t in lw} == {"q_d,qd_d,qdd_d"} and {t.inputs for t in rl} == {
        "q_d,qd_d"}
    assert len({t.id for t in tasks}) == len(tasks)
    # the ID depends on what determines the result, and on nothing else
    assert [t.id for t in build_tasks(g, ds, "sha")] == [t.id for t in tasks]
    assert not {t.id for t in build_tasks(g, ds, "other data")} & {t.id for t in tasks}


@pytest.mark.parametrize("grid, msg", [
    ([1, 2], "must be a JSON object"),
    ({"learner": "lwpr", "parms": {}}, "unknown key(s) parms"),
    ({"params": {"w_gen": [0.1]}}, "missing 'learner'"),
    ({"learner": "svm", "params": {}}, "'learner' must be one of lwpr, rfwr, rlwpr"),
    ({"learner": "lwpr", "params": {"w_gen": 0.1}}, "params.w_gen must be a non-empty list"),
    ({"learner": "lwpr", "params": {"w_gen": []}}, "params.w_gen must be a non-empty list"),
    ({"learner": "lwpr", "params": {"w_gen": [0.1, 0.1]}}, "lists a value twice"),
    ({"learner": "lwpr", "params": {"order": [1]}}, "unknown LWPR parameter(s) order"),
    ({"learner": "lwpr", "seeds": []}, "'seeds' must be a non-empty list"),
    ({"learner": "lwpr", "seeds": [0, 0]}, "lists a seed twice"),
    ({"learner": "lwpr", "seeds": [1.5]}, "non-negative integers"),
    ({"learner": "lwpr", "presentations": 0}, "'presentations' must be a positive integer"),
    ({"learner": "lwpr", "presentations": True}, "'presentations' must be a positive integer"),
    ({"learner": "lwpr", "grid_version": 2}, "grid_version 2"),
    ({"learner": "lwpr", "grids": []}, "either 'grids'"),
    ({"grids": [{"learner": "lwpr", "seeds": [1]}]}, "grids[0]: unknown key(s) seeds"),
    ({"learner": "lwpr", "inputs": ""}, "'inputs' must be a comma-separated"),
])
def test_grid_errors(grid, msg):
    with pytest.raises(GridError) as exc:
        parse_grid(grid)
    assert msg in str(exc.value)


@pytest.mark.parametrize("grid, msg", [
    ({"learner": "lwpr", "params": {"w_gen": [0.1, -1.0]}}, "lwpr with w_gen=-1.0: "),
    ({"learner": "lwpr", "params": {"init_D": [[1.0, 2.0]]}}, "init_D"),
    ({"learner": "lwpr", "inputs": "q_d,torque"}, "unknown joint-space field 'torque'"),
    ({"grids": [{"learner": "lwpr"}, {"learner": "lwpr"}]}, "appears twice"),
])
def test_grid_errors_against_the_data(data_file, grid, msg):
    from rlwpr.datasets import load_dataset

    with pytest.raises(GridError) as exc:
        build_tasks(parse_grid(grid), load_dataset(data_file))
    assert msg in str(exc.value)


def test_grid_file_errors(tmp_path):
    (tmp_path / "bad.json").write_text("{learner: lwpr}")
    with pytest.raises(GridError, match="not valid JSON"):
        load_grid(tmp_path / "bad.json")
    with pytest.raises(GridError, match="cannot read grid file"):
        load_grid(tmp_path / "missing.json")


def test_dataset_pickles(data_file):
    import pickle

    from rlwpr.datasets import load_dataset

    ds = load_dataset(data_file)
    back = pickle.loads(pickle.dumps(ds))
    assert all(np.array_equal(ds[k], back[k]) for k in FIELDS)
    assert back.generation == ds.generation and not back.q_d.flags.writeable


def test_command_bad_arguments(data_file, grid_file, tmp_path, capsys):
    pytest.importorskip("distributed")
    base = ["sweep", str(data_file), "--grid", str(grid_file), "--out", str(tmp_path / "o")]
    cases = [
        (["sweep", str(tmp_path / "none.npz"), "--grid", str(grid_file), "--out", "x"],
         "no such file"),
        ([*base[:3], str(tmp_path / "none.json"), *base[4:]], "cannot read grid file"),
        ([*base, "--workers", "0"], "--workers must be at least 1"),
        ([*base[:-1], str(grid_file)], "exists and is not a directory"),
        ([*base, "--scheduler", "tcp://127.0.0.1:1", "--timeout", "0.5"],
         "cannot connect to the Dask scheduler"),
    ]
    (tmp_path / "corrupt.npz").write_bytes(b"PK\x03\x04 not really")
    cases.append((["sweep", str(tmp_path / "corrupt.npz"), *base[2:]], "corrupt.npz"))
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "precious.txt").write_text("x")
    cases.append(([*base[:-1], str(tmp_path / "full")], "non-empty directory that holds no"))
    for argv, msg in cases:
        assert _main(argv) == 2, argv
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err, (argv, err)
    assert os.listdir(tmp_path / "full") == ["precious.txt"]


# --------------------------------------------------------------------------- on a cluster


def test_sweep_on_its_own_local_cluster(data_file, grid_file, warm, tmp_path, capsys):
    """The command starts a 2-worker LocalCluster, runs 4 settings × 2 seeds, resumes."""
    pytest.importorskip("distributed")
    out = tmp_path / "sweep"
    assert _main(["sweep", str(data_file), "--grid", str(grid_file), "--workers", "2",
                  "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert f"{N_ROWS} row(s)" in cap.out and "0 resumed" in cap.out
    assert "sweep (0 resumed)" in cap.err  # the progress bar
    rows = _check_table(out)
    assert len({r["worker"] for r in rows}) == 2  # both workers took rows
    # a row does not depend on the process it ran in: the parent's is bit-identical
    [(tid, here)] = warm.items()
    there = next(r for r in rows if r["id"] == tid)
    for k in ("train_nmse", "test_nmse", "test_nmse_full", "rfs_per_output",
              "test_nmse_per_joint"):
        assert there[k] == here[k], k
    png = (out / "sweep.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    # the same command again runs nothing and changes no row
    before = {p: (out / "rows" / p).stat().st_mtime_ns for p in os.listdir(out / "rows")}
    assert _main(["sweep", str(data_file), "--grid", str(grid_file), "--workers", "1",
                  "--out", str(out), "--quiet"]) == 0
    assert before == {p: (out / "rows" / p).stat().st_mtime_ns for p in os.listdir(out / "rows")}
    _check_table(out)


def test_killed_worker_task_is_retried(cluster, data_file, tmp_path, capsys):
    """SIGKILL a worker while it holds a row: the row is re-run elsewhere, each row once."""
    from distributed import Client

    slow = GRID | {"presentations": 2000}
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps(slow))
    out = tmp_path / "sweep"
    killed: dict = {}

    def killer():
        with Client(cluster.scheduler_address, timeout="20s") as c:
            pids = c.run(os.getpid)
            deadline = time.time() + 120
            while time.time() < deadline:
                done = os.listdir(out / "rows") if (out / "rows").exists() else []
                busy = {w: [k for k in keys if f"{str(k)[12:]}.json" not in done]
                        for w, keys in c.processing().items()}
                busy = {w: ks for w, ks in busy.items() if ks and w in pids}
                if done and busy:
                    w, keys = next(iter(busy.items()))
                    os.kill(pids[w], signal.SIGKILL)
                    killed.update(worker=w, pid=pids[w], keys=[str(k)[12:] for k in keys])
                    return
                time.sleep(0.05)

    th = threading.Thread(target=killer)
    th.start()
    code = _main(["sweep", str(data_file), "--grid", str(grid), "--scheduler",
                  cluster.scheduler_address, "--out", str(out), "--quiet", "--no-plot"])
    th.join()
    capsys.readouterr()
    assert code == 0
    assert killed, "the worker was not killed mid-sweep"
    with pytest.raises(ProcessLookupError):
        os.kill(killed["pid"], 0)
    rows = {r["id"]: r for r in _check_table(out, presentations=slow["presentations"])}
    # the rows the dead worker held finished on another (or its restarted) worker
    for k in killed["keys"]:
        assert rows[k]["worker"] != killed["worker"]


def test_interrupt_and_resume(cluster, data_file, tmp_path, capsys):
    """Ctrl-C (SIGINT) the driver mid-sweep; leftovers of a crash planted; resume."""
    needs_sigint()
    slow = GRID | {"presentations": 1600}
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps(slow))
    out = tmp_path / "sweep"
    argv = ["sweep", str(data_file), "--grid", str(grid), "--scheduler",
            cluster.scheduler_address, "--out", str(out), "--quiet", "--no-plot"]
    proc = subprocess.Popen([sys.executable, "-m", "rlwpr.cli", *argv],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if (out / "rows").exists() and len(list((out / "rows").glob("*.json"))) >= 3:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    done = read_rows(out)
    assert 3 <= len(done) < N_ROWS, "interrupted too late to test resuming"
    assert sorted(r["id"] for r in _csv(out / "results.csv")) == sorted(done)  # tables follow
    # what a driver killed at the wrong moment could leave: a temp file, a broken row file
    (out / "rows" / ".tmp-abc.part").write_text('{"id": "trunc')
    broken = sorted(done)[0]
    (out / "rows" / f"{broken}.json").write_text('{"id": "' + broken + '", "train_n')
    kept = {k: (out / "rows" / f"{k}.json").stat().st_mtime_ns for k in done if k != broken}
    assert _main([a for a in argv if a != "--quiet"]) == 0
    cap = capsys.readouterr()
    n_kept = len(kept)
    assert f"({N_ROWS - n_kept} run now, {n_kept} resumed, 0 failed)" in cap.out
    assert "ignoring unreadable row file" in cap.err
    rows = _check_table(out, presentations=slow["presentations"])
    assert not (out / "rows" / ".tmp-abc.part").exists()
    assert {k: (out / "rows" / f"{k}.json").stat().st_mtime_ns for k in kept} == kept
    assert any(r["id"] == broken for r in rows)


def test_other_dataset_in_the_same_dir_is_refused(cluster, data_file, grid_file, tmp_path,
                                                  capsys):
    out = tmp_path / "sweep"
    tiny = GRID | {"params": {"init_D": [2.0]}, "seeds": [0], "presentations": 200}
    g = tmp_path / "g.json"
    g.write_text(json.dumps(tiny))
    args = ["--grid", str(g), "--scheduler", cluster.scheduler_address, "--out", str(out),
            "--quiet", "--save-models"]
    assert _main(["sweep", str(data_file), *args]) == 0
    [model_file] = os.listdir(out / "models")
    from rlwpr import load

    assert load(out / "models" / model_file).n_in == 18
    other = tmp_path / "other.npz"
    save_dataset(other, _synthetic(seed=1))
    capsys.readouterr()
    assert _main(["sweep", str(other), *args]) == 2
    assert "holds a sweep on another data set" in capsys.readouterr().err


def test_gridsearchcv_on_dask_matches_sequential(cluster):
    """The docs' recipe: GridSearchCV through joblib's Dask backend = the sequential search."""
    pytest.importorskip("sklearn")
    import joblib
    from distributed import Client, get_task_stream
    from sklearn.model_selection import GridSearchCV

    from rlwpr import LWPRRegressor

    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (400, 2))
    y = np.sin(3 * X[:, 0]) * X[:, 1] + 0.05 * rng.standard_normal(400)
    grid = {"init_D": [2.0, 10.0, 50.0], "w_gen": [0.1, 0.3]}

    def search():
        return GridSearchCV(LWPRRegressor(n_epochs=2), grid, cv=3, n_jobs=-1).fit(X, y)

    seq = GridSearchCV(LWPRRegressor(n_epochs=2), grid, cv=3, n_jobs=1).fit(X, y)
    with Client(cluster.scheduler_address), get_task_stream() as ts, \
            joblib.parallel_backend("dask"):
        dist = search()
    # the fits ran as Dask tasks, on both workers (joblib batches fits into tasks, so the
    # number of tasks varies from run to run: 16 and 18 were seen for the 18 fits)
    assert len(ts.data) >= 2 and len({t["worker"] for t in ts.data}) == 2
    np.testing.assert_array_equal(dist.cv_results_["mean_test_score"],
                                  seq.cv_results_["mean_test_score"])
    assert dist.best_params_ == seq.best_params_
    assert dist.best_score_ > 0.5  # it learned the function (R² on held-out folds)


@pytest.mark.parametrize("learner", ["rlwpr", "rfwr"])
def test_train_row_other_learners(data_file, learner):
    """RLWPR and RFWR rows run, and test_nmse_full is the nMSE of the returned model,
    recomputed here (RLWPR free-running on each test movement from a reset state)."""
    from rlwpr.datasets import load_dataset
    from rlwpr.recurrent import RLWPR

    ds = load_dataset(data_file)
    grid = parse_grid({"learner": learner, "params": {"init_D": [2.0]}, "presentations": 600,
                       "eval_train_samples": 300, "eval_test_samples": 300})
    [task] = build_tasks(grid, ds)
    row, model = train_row(ds, task, return_model=True)
    te = ds.test
    X, Y = te.inputs(task.inputs), te.targets()
    if isinstance(model, RLWPR):
        assert X.shape[1] == 12
        Y_hat = np.concatenate([model.predict_sequence(X[te.movement == m])
                                for m in np.unique(te.movement)])
    else:
        Y_hat = model.predict(X)
    want = np.mean(((Y_hat - Y) ** 2).mean(axis=0) / Y.var(axis=0))
    assert row["test_nmse_full"] == pytest.approx(want, rel=1e-12)
    assert row["rfs_total"] == sum(model.num_rfs) > 0
    assert row["worker"].startswith("local:") and row["learner"] == learner


def test_failed_task_is_reported_and_rerun_on_resume(data_file, warm, tmp_path, monkeypatch):
    """A row whose task raises goes to failures.json (exit status 1), the others are kept;
    the next run runs only that row. In-process workers (threads): the patched function
    is what gets submitted."""
    distributed = pytest.importorskip("distributed")
    import rlwpr.sweep as sw
    from rlwpr.datasets import load_dataset

    grid = parse_grid(GRID)
    bad = [build_tasks(grid, load_dataset(data_file), sw.file_sha256(data_file))[3].id]
    real = sw.train_row

    def flaky(ds, task, return_model=False):  # pickled by value: `bad` travels with it
        if task.id == bad[0]:
            raise FloatingPointError("diverged")
        return real(ds, task, return_model)

    out = tmp_path / "sweep"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=":0") as c, distributed.Client(c) as client:
        monkeypatch.setattr(sw, "train_row", flaky)
        warnings: list[str] = []
        res = sw.run_sweep(data_file, grid, out, client, progress=False, plot=False,
                           warn=warnings.append)
        assert len(res.rows) == N_ROWS - 1 and res.ran == N_ROWS - 1
        assert [f["id"] for f in res.failures] == bad and "diverged" in res.failures[0]["error"]
        assert any("diverged" in w for w in warnings)
        assert json.loads((out / "failures.json").read_text())[0]["id"] == bad[0]
        monkeypatch.setattr(sw, "train_row", real)
        res = sw.run_sweep(data_file, grid, out, client, progress=False, plot=False)
    assert (res.ran, res.resumed, res.failures) == (1, N_ROWS - 1, [])
    assert not (out / "failures.json").exists()
    _check_table(out)


def test_workers_with_another_rlwpr_are_refused():
    from rlwpr.sweep import SweepError, _check_workers

    class FakeClient:
        def __init__(self, info):
            self.info = info

        def run(self, fn, on_error="raise"):
            return self.info

    _check_workers(FakeClient({"tcp://a:1": sw_info()}))
    with pytest.raises(SweepError, match=r"runs rlwpr 0\.0\.1, this driver"):
        _check_workers(FakeClient({"tcp://a:1": sw_info(), "tcp://b:1": {"rlwpr": "0.0.1"}}))
    with pytest.raises(SweepError, match="cannot run rlwpr"):
        _check_workers(FakeClient({"tcp://b:1": ModuleNotFoundError("No module named 'rlwpr'")}))


def sw_info():
    from rlwpr.sweep import worker_info

    return worker_info()


def test_local_workers_leave_ctrl_c_to_the_driver(cluster):
    """Ctrl-C in a terminal signals the whole process group: the workers must survive it
    (the driver cancels and closes), instead of each dying with a traceback."""
    from distributed import Client

    with Client(cluster.scheduler_address) as c:
        pids = c.run(os.getpid)
        for pid in pids.values():
            os.kill(pid, signal.SIGINT)
        time.sleep(0.5)
        assert c.run(os.getpid) == pids
        assert set(c.run(lambda: signal.getsignal(signal.SIGINT) == signal.SIG_IGN).values()
                   ) == {True}
