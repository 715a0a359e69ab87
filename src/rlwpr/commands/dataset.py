"""``rlwpr dataset``: generate a PUMA 560 reaching data set and save it (``.npz``).

Example: ``rlwpr dataset --out puma.npz --samples 50000 --seed 0``. The file
format is described in :mod:`rlwpr.datasets`. Needs the ``robot`` extra
(Pinocchio), imported only when the command runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from ._args import MAX_SAMPLES, MAX_SEED, UsageError, int_range, interrupted, output_file, seed_type


def register(subparsers: Any) -> None:
    """Add the ``dataset`` sub-parser."""
    p = subparsers.add_parser(
        "dataset",
        help="generate a simulated PUMA 560 reaching data set (.npz)",
        description=(
            "Simulate minimum-jerk reaching movements of the PUMA 560 tracked at 1 kHz by "
            "PD + gravity compensation + RNE feed-forward, record 100 Hz samples, split "
            "train/test by whole movements and save them as an .npz file."
        ),
    )
    p.add_argument("--out", required=True, metavar="FILE", help="output .npz file")
    p.add_argument("--samples", type=int_range(100, MAX_SAMPLES, "at least one movement"),
                   default=50_000, metavar="N",
                   help=f"total number of 100 Hz samples, 100 to {MAX_SAMPLES} (default 50000; "
                        "about 15 s per 50000)")
    p.add_argument("--test", type=int_range(0, MAX_SAMPLES - 1), default=None, metavar="N",
                   help="test-set samples, whole movements, fewer than --samples (default "
                        "10%% of --samples)")
    p.add_argument("--seed", type=seed_type, default=0, metavar="S",
                   help=f"random seed, 0 to {MAX_SEED} (default 0)")
    p.add_argument("--coulomb", action="store_true", help="simulate Coulomb friction")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Generate and save the data set; returns the exit code."""
    from .._progress import Progress
    from ..datasets import make_dataset, save_dataset
    from ..sim import SimulationError

    n = int(args.samples)
    n_test = n // 10 if args.test is None else int(args.test)
    t0 = time.perf_counter()
    try:
        output_file(args.out)
        if 0 < n_test < 100 or n - n_test < 100:
            raise UsageError(f"--test {n_test} of --samples {n}: the test and the training "
                             "split each need 0 or at least 100 samples (one movement); the "
                             "training split cannot be empty")
        with Progress(n * 10, "simulating", enabled=not args.quiet) as bar:
            ds = make_dataset(n_samples=n, seed=args.seed, n_test=n_test,
                              coulomb=args.coulomb, progress=bar.update)
        save_dataset(args.out, ds)
    except UsageError as exc:
        print(f"rlwpr dataset: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, SimulationError, OSError) as exc:
        print(f"rlwpr dataset: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return interrupted(f"rlwpr dataset: interrupted; no data set written ({args.out} "
                           "unchanged)")
    if not args.quiet:
        el = time.perf_counter() - t0
        print(
            f"wrote {args.out}: {len(ds)} samples ({len(ds.train)} train / {len(ds.test)} test, "
            f"{len(ds.movements)} movements) in {el:.1f} s"
        )
    return 0
