"""``rlwpr dataset``: generate a PUMA 560 reaching data set and save it (``.npz``).

Example: ``rlwpr dataset --out puma.npz --samples 50000 --seed 0``. The file
format is described in :mod:`rlwpr.datasets`. Needs the ``robot`` extra
(Pinocchio), imported only when the command runs.
"""

from __future__ import annotations

import argparse
import os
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
                        "about 45 s per 50000 on a busy 2-core machine)")
    p.add_argument("--test", type=int_range(0, MAX_SAMPLES - 1), default=None, metavar="N",
                   help="test-set samples, whole movements, 0 or at least 100, fewer than "
                        "--samples (default 10%% of --samples; 0 below 1000 samples)")
    p.add_argument("--seed", type=seed_type, default=0, metavar="S",
                   help=f"random seed, 0 to {MAX_SEED} (default 0)")
    p.add_argument("--coulomb", action="store_true", help="simulate Coulomb friction")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=run)


#: Fewest samples of a test split (one movement is 100-300 samples).
MIN_TEST = 100


def default_test(n: int) -> int:
    """Default test-split size for ``--samples n``: 10 %, or 0 when 10 % would be less
    than one movement's :data:`MIN_TEST` samples (the documented minimum ``--samples
    100`` then gives a training set only, with no error about a ``--test`` never given)."""
    t = n // 10
    return t if t >= MIN_TEST else 0


def run(args: argparse.Namespace) -> int:
    """Generate and save the data set; returns the exit code."""
    from .._progress import Progress
    from ..datasets import make_dataset, save_dataset
    from ..sim import SimulationError

    n = int(args.samples)
    n_test = default_test(n) if args.test is None else int(args.test)
    t0 = time.perf_counter()
    existed = os.path.exists(args.out)
    try:
        output_file(args.out, suffix=".npz", what="the data set")
        if 0 < n_test < 100 or n - n_test < 100:
            raise UsageError(f"--test {n_test} of --samples {n}: the test and the training "
                             "split each need 0 or at least 100 samples (one movement); the "
                             "training split cannot be empty")
        if not args.quiet:
            print(f"simulating {n} samples at 100 Hz ({n * 10} steps of the 1 kHz control "
                  "loop)" + ("" if n_test else "; no test split (" + (
                      "--test 0" if args.test is not None else
                      f"the default below {10 * MIN_TEST} samples; --test N for one") + ")"),
                  file=sys.stderr)
        with Progress(n * 10, "1 kHz steps", enabled=not args.quiet) as bar:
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
        left = f"{args.out} unchanged" if existed else f"{args.out} not created"
        return interrupted(f"rlwpr dataset: interrupted; no data set written ({left})")
    if not args.quiet:
        el = time.perf_counter() - t0
        print(
            f"wrote {args.out}: {len(ds)} samples ({len(ds.train)} train / {len(ds.test)} test, "
            f"{len(ds.movements)} movements) in {el:.1f} s"
        )
    return 0
