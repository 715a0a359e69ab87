"""``rlwpr reproduce``: run the paper's experiments E1-E3, E4 and the peers comparison, and
write a report folder.

Example: ``rlwpr reproduce --quick`` (a reduced run: 141-197 s wall on a quiet
2-core machine, 61-85 s of it compiling the kernels on first use; more when the cores
are shared) or ``rlwpr reproduce --out
report_full`` (the full run: about 30 minutes on a quiet 2-core machine, 1,825 s for
the 2026-12-21 code; 879 s for 0.2.0, before E1's RLWPR variants and the peers grew).
Hyper-parameters come from the versioned ``rlwpr/configs/paper.json``; ``--config
FILE`` deep-merges a variant over it. See
:mod:`rlwpr.experiments.reproduce`.
"""

from __future__ import annotations

import argparse
import datetime
import os
import sys
from typing import Any

from ._args import MAX_SEED, UsageError, interrupted, output_folder, seed_type


def register(subparsers: Any) -> None:
    """Add the ``reproduce`` sub-parser."""
    p = subparsers.add_parser(
        "reproduce",
        help="run the paper's E1-E3, E4 (actuator lag) and the peers comparison; write a "
             "report (report.md, PNGs, models, JSON)",
        description=(
            "Generate the PUMA 560 data set, run E1 (off-line learning: LWPR on 18 inputs vs "
            "RLWPR on 12, nMSE curves), E2 (Table II timings: RNE, RLWPR, RLWPR-NV) and E3 "
            "(adaptation under disturbances by feedback error learning), E4 (not in the paper: "
            "the PUMA 560 with actuator lag, where output feedback belongs) and the peers "
            "comparison (the learners a user would pick instead, on E1's task), then write "
            "report.md (our numbers beside the paper's), results.json, PNG figures and the "
            "trained models into a report folder. Seeded: a second run gives the same "
            "nMSE numbers."
        ),
    )
    p.add_argument("--quick", action="store_true",
                   help="reduced sizes (a smoke test: 141-197 s wall on a quiet 2-core machine, "
                        "61-85 s of it compiling on first use, more when the cores are "
                        "shared; the full run about 30 minutes); numbers are "
                        "not the paper's setting")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="report folder, created if missing (its parent must exist; an existing "
                        "folder is written into; default: reproduce_YYYYmmdd-HHMMSS)")
    p.add_argument("--config", default=None, metavar="FILE",
                   help="JSON file deep-merged over the shipped paper.json (unknown keys are "
                        "an error)")
    p.add_argument("--seed", type=seed_type, default=None, metavar="S",
                   help=f"random seed of data, training and disturbances, 0 to {MAX_SEED} "
                        "(default: the config's)")
    p.add_argument("--quiet", action="store_true", help="no progress bars or summaries")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the pipeline; returns the exit code (130 when interrupted)."""
    from ..experiments.reproduce import ConfigError, load_config, reproduce

    out = args.out or datetime.datetime.now().strftime("reproduce_%Y%m%d-%H%M%S")
    try:
        _, existed = output_folder(out)
        cfg = load_config(args.config, quick=args.quick)
    except (UsageError, ConfigError) as exc:
        print(f"rlwpr reproduce: error: {exc}", file=sys.stderr)
        return 2
    before = set(os.listdir(out)) if existed else set()
    if not args.quiet:
        print(f"{'writing into the existing' if existed else 'creating the'} report folder "
              f"{os.path.abspath(out)}", flush=True)
    try:
        reproduce(out, cfg, seed=args.seed, quiet=args.quiet)
    except KeyboardInterrupt:
        left = sorted(set(os.listdir(out)) - before) if os.path.isdir(out) else []
        if not existed and not left and os.path.isdir(out):
            os.rmdir(out)  # the empty folder this run created
        what = (f"left a partial report in {out} ({', '.join(left)}; the report is incomplete)"
                if left else f"nothing left ({out} {'unchanged' if existed else 'removed'})")
        return interrupted(f"rlwpr reproduce: interrupted; {what}")
    return 0
