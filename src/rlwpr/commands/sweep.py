"""``rlwpr sweep``: a hyper-parameter grid × seeds trained on a Dask cluster.

Example: ``rlwpr sweep puma.npz --grid grid.json --workers 2 --out sweep/``. The
grid file, the output directory and the resume rules are described in
:mod:`rlwpr.sweep` and ``docs/sweep.md``. Needs the ``sweep`` extra
(``dask[distributed]``), imported only when the command runs.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from typing import Any


def _in(folder: str, name: str) -> str:
    """``folder/name`` as the user will type it (``sweep/`` gives ``sweep/results.csv``)."""
    return os.path.join(folder, name)


def register(subparsers: Any) -> None:
    """Add the ``sweep`` sub-parser."""
    p = subparsers.add_parser(
        "sweep",
        help="train a grid of learner settings × seeds on a Dask cluster (results table + plot)",
        description=(
            "Train every combination (learner, parameters, seed) of a JSON grid on the E1 "
            "split of a data set written by 'rlwpr dataset', in parallel on Dask: a local "
            "cluster on this machine by default, or an existing scheduler with --scheduler. "
            "Writes DIR/results.csv, DIR/results.json and DIR/sweep.png; rows stream into "
            "DIR/rows as they finish, and running the same command again resumes."
        ),
        epilog="Grid schema, multi-machine clusters and the GridSearchCV recipe: docs/sweep.md",
    )
    p.add_argument("data", metavar="DATASET", help="data set file (.npz) from 'rlwpr dataset'")
    p.add_argument("--grid", required=True, metavar="FILE.json",
                   help="the grid: learner, params (name -> list of values), seeds, ...")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory (created; an existing sweep there is resumed)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler, e.g. tcp://host:8786 "
                        "(default: start a local cluster)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local cluster: number of worker processes (default: CPU count); "
                        "with --scheduler: wait until N workers are connected")
    p.add_argument("--timeout", type=float, default=10.0, metavar="SECONDS",
                   help="with --scheduler: how long to try connecting (default 10)")
    p.add_argument("--save-models", action="store_true",
                   help="also save every trained network as DIR/models/ID.npz")
    p.add_argument("--no-plot", action="store_true", help="do not draw DIR/sweep.png")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=run)


def _fail(msg: str) -> int:
    print(f"rlwpr sweep: error: {msg}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    """Validate everything, start or join the cluster, run the sweep; returns the exit code."""
    from ..sweep import GridError, SweepError, load_grid, local_cluster, run_sweep

    if args.workers is not None and args.workers < 1:
        return _fail(f"--workers must be at least 1, got {args.workers}")
    if not args.timeout > 0:
        return _fail(f"--timeout must be positive, got {args.timeout}")
    if not os.path.isfile(args.data):
        return _fail(f"data set {args.data}: no such file")
    try:
        grid = load_grid(args.grid)
    except GridError as exc:
        return _fail(str(exc))
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        return _fail(f"--out {args.out} exists and is not a directory")
    if args.no_plot is False:
        import matplotlib  # noqa: F401 - fail now (missing extra), not after the sweep

    from distributed import Client

    opened: list[Any] = []  # what connect() started, closed at the end (client first)

    def connect() -> Any:
        if args.scheduler:
            try:
                client = Client(args.scheduler, timeout=f"{args.timeout}s")
            except (OSError, TimeoutError, ValueError, TypeError) as exc:
                raise SweepError(f"cannot connect to the Dask scheduler at {args.scheduler}: "
                                 f"{exc}") from None
            opened.append(client)
            if args.workers:
                try:
                    client.wait_for_workers(args.workers, timeout=120)
                except TimeoutError:
                    n = len(client.scheduler_info()["workers"])
                    raise SweepError(f"only {n} of {args.workers} workers connected to "
                                     f"{args.scheduler} within 120 s") from None
        else:
            n = args.workers or os.cpu_count() or 1
            cluster = local_cluster(n)
            opened.append(cluster)
            client = Client(cluster)
            opened.append(client)
        if not args.quiet:
            nw = len(client.scheduler_info()["workers"])
            where = args.scheduler or "a local cluster"
            print(f"rlwpr sweep: {nw} worker(s) on {where}", file=sys.stderr)
        return client

    t0 = time.perf_counter()
    try:
        res = run_sweep(args.data, grid, args.out, connect, save_models=args.save_models,
                        progress=not args.quiet, plot=not args.no_plot)
    except (ValueError, OSError) as exc:  # GridError, SweepError, a bad data file, a full disk
        return _fail(str(exc))
    except KeyboardInterrupt:
        _close_half_started_clusters()
        print(f"\nrlwpr sweep: interrupted; the finished rows are in "
              f"{_in(args.out, 'rows')} — run "
              "the same command again to resume", file=sys.stderr)
        return 130
    finally:
        for obj in reversed(opened):
            with contextlib.suppress(Exception):
                obj.close()
    if not args.quiet:
        rows = res.rows
        best = min(rows, key=lambda r: r["test_nmse_full"]) if rows else None
        print(f"{len(rows)} row(s) in {_in(args.out, 'results.csv')} ({res.ran} run now, "
              f"{res.resumed} resumed, {len(res.failures)} failed) in "
              f"{time.perf_counter() - t0:.1f} s")
        if best is not None:
            print(f"best test nMSE {best['test_nmse_full']:.4f}: {best['learner']} "
                  f"{best['grid_params']} seed {best['seed']} ({best['rfs_mean']:.0f} RFs "
                  "per output)")
    if res.failures:
        print(f"rlwpr sweep: {len(res.failures)} row(s) failed (see "
              f"{_in(args.out, 'failures.json')}); run the same command again to retry them",
              file=sys.stderr)
        return 1
    return 0


def _close_half_started_clusters() -> None:
    """Ctrl-C while the local cluster starts leaves a cluster object the command never
    got (its constructor was interrupted): distributed's exit hook then closes it and
    prints ~28 lines of "AssertionError: Status.init". Close such clusters here, quietly,
    and drop that hook (every cluster of this process has been closed by then)."""
    import atexit
    import logging

    try:
        from distributed.deploy import spec
    except ImportError:  # pragma: no cover - the command needs distributed
        return
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    for cluster in list(spec.SpecCluster._instances):
        with contextlib.suppress(BaseException):
            cluster.close(timeout=5)
    atexit.unregister(spec.close_clusters)
