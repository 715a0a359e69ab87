"""``rlwpr import LOG --out DATA.npz``: a robot log (CSV, .npz, ROS bag) → an rlwpr data set.

Example: ``rlwpr import arm_log.csv --out arm.npz --test 0.3``, then
``rlwpr train arm.npz --model lwpr --out arm_lwpr.npz``. What is done is
:func:`rlwpr.data.import_log` (the module docstring of
:mod:`rlwpr.data.importing`); the command prints what it recognised and did,
warns (stderr) about units that look wrong, and writes the file atomically
(Ctrl-C or an error leaves nothing).
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from ._args import UsageError, interrupted, output_file


def _fraction(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(v) and 0 <= v < 1):
        raise argparse.ArgumentTypeError(f"{v} is out of range: must be in [0, 1)")
    return v


def _gap(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(v) and 1 < v <= 1e6):
        raise argparse.ArgumentTypeError(f"{v} is out of range: must be in (1, 1e6]")
    return v


def register(subparsers: Any) -> None:
    """Add the ``import`` sub-parser."""
    from ..data.derivatives import DEFAULT_ESTIMATOR, ESTIMATORS
    from ..data.importing import DEFAULT_MAX_GAP

    p = subparsers.add_parser(
        "import",
        help="turn a robot log (CSV, .npz, ROS bag) into a data set (.npz)",
        description=(
            "Read a log of measured joint positions, velocities and torques (CSV with a "
            "header: t, q1..qN, qd1..qdN, tau1..tauN, optional qdd1..qddN and traj; an .npz "
            "with arrays of those names; a ROS 1 .bag or ROS 2 bag of sensor_msgs/JointState), "
            "drop stale (repeated) rows, split trajectories at gaps, estimate q̈ (and q̇ if "
            "only q is logged), hold out a test split and save an rlwpr data set."
        ),
    )
    p.add_argument("log", metavar="LOG", help="the log: .csv, .npz, .bag, ROS 2 bag folder, "
                   ".db3 or .mcap")
    p.add_argument("--out", required=True, metavar="FILE", help="output data set (.npz)")
    p.add_argument("--test", type=_fraction, default=0.0, metavar="FRACTION",
                   help="fraction held out as the test split, in [0, 1): whole trajectories "
                        "(the last ones) when the log has several, else the last part of the "
                        "time (default 0: no test split)")
    p.add_argument("--estimator", default=DEFAULT_ESTIMATOR, metavar="NAME[:KEY=VALUE,...]",
                   help=f"q̈ estimator: {', '.join(ESTIMATORS)} (default {DEFAULT_ESTIMATOR}; "
                        "parameters in Hz / s, e.g. butter-causal:cutoff_hz=20, "
                        "savgol:window_s=0.05,polyorder=2)")
    p.add_argument("--max-gap", type=_gap, default=DEFAULT_MAX_GAP, metavar="STEPS",
                   help=f"a time step longer than STEPS nominal steps splits a trajectory "
                        f"(default {DEFAULT_MAX_GAP:g})")
    for name, what in (("q", "joint positions"), ("qd", "joint velocities"),
                       ("qdd", "joint accelerations"), ("tau", "joint torques")):
        p.add_argument(f"--{name}", default=None, metavar="COLUMNS",
                       help=f"{what}: comma-separated CSV columns / an npz array, or a column "
                            "prefix followed by joint numbers")
    p.add_argument("--time", default=None, metavar="COLUMN", help="time column (s)")
    p.add_argument("--trajectory", default=None, metavar="COLUMN",
                   help="trajectory-id column")
    p.add_argument("--topic", default=None, metavar="TOPIC",
                   help="bag: the sensor_msgs/JointState topic (default: the only one)")
    p.add_argument("--joints", default=None, metavar="NAME,NAME,...",
                   help="bag: the joints, in order (default: the first message's names)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors and warnings")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Import and save; returns the exit code."""
    from ..data import ImportReport, import_log, save_dataset

    rep = ImportReport()
    try:
        output_file(args.out)
        joints = [j.strip() for j in args.joints.split(",")] if args.joints else None
        ds = import_log(args.log, estimator=args.estimator, test=args.test,
                        max_gap=args.max_gap, q=args.q, qd=args.qd, qdd=args.qdd, tau=args.tau,
                        time=args.time, trajectory=args.trajectory, topic=args.topic,
                        joints=joints, report=rep)
        for w in rep.warnings:
            print(f"rlwpr import: warning: {w}", file=sys.stderr)
        save_dataset(args.out, ds)
    except (UsageError, ValueError, OSError) as exc:
        print(f"rlwpr import: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return interrupted(f"rlwpr import: interrupted; no data set written ({args.out} "
                           "unchanged)")
    if not args.quiet:
        for line in rep.lines:
            print(line)
        print(f"wrote {args.out}: {len(ds)} samples, {ds.n_joints} joints, "
              f"{len(ds.movements)} movements ({len(ds.train)} train / {len(ds.test)} test)")
    return 0
