"""Hyper-parameter sweeps of the E1 learners, run on a Dask cluster (``rlwpr sweep``).

A *grid file* (JSON, schema below) names a learner and candidate values for its
parameters; every combination (Cartesian product) × every seed is one *row*:
a network trained on the training split of a data set written by ``rlwpr
dataset`` and evaluated on its test split exactly as experiment E1 does it
(:func:`rlwpr.experiments.e1.train_with_curve` for the training, the same
evaluation subsets and the same final evaluation on the whole test split; see
:mod:`rlwpr.experiments.e1`). The rows run as Dask tasks
(:func:`run_sweep`); this module itself needs only numpy — ``dask.distributed``
is imported by the functions that talk to a cluster, so ``import rlwpr`` never
imports Dask.

Grid file (``grid_version`` 1)::

    {
      "grid_version": 1,                      optional; this code reads 1
      "description": "free text",             optional
      "learner": "lwpr",                      "lwpr" | "rfwr" | "rlwpr"
      "inputs": "q_d,qd_d,qdd_d",             optional; default the config's inputs
      "params": {                             name -> non-empty list of candidate values
        "init_D": [0.25, 0.5, 1.0],           (a one-element list fixes a parameter;
        "w_gen": [0.1, 0.2]                    a vector/matrix value is a list inside the list)
      },
      "seeds": [0, 1],                        optional, default [0]
      "presentations": 45000,                 optional, default e1.presentations of paper.json
      "eval_train_samples": 5000,             optional, default as paper.json's e1
      "eval_test_samples": 5000               optional, default as paper.json's e1
    }

Instead of ``learner``/``inputs``/``params`` at the top, ``"grids": [{"learner":
..., "inputs": ..., "params": {...}}, ...]`` lists several blocks (like
scikit-learn's list of parameter grids); ``seeds``, ``presentations`` and the
evaluation sizes apply to all of them. Parameters not in the grid take the
E1 values of ``paper.json`` (``e1.lwpr.params`` for LWPR and RFWR,
``e1.rlwpr.params`` for RLWPR), then the learner's defaults — the same
parameters ``rlwpr train`` uses. Everything is validated before any training
starts (:func:`parse_grid`, :func:`build_tasks`).

Output directory (``--out DIR``)::

    DIR/sweep.json        what was swept: grid, data set path and SHA-256, rlwpr version
    DIR/rows/ID.json      one finished row per file, written atomically (temp file +
                          rename): a row is either complete or absent, never partial
    DIR/results.csv       the table (one line per row, in grid order), rewritten as rows
    DIR/results.json      arrive (at most every 2 s) and at the end; results.json also holds
                          the full parameters and the linear baseline
    DIR/sweep.png         test nMSE against each swept parameter
    DIR/failures.json     tasks that raised (if any); they are re-run by the next resume
    DIR/models/ID.npz     the trained networks, with --save-models (rlwpr.load reads them)

A row's ID is a hash of everything that determines its result (learner, inputs,
all parameters, seed, presentations, evaluation sizes, the data set's SHA-256),
so running the same command again resumes: rows already in ``DIR/rows`` are
not run again, the others are. The driver (the process running ``rlwpr sweep``)
is the only writer; workers only compute and return rows.
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import os
import socket
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

import numpy as np

from . import __version__
from .lwpr import LWPR, RFWR
from .network import Network
from .recurrent import RLWPR

__all__ = [
    "GRID_VERSION",
    "LEARNERS",
    "GridError",
    "SweepError",
    "SweepResult",
    "Task",
    "build_tasks",
    "linear_baseline",
    "load_grid",
    "local_cluster",
    "parse_grid",
    "plot_sweep",
    "read_rows",
    "run_sweep",
    "train_row",
]

#: The grid-file format this code reads.
GRID_VERSION = 1
#: Learner name in a grid file → (class, section of paper.json's e1 giving its base params).
LEARNERS: dict[str, tuple[type[Network], str]] = {
    "lwpr": (LWPR, "lwpr"),
    "rfwr": (RFWR, "lwpr"),
    "rlwpr": (RLWPR, "rlwpr"),
}
_TOP_KEYS = {"grid_version", "description", "learner", "inputs", "params", "grids", "seeds",
             "presentations", "eval_train_samples", "eval_test_samples"}
_BLOCK_KEYS = {"learner", "inputs", "params"}
_FORMAT = "rlwpr-sweep"
_FORMAT_VERSION = 1
#: Columns of results.csv before the parameter columns, and after them.
_HEAD = ["id", "learner", "inputs", "seed", "presentations"]
_TAIL = ["train_nmse", "test_nmse", "test_nmse_full", "rfs_mean", "rfs_total",
         "train_seconds", "task_seconds", "worker", "host"]


class GridError(ValueError):
    """A grid file is unreadable or invalid (the message says where)."""


class SweepError(ValueError):
    """An output directory cannot be used for this sweep (the message says why)."""


@dataclass(frozen=True)
class Task:
    """One row of a sweep: a learner, its full parameters and a seed.

    ``params`` are all parameters passed to the learner (E1 base values with
    the grid's over them); ``grid_params`` only the ones the grid names.
    """

    id: str
    learner: str
    inputs: str
    params: dict[str, Any]
    grid_params: dict[str, Any]
    seed: int
    presentations: int
    eval_train_samples: int
    eval_test_samples: int
    order: int = 0

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the table rows (grid order) and what happened to the rest."""

    rows: list[dict[str, Any]]
    ran: int
    resumed: int
    failures: list[dict[str, Any]] = field(default_factory=list)
    wall_seconds: float = 0.0
    out: str = ""


# --------------------------------------------------------------------------- grid file


def load_grid(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and validate a grid file (:func:`parse_grid`); returns the normalised grid."""
    try:
        with open(path, encoding="utf-8") as f:
            obj = json.load(f)
    except json.JSONDecodeError as exc:
        raise GridError(f"grid file {path} is not valid JSON: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GridError(f"cannot read grid file {path}: {exc}") from None
    return parse_grid(obj, where=str(path))


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _positive_int(obj: Mapping[str, Any], key: str, default: int, where: str) -> int:
    v = obj.get(key, default)
    if not _is_int(v) or v < 1:
        raise GridError(f"{where}: '{key}' must be a positive integer, got {v!r}")
    return int(v)


def parse_grid(obj: Any, where: str = "grid") -> dict[str, Any]:
    """Validate a grid (the parsed JSON) and normalise it.

    Returns ``{"blocks": [{"learner", "inputs" (str or None), "params": {name:
    [values]}}], "seeds": [...], "presentations", "eval_train_samples",
    "eval_test_samples", "description"}``. Values of the parameters are checked
    later, against the data set's dimensions (:func:`build_tasks`).

    Raises:
        GridError: wrong type, unknown key, unknown learner or parameter, empty or
            duplicated candidate lists, bad seeds or presentations.
    """
    from .experiments.reproduce import load_config

    if not isinstance(obj, dict):
        raise GridError(f"{where}: a grid must be a JSON object, got {type(obj).__name__}")
    unknown = set(obj) - _TOP_KEYS
    if unknown:
        raise GridError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}; known keys: "
                        f"{', '.join(sorted(_TOP_KEYS))}")
    version = obj.get("grid_version", GRID_VERSION)
    if version != GRID_VERSION:
        raise GridError(f"{where}: grid_version {version!r}; this rlwpr reads {GRID_VERSION}")
    e1 = load_config()["e1"]
    if "grids" in obj:
        if any(k in obj for k in _BLOCK_KEYS):
            raise GridError(f"{where}: give either 'grids' (a list of blocks) or "
                            "'learner'/'inputs'/'params' at the top, not both")
        blocks = obj["grids"]
        if not isinstance(blocks, list) or not blocks:
            raise GridError(f"{where}: 'grids' must be a non-empty list of objects")
        names = [f"{where}: grids[{i}]" for i in range(len(blocks))]
    else:
        if "learner" not in obj:
            raise GridError(f"{where}: missing 'learner' (one of {', '.join(LEARNERS)}) "
                            "or 'grids'")
        blocks = [{k: obj[k] for k in _BLOCK_KEYS if k in obj}]
        names = [where]
    out_blocks = [_parse_block(b, name) for b, name in zip(blocks, names, strict=True)]
    seeds = obj.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds or not all(_is_int(s) and s >= 0
                                                           for s in seeds):
        raise GridError(f"{where}: 'seeds' must be a non-empty list of non-negative integers, "
                        f"got {seeds!r}")
    if len(set(seeds)) != len(seeds):
        raise GridError(f"{where}: 'seeds' lists a seed twice: {seeds}")
    desc = obj.get("description", "")
    if not isinstance(desc, str):
        raise GridError(f"{where}: 'description' must be a string")
    return {
        "blocks": out_blocks,
        "seeds": [int(s) for s in seeds],
        "presentations": _positive_int(obj, "presentations", int(e1["presentations"]), where),
        "eval_train_samples": _positive_int(obj, "eval_train_samples",
                                            int(e1["eval_train_samples"]), where),
        "eval_test_samples": _positive_int(obj, "eval_test_samples",
                                           int(e1["eval_test_samples"]), where),
        "description": desc,
    }


def _parse_block(b: Any, where: str) -> dict[str, Any]:
    if not isinstance(b, dict):
        raise GridError(f"{where}: must be an object with 'learner' and 'params'")
    unknown = set(b) - _BLOCK_KEYS
    if unknown:
        raise GridError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}; a block has "
                        f"{', '.join(sorted(_BLOCK_KEYS))}")
    learner = b.get("learner")
    if learner not in LEARNERS:
        raise GridError(f"{where}: 'learner' must be one of {', '.join(LEARNERS)}, "
                        f"got {learner!r}")
    inputs = b.get("inputs")
    if inputs is not None and (not isinstance(inputs, str) or not inputs.strip()):
        raise GridError(f"{where}: 'inputs' must be a comma-separated string of fields, "
                        f"e.g. \"q_d,qd_d,qdd_d\", got {inputs!r}")
    params = b.get("params", {})
    if not isinstance(params, dict):
        raise GridError(f"{where}: 'params' must be an object: name -> list of values")
    cls = LEARNERS[learner][0]
    bad = set(params) - set(cls._PARAMETERS)
    if bad:
        raise GridError(f"{where}: unknown {cls.__name__} parameter(s) "
                        f"{', '.join(sorted(bad))}; known: {', '.join(sorted(cls._PARAMETERS))}")
    for name, values in params.items():
        if not isinstance(values, list) or not values:
            raise GridError(
                f"{where}: params.{name} must be a non-empty list of candidate values (a "
                f"one-element list fixes it; a vector value is a list inside the list), "
                f"got {json.dumps(values)}")
        canon = [json.dumps(v, sort_keys=True) for v in values]
        if len(set(canon)) != len(canon):
            raise GridError(f"{where}: params.{name} lists a value twice: {json.dumps(values)}")
    return {"learner": learner, "inputs": inputs.strip() if inputs else None,
            "params": {k: list(v) for k, v in params.items()}}


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:16]


def file_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a file's bytes (identifies the data set a row was trained on)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def build_tasks(grid: Mapping[str, Any], ds: Any, data_sha256: str = "") -> list[Task]:
    """Expand a parsed grid into rows, checking every setting against the data set.

    Each combination is instantiated once (``cls(n_in, n_out, **params)``), so a
    bad value (negative ``w_gen``, an ``init_D`` of the wrong size, ...) fails here
    with the learner's own message, before any training.

    Raises:
        GridError: an input field is unknown, a parameter value is invalid, or
            two blocks produce the same row.
    """
    from .experiments.e1 import default_inputs
    from .experiments.reproduce import load_config

    e1 = load_config()["e1"]
    tasks: list[Task] = []
    seen: dict[str, str] = {}
    n_out = int(ds.targets().shape[1])
    for bi, block in enumerate(grid["blocks"]):
        cls, section = LEARNERS[block["learner"]]
        inputs = block["inputs"] or default_inputs(ds, section, e1)
        try:
            n_in = int(ds.inputs(inputs).shape[1])
        except ValueError as exc:
            raise GridError(f"grids[{bi}].inputs: {exc}") from None
        names = list(block["params"])
        for combo in itertools.product(*(block["params"][n] for n in names)):
            gp = dict(zip(names, combo, strict=True))
            params = {**e1[section].get("params", {}), **gp}
            label = ", ".join(f"{k}={json.dumps(v)}" for k, v in gp.items()) or "(defaults)"
            try:
                cls(n_in, n_out, **params)
            except (ValueError, TypeError) as exc:
                raise GridError(f"{block['learner']} with {label}: {exc}") from None
            for seed in grid["seeds"]:
                ident = {"learner": block["learner"], "inputs": inputs, "params": params,
                         "seed": seed, "presentations": grid["presentations"],
                         "eval": [grid["eval_train_samples"], grid["eval_test_samples"]],
                         "data": data_sha256}
                tid = _digest(ident)
                if tid in seen:
                    raise GridError(f"{block['learner']} with {label}, seed {seed} appears "
                                    "twice in the grid")
                seen[tid] = label
                tasks.append(Task(tid, block["learner"], inputs, params, gp, int(seed),
                                  grid["presentations"], grid["eval_train_samples"],
                                  grid["eval_test_samples"], len(tasks)))
    return tasks


# --------------------------------------------------------------------------- one row


def train_row(ds: Any, task: Task, return_model: bool = False
              ) -> dict[str, Any] | tuple[dict[str, Any], Network]:
    """Train and evaluate one row; runs on a worker (or anywhere).

    ``ds`` is the data set (:class:`rlwpr.datasets.Dataset`). The training and
    evaluation are E1's (the same functions ``rlwpr reproduce`` uses):
    ``train_nmse``/``test_nmse`` on the seeded evaluation subsets, as E1's
    curves, ``test_nmse_full`` on the whole test split (RLWPR free-running).
    """
    from .experiments import e1

    t0 = time.perf_counter()
    cls = LEARNERS[task.learner][0]
    cfg = {"eval_train_samples": task.eval_train_samples,
           "eval_test_samples": task.eval_test_samples}
    d = e1.training_data(ds, task.inputs, cfg, task.seed)
    model = cls(d["X"].shape[1], d["Y"].shape[1], **task.params)
    P = task.presentations
    curve, secs = e1.train_with_curve(model, d["X"], d["Y"], d["groups"], P, P, d["evals"],
                                      seed=task.seed)
    f = e1.final_numbers(model, curve, secs, d)
    row = {
        "id": task.id, "learner": task.learner, "inputs": task.inputs, "seed": task.seed,
        "presentations": f["presentations"], "grid_params": task.grid_params,
        "params": task.params,
        "train_nmse": f["train_nmse"], "test_nmse": f["test_nmse"],
        "test_nmse_full": f["test_nmse_full"], "test_nmse_per_joint": f["test_nmse_per_joint"],
        "rfs_mean": f["rfs_mean"], "rfs_total": f["rfs_total"],
        "rfs_per_output": f["rfs_per_output"], "train_seconds": secs,
        "task_seconds": time.perf_counter() - t0, "worker": _worker_name(),
        "host": socket.gethostname(), "pid": os.getpid(), "rlwpr_version": __version__,
        "finished_at": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    return (row, model) if return_model else row


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):  # not inside a Dask worker
        return f"local:{os.getpid()}"


def worker_info() -> dict[str, Any]:
    """What a worker runs (checked by :func:`run_sweep` before submitting anything)."""
    return {"rlwpr": __version__, "numpy": np.__version__, "python": sys.version.split()[0],
            "host": socket.gethostname()}


def linear_baseline(ds: Any, inputs: str) -> float:
    """Test nMSE (whole test split) of a global affine least-squares fit on the training split.

    The baseline any local learner must beat: if a sweep's best row is not far
    below it, the sweep has not found a working setting.
    """
    from .experiments.e1 import nmse

    tr, te = ds.train, ds.test
    A = np.hstack([tr.inputs(inputs), np.ones((len(tr), 1))])
    W, *_ = np.linalg.lstsq(A, tr.targets(), rcond=None)
    At = np.hstack([te.inputs(inputs), np.ones((len(te), 1))])
    return nmse(At @ W, te.targets())[0]


# --------------------------------------------------------------------------- output dir


def _atomic_write(path: str, text: str | bytes) -> None:
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".part", dir=d)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(text.encode() if isinstance(text, str) else text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_rows(out: str | os.PathLike[str], warn: Callable[[str], object] | None = None
              ) -> dict[str, dict[str, Any]]:
    """The finished rows in ``out/rows`` by ID.

    Leftover temporary files (a driver killed while writing) are removed; a
    row file that does not parse, or whose ``id`` is not its name, is reported
    through ``warn`` and not counted (its row runs again).
    """
    rows_dir = os.path.join(os.fspath(out), "rows")
    done: dict[str, dict[str, Any]] = {}
    if not os.path.isdir(rows_dir):
        return done
    for name in sorted(os.listdir(rows_dir)):
        path = os.path.join(rows_dir, name)
        if name.startswith(".tmp-"):
            os.unlink(path)
            continue
        if not name.endswith(".json"):
            continue
        try:
            with open(path, encoding="utf-8") as f:
                row = json.load(f)
            if not isinstance(row, dict) or row.get("id") != name[:-5]:
                raise ValueError("not a row of this sweep")
        except (OSError, ValueError) as exc:
            if warn is not None:
                warn(f"ignoring unreadable row file {path} ({exc}); its row runs again")
            continue
        done[row["id"]] = row
    return done


def _param_columns(tasks: Sequence[Task]) -> list[str]:
    cols: list[str] = []
    for t in tasks:
        cols += [k for k in t.grid_params if k not in cols]
    return cols


def _cell(v: Any) -> Any:
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict, bool)) or v is None:
        return json.dumps(v)
    return v


def write_tables(out: str, tasks: Sequence[Task], done: Mapping[str, Mapping[str, Any]],
                 extra: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Write results.csv and results.json from the finished rows (grid order); returns them."""
    rows = [dict(done[t.id]) for t in tasks if t.id in done]
    pcols = _param_columns(tasks)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(_HEAD + pcols + _TAIL)
    for r in rows:
        gp = r.get("grid_params", {})
        w.writerow([_cell(r[c]) for c in _HEAD] + [_cell(gp.get(c, "")) if c in gp else ""
                                                   for c in pcols]
                   + [_cell(r.get(c, "")) for c in _TAIL])
    _atomic_write(os.path.join(out, "results.csv"), buf.getvalue())
    doc = {"format": _FORMAT, "version": _FORMAT_VERSION, **extra,
           "n_tasks": len(tasks), "n_done": len(rows), "param_columns": pcols, "rows": rows}
    _atomic_write(os.path.join(out, "results.json"), json.dumps(doc, indent=1))
    return rows


class _DirLock:
    """An exclusive lock on the output directory (released by the OS if the driver dies)."""

    def __init__(self, out: str) -> None:
        self.path = os.path.join(out, ".lock")
        self.fh: Any = None

    def __enter__(self) -> _DirLock:
        self.fh = open(self.path, "a+")  # held for the sweep's lifetime
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            return self
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.fh.close()
            raise SweepError(f"another rlwpr sweep is writing to {os.path.dirname(self.path)}"
                             ) from None
        return self

    def __exit__(self, *exc: Any) -> None:
        self.fh.close()


def _foreign_dir(out: str) -> bool:
    """True if ``out`` is a directory with files but no sweep (never write into it)."""
    if not os.path.isdir(out) or os.path.exists(os.path.join(out, "sweep.json")):
        return False
    names = set(os.listdir(out)) - {".lock"}
    rows = os.path.join(out, "rows")
    return bool(names - {"rows"}) or ("rows" in names and (not os.path.isdir(rows)
                                                          or bool(os.listdir(rows))))


def _prepare_out(out: str, data_path: str, data_sha: str, grid: Mapping[str, Any]) -> None:
    os.makedirs(os.path.join(out, "rows"), exist_ok=True)
    manifest = os.path.join(out, "sweep.json")
    if os.path.exists(manifest):
        try:
            with open(manifest, encoding="utf-8") as f:
                old = json.load(f)
            if old.get("format") != _FORMAT:
                raise ValueError("not an rlwpr sweep directory")
        except (OSError, ValueError) as exc:
            raise SweepError(f"{manifest}: {exc}; choose another --out") from None
        if old.get("data_sha256") != data_sha:
            raise SweepError(
                f"{out} holds a sweep on another data set ({old.get('data_path')}, sha256 "
                f"{str(old.get('data_sha256'))[:12]}…); resume with that data set or choose "
                "another --out")
    _atomic_write(manifest, json.dumps(
        {"format": _FORMAT, "version": _FORMAT_VERSION, "data_path": os.path.abspath(data_path),
         "data_sha256": data_sha, "grid": dict(grid), "rlwpr_version": __version__,
         "updated_at": datetime.now(UTC).isoformat(timespec="seconds")}, indent=1))


# --------------------------------------------------------------------------- the driver


def run_sweep(
    data_path: str | os.PathLike[str],
    grid: Mapping[str, Any],
    out: str | os.PathLike[str],
    client: Any,
    save_models: bool = False,
    progress: bool = True,
    on_row: Callable[[dict[str, Any]], object] | None = None,
    warn: Callable[[str], object] | None = None,
    plot: bool = True,
) -> SweepResult:
    """Run (or resume) a sweep on a ``distributed.Client``; write DIR's files.

    ``client`` is a ``distributed.Client`` or a callable returning one, called
    only if some row is left to run (a finished sweep is re-tabulated without a
    cluster).

    The data set is loaded here, checked against the grid, and scattered to
    every worker once (``client.scatter(..., broadcast=True)``): tasks receive
    a reference to the worker's copy, so nothing is re-sent per task, and a
    worker that joins later (or a restarted one) copies it from a peer once.
    Each row is one task with a key derived from its ID; rows already in DIR
    are not submitted. Finished rows are written as they arrive (the driver is
    the only writer). A worker that dies has its running task rescheduled by
    the Dask scheduler on another worker (up to
    ``distributed.scheduler.allowed-failures`` times, then the row is reported
    as failed); a task that raises is reported in ``failures.json`` and runs
    again on the next resume. On an exception (e.g. KeyboardInterrupt) the
    submitted tasks are cancelled and the finished rows stay in DIR.
    """
    from distributed import as_completed

    from ._progress import Progress
    from .datasets import load_dataset

    warn = warn or (lambda msg: print(f"warning: {msg}", file=sys.stderr))
    data_path, out = os.fspath(data_path), os.fspath(out)
    ds = load_dataset(data_path)
    if len(ds.test) == 0:
        raise SweepError(f"{data_path} has no test split; write one with rlwpr dataset --test N")
    data_sha = file_sha256(data_path)
    tasks = build_tasks(grid, ds, data_sha)
    t_start = time.perf_counter()
    if os.path.exists(out) and not os.path.isdir(out):
        raise SweepError(f"--out {out} exists and is not a directory")
    if _foreign_dir(out):
        raise SweepError(f"--out {out} is a non-empty directory that holds no sweep; "
                         "choose a new or empty directory")
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as exc:
        raise SweepError(f"cannot create --out {out}: {exc.strerror}") from None
    with _DirLock(out):
        _prepare_out(out, data_path, data_sha, grid)
        done = {k: v for k, v in read_rows(out, warn).items()}
        ids = {t.id for t in tasks}
        stale = set(done) - ids
        if stale:
            warn(f"{len(stale)} row(s) in {out}/rows belong to settings no longer in the grid; "
                 "they are kept but left out of the table")
        done = {k: v for k, v in done.items() if k in ids}
        resumed = len(done)
        todo = [t for t in tasks if t.id not in done]
        baselines = {inp: linear_baseline(ds, inp) for inp in dict.fromkeys(t.inputs
                                                                             for t in tasks)}
        extra = {"data_path": os.path.abspath(data_path), "data_sha256": data_sha,
                 "grid": dict(grid), "baseline": {"name": "global affine least squares",
                                                  "test_nmse_full": baselines}}
        write_tables(out, tasks, done, extra)
        failures: list[dict[str, Any]] = []
        if todo:
            if callable(client) and not hasattr(client, "submit"):
                client = client()  # connect only when there is something to run
            _check_workers(client)
            if save_models:
                os.makedirs(os.path.join(out, "models"), exist_ok=True)
            [ds_ref] = client.scatter([ds], broadcast=True, hash=False)
            futures = [client.submit(train_row, ds_ref, t, save_models, key=f"rlwpr-sweep-{t.id}",
                                     pure=False) for t in todo]
            by_key = {f.key: t for f, t in zip(futures, todo, strict=True)}
            # the tables follow the rows, rewritten at most every few seconds (a big grid
            # would otherwise rewrite them once per row); the rows are never held back
            last_table, table_every = 0.0, 2.0
            try:
                with Progress(len(todo), f"sweep ({resumed} resumed)", enabled=progress) as bar:
                    for fut in as_completed(futures):
                        task = by_key[fut.key]
                        if fut.status != "finished":
                            exc = (fut.exception() if fut.status == "error"
                                   else f"task {fut.status}")
                            failures.append({"id": task.id, "learner": task.learner,
                                             "grid_params": task.grid_params,
                                             "seed": task.seed, "error": repr(exc)})
                            warn(f"row {task.id} ({task.learner} {task.grid_params}, seed "
                                 f"{task.seed}) failed: {exc!r}")
                        else:
                            res = fut.result()
                            row, model = res if save_models else (res, None)
                            if model is not None:
                                model.save(os.path.join(out, "models", f"{task.id}.npz"))
                            _atomic_write(os.path.join(out, "rows", f"{task.id}.json"),
                                          json.dumps(row, indent=1))
                            done[task.id] = row
                            if time.perf_counter() - last_table >= table_every:
                                write_tables(out, tasks, done, extra)
                                last_table = time.perf_counter()
                            if on_row is not None:
                                on_row(row)
                        fut.release()
                        bar.update(1)
            finally:
                client.cancel([f for f in futures if not f.done()])
                client.cancel([ds_ref])
                try:  # interrupted or not, the tables hold every row on disk
                    write_tables(out, tasks, done, extra)
                except OSError:  # pragma: no cover - e.g. the disk is full; rows/ is the truth
                    pass
        fpath = os.path.join(out, "failures.json")
        if failures:
            _atomic_write(fpath, json.dumps(failures, indent=1))
        elif os.path.exists(fpath):
            os.unlink(fpath)
        rows = write_tables(out, tasks, done, extra)
        if plot and rows:
            plot_sweep(rows, os.path.join(out, "sweep.png"), baselines)
    return SweepResult(rows, len(todo) - len(failures), resumed, failures,
                       time.perf_counter() - t_start, out)


def local_cluster(n_workers: int) -> Any:
    """The ``distributed.LocalCluster`` of ``rlwpr sweep``: one single-threaded process per
    worker (one row = one core), a dashboard on a free port, quiet logs, and workers that
    ignore SIGINT (Ctrl-C is the driver's; see :mod:`rlwpr._sweep_worker`)."""
    import logging

    from distributed import LocalCluster

    return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                        dashboard_address=":0", silence_logs=logging.ERROR,
                        preload=["rlwpr._sweep_worker"])


def _check_workers(client: Any) -> None:
    """Every connected worker imports this rlwpr version (else tasks would fail one by one)."""
    info = client.run(worker_info, on_error="return")
    bad = {a: v for a, v in info.items() if isinstance(v, BaseException)
           or v.get("rlwpr") != __version__}
    if bad:
        a, v = next(iter(bad.items()))
        what = f"cannot run rlwpr ({v!r})" if isinstance(v, BaseException) else \
            f"runs rlwpr {v.get('rlwpr')}, this driver {__version__}"
        raise SweepError(f"{len(bad)} worker(s) unusable, e.g. {a}: {what}; install the same "
                         "rlwpr on every worker (pip install 'rlwpr[sweep]')")


# --------------------------------------------------------------------------- the plot


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
               for v in values)


def plot_sweep(rows: Sequence[Mapping[str, Any]], path: str,
               baselines: Mapping[str, float] | None = None) -> list[str]:
    """Test nMSE (whole test split) against each swept parameter; one panel per parameter.

    Every row is a point (seeds and the other parameters' values spread
    vertically); the line joins, per value, the median over those rows, the
    star marks the best row. A dashed line is the linear baseline. Parameters
    with one value only are not panels. Returns the swept parameter names.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names: list[str] = []
    for r in rows:
        names += [k for k in r["grid_params"] if k not in names]
    values = {k: [json.dumps(r["grid_params"][k], sort_keys=True) for r in rows
                  if k in r["grid_params"]] for k in names}
    swept = [k for k in names if len(set(values[k])) > 1] or ["(setting)"]
    learners = list(dict.fromkeys(r["learner"] for r in rows))
    fig, axes = plt.subplots(1, len(swept), figsize=(4.2 * len(swept) + 2.2, 3.8),
                             squeeze=False, sharey=True)
    best = min(rows, key=lambda r: r["test_nmse_full"])
    for ax, name in zip(axes[0], swept, strict=True):
        for li, learner in enumerate(learners):
            sel = [r for r in rows if r["learner"] == learner
                   and (name == "(setting)" or name in r["grid_params"])]
            if not sel:
                continue
            if name == "(setting)":
                raw = [json.dumps(r["grid_params"], sort_keys=True) for r in sel]
            else:
                raw = [r["grid_params"][name] for r in sel]
            num = _numeric(raw)
            cats = sorted(set(raw)) if num else list(dict.fromkeys(
                json.dumps(v, sort_keys=True) for v in raw))
            xs = np.array([float(v) for v in raw]) if num else np.array(
                [cats.index(json.dumps(v, sort_keys=True)) for v in raw], dtype=float)
            ys = np.array([r["test_nmse_full"] for r in sel])
            color = f"C{li}"
            ax.scatter(xs, ys, s=18, alpha=0.55, color=color, label=f"{learner} rows")
            ux = np.array(sorted(set(xs)))
            med = [float(np.median(ys[xs == u])) for u in ux]
            ax.plot(ux, med, "-", color=color, lw=1.5, label=f"{learner} median")
            if best in sel:
                bx = xs[sel.index(best)]
                ax.plot([bx], [best["test_nmse_full"]], "*", ms=13, color="k", label="best row")
            if num:
                if min(ux) > 0 and max(ux) / min(ux) >= 10:
                    ax.set_xscale("log")
                ax.set_xticks(ux)
                ax.set_xticklabels([f"{u:g}" for u in ux], rotation=0)
            else:
                ax.set_xticks(range(len(cats)))
                ax.set_xticklabels(cats, rotation=30, ha="right", fontsize=7)
        for bi, (inp, b) in enumerate((baselines or {}).items()):
            ax.axhline(b, ls="--", lw=1, color="0.4" if bi == 0 else f"C{bi + 4}",
                       label=f"linear LS on {inp}")
        ax.set_yscale("log")
        ax.set_xlabel(name)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("test nMSE (whole test split)")
    axes[0][-1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    seeds = sorted({r["seed"] for r in rows})
    fig.suptitle(f"rlwpr sweep: {len(rows)} rows, seeds {seeds}, "
                 f"{rows[0]['presentations']} presentations", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return swept
