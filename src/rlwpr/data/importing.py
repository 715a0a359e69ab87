"""A robot log → an rlwpr data set: cleaning, q̈ estimation, the split (``rlwpr import``).

:func:`import_log` reads a log (:func:`rlwpr.data.logs.read_log`) and
:func:`dataset_from_log` turns it into a :class:`~rlwpr.data.format.Dataset`
with fields ``t``, ``movement``, ``is_test``, ``q``, ``qd``, ``qdd``, ``tau``.
In order:

1. **Trajectories.** Rows are grouped by the trajectory id (if the log has one;
   else the whole log is one trajectory), in the order ids first appear.
   Within a trajectory time must not decrease (else refused, naming the row).
2. **Stale rows.** A row whose every logged value (q, q̇, q̈, τ) equals the
   previous row's bit for bit is a logger repeat: dropped (counted). A row
   with the previous row's stamp and other values is dropped too (counted as a
   repeated stamp): two values for one instant.
3. **Time base.** The nominal step ``dt`` is the median stamp difference; the
   jitter (largest and rms |Δt − dt| / dt) is reported. A difference larger
   than ``max_gap`` × dt (default 4) is a gap: the trajectory is split there
   into segments (each segment is one ``movement``). A segment shorter than the
   estimator's window is dropped (counted); a whole *trajectory* shorter than
   it is refused.
4. **Derivatives.** q̈ is read if logged (source "measured"), else estimated
   from q̇ per segment by the named estimator (:mod:`rlwpr.data.derivatives`;
   source "estimated", the method stored); q̇ likewise from q if not logged.
5. **Units.** Warnings (not errors) when |q| exceeds 4π (degrees?), when q̇
   disagrees with the derivative of q by more than 2× (degrees, or time in
   ms?), or when the sample rate is outside 1 Hz–100 kHz.
6. **Split** (``test`` fraction): with several trajectories, the last
   ``max(1, round(test · n))`` trajectories in log order are held out whole;
   with one, the last ``test`` fraction of its samples (the held-out part is
   its own movement, so no sequence crosses the split). Stored in ``is_test``
   and described in ``generation["split"]``.

What was done is returned as an :class:`ImportReport` (its ``lines`` are what
``rlwpr import`` prints).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .derivatives import DEFAULT_ESTIMATOR, Estimator, estimator
from .format import Dataset, FieldInfo
from .logs import Log, LogError, read_log

__all__ = ["ImportReport", "dataset_from_log", "import_log"]

FloatArray = NDArray[np.float64]
#: Default gap threshold, in nominal time steps.
DEFAULT_MAX_GAP = 4.0
_UNITS = {"q": "rad", "qd": "rad/s", "qdd": "rad/s^2", "tau": "N m"}
_DESCRIPTIONS = {"q": "joint positions", "qd": "joint velocities",
                 "qdd": "joint accelerations", "tau": "joint torques"}


@dataclass
class ImportReport:
    """What an import found and did: ``lines`` (recognised columns, counts, split) and
    ``warnings`` (units that look wrong), and the counts as ``stats``."""

    lines: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)


def import_log(
    path: str | os.PathLike[str],
    *,
    estimator: str | Estimator = DEFAULT_ESTIMATOR,
    test: float = 0.0,
    max_gap: float = DEFAULT_MAX_GAP,
    q: str | None = None,
    qd: str | None = None,
    qdd: str | None = None,
    tau: str | None = None,
    time: str | None = None,
    trajectory: str | None = None,
    topic: str | None = None,
    joints: Sequence[str] | None = None,
    report: ImportReport | None = None,
) -> Dataset:
    """Read the robot log at ``path`` and return it as a data set (module docstring).

    Args:
        path: ``.csv``, ``.npz``, ``.bag`` (ROS 1), a ROS 2 bag folder, ``.db3``, ``.mcap``.
        estimator: q̈ (and q̇) estimator, a name of
            :data:`rlwpr.data.derivatives.ESTIMATORS` or ``"name:key=value,..."``.
        test: fraction held out as the test split, in [0, 1).
        max_gap: a stamp difference above ``max_gap`` nominal steps splits a trajectory.
        q, qd, qdd, tau, time, trajectory: column (or array) names overriding the
            conventional ones (see :mod:`rlwpr.data.logs`).
        topic, joints: the JointState topic and joint order of a bag.
        report: filled with what was recognised and done, if given.

    Raises:
        ValueError (:class:`rlwpr.data.logs.LogError`): the log cannot be imported
            as asked; the message says why in one line.
    """
    est = estimator if isinstance(estimator, Estimator) else _estimator(estimator)
    _check_test(test)
    if not (math.isfinite(max_gap) and max_gap > 1):
        raise LogError(f"max_gap must be > 1 (nominal steps), got {max_gap}")
    log = read_log(path, q=q, qd=qd, qdd=qdd, tau=tau, time=time, trajectory=trajectory,
                   topic=topic, joints=joints)
    return dataset_from_log(log, estimator=est, test=test, max_gap=max_gap, report=report,
                            name=os.path.basename(os.fspath(path).rstrip("/")))


def _estimator(spec: str) -> Estimator:
    try:
        return estimator(spec)
    except ValueError as exc:
        raise LogError(f"estimator: {exc}") from None


def _check_test(test: float) -> None:
    if not (isinstance(test, int | float) and math.isfinite(test) and 0 <= test < 1):
        raise LogError(f"test fraction must be in [0, 1), got {test!r}")


def dataset_from_log(
    log: Log,
    *,
    estimator: str | Estimator = DEFAULT_ESTIMATOR,
    test: float = 0.0,
    max_gap: float = DEFAULT_MAX_GAP,
    report: ImportReport | None = None,
    name: str = "",
) -> Dataset:
    """Clean, differentiate and split a :class:`~rlwpr.data.logs.Log` (module docstring)."""
    est = estimator if isinstance(estimator, Estimator) else _estimator(estimator)
    _check_test(test)
    rep = report if report is not None else ImportReport()
    where = name or log.source
    if log.q is None:
        raise LogError(f"{where}: no joint positions (q1..qN, or --q)")
    if log.tau is None:
        raise LogError(f"{where}: no joint torques (tau1..tauN, or --tau)")
    n_rows, n_j = len(log.t), log.n_joints
    rep.lines.append(f"read {n_rows} rows, {n_j} joints from {log.source}: "
                     + "; ".join(f"{k} <- {v}" for k, v in log.recognised.items()))
    logged = {k: getattr(log, k) for k in ("q", "qd", "qdd", "tau")}
    channels = np.hstack([a for a in logged.values() if a is not None])
    traj = log.trajectory if log.trajectory is not None else np.zeros(n_rows, np.int64)
    ids, first = np.unique(traj, return_index=True)
    traj_order = ids[np.argsort(first)]

    keep = np.ones(n_rows, bool)
    n_stale = n_dup_stamp = 0
    groups = []  # (trajectory id, row indices after cleaning)
    for tid in traj_order:
        rows = np.flatnonzero(traj == tid)
        t = log.t[rows]
        dt = np.diff(t)
        if np.any(dt < 0):
            k = int(np.flatnonzero(dt < 0)[0])
            tr = f" of trajectory {tid}" if log.trajectory is not None else ""
            raise LogError(f"{where}: time is not sorted{tr}: row {rows[k + 1] + 1} has t = "
                           f"{t[k + 1]:.9g} s after t = {t[k]:.9g} s (row {rows[k] + 1})")
        same = np.all(channels[rows[1:]] == channels[rows[:-1]], axis=1)
        stale = np.zeros(len(rows), bool)
        stale[1:] = same
        # a repeated stamp with other values: keep the first value for that instant
        dup = np.zeros(len(rows), bool)
        dup[1:] = (dt == 0) & ~same
        n_stale += int(stale.sum())
        n_dup_stamp += int(dup.sum())
        # a stale row repeats the last fresh one; compare with the last kept row, not the
        # previous (possibly also stale) one — equal by construction, so the mask is enough
        keep[rows[stale | dup]] = False
        groups.append((int(tid), rows[~(stale | dup)]))
    kept_dt = np.concatenate([np.diff(log.t[r]) for _, r in groups if len(r) > 1] or
                             [np.zeros(0)])
    kept_dt = kept_dt[kept_dt > 0]
    if len(kept_dt) == 0:
        raise LogError(f"{where}: fewer than two distinct time stamps")
    dt0 = float(np.median(kept_dt))
    fs = 1.0 / dt0
    need = est.min_samples(fs)
    rep.lines.append(f"time: nominal step {dt0:.6g} s ({fs:.6g} Hz, median); "
                     f"{n_stale} stale (repeated) rows dropped; {n_dup_stamp} rows with a "
                     "repeated time stamp dropped")

    segments = []  # (trajectory id, row indices)
    n_gaps = n_short = short_rows = 0
    for tid, rows in groups:
        if len(rows) < need:
            raise LogError(f"{where}: trajectory {tid} has {len(rows)} samples after "
                           f"cleaning, shorter than the {est.name} estimator's window of "
                           f"{need} samples at {fs:.4g} Hz; choose a shorter estimator "
                           "window (e.g. --estimator savgol:window_s=...) or drop it")
        dt = np.diff(log.t[rows])
        cuts = np.flatnonzero(dt > max_gap * dt0) + 1
        n_gaps += len(cuts)
        for seg in np.split(rows, cuts):
            if len(seg) < need:
                n_short += 1
                short_rows += len(seg)
                continue
            segments.append((tid, seg))
    in_seg = np.concatenate([np.diff(log.t[s]) for _, s in segments])
    rel = np.abs(in_seg - dt0) / dt0
    jitter = {"max": float(rel.max()) if len(rel) else 0.0,
              "rms": float(np.sqrt(np.mean(rel**2))) if len(rel) else 0.0,
              "steps_off_by_more_than_1pct": int((rel > 0.01).sum())}
    rep.lines.append(f"time: jitter max {jitter['max']:.3g}, rms {jitter['rms']:.3g} of the "
                     f"step ({jitter['steps_off_by_more_than_1pct']} steps off by > 1 %); "
                     f"{n_gaps} gap(s) > {max_gap:g} steps split trajectories; {n_short} "
                     f"segment(s) ({short_rows} rows) shorter than the estimator's window "
                     f"({need} samples) dropped")

    # derivatives per segment
    qd_all = np.empty((n_rows, n_j))
    qdd_all = np.empty((n_rows, n_j))
    for _, seg in segments:
        t = log.t[seg]
        try:
            qd_seg = log.qd[seg] if log.qd is not None else est.derivative(t, log.q[seg])
            qdd_seg = log.qdd[seg] if log.qdd is not None else est.derivative(t, qd_seg)
        except ValueError as exc:
            raise LogError(f"{where}: {exc}") from None
        qd_all[seg], qdd_all[seg] = qd_seg, qdd_seg
    method = est.describe(fs)
    infos = {}
    for k in ("q", "qd", "qdd", "tau"):
        col = log.recognised.get(k, "")
        if logged[k] is not None:
            infos[k] = FieldInfo(f"{_DESCRIPTIONS[k]}, as logged", _UNITS[k], "measured",
                                 f"logged ({col})")
        else:
            base = "q" if k == "qd" else ("qd" if logged["qd"] is not None else "qd (estimated)")
            infos[k] = FieldInfo(f"{_DESCRIPTIONS[k]}, estimated from {base}", _UNITS[k],
                                 "estimated", method)
    rep.lines.append("derivatives: " + ("; ".join(
        f"{k} estimated by {method}" for k in ("qd", "qdd") if logged[k] is None) or
        "qd and qdd logged, none estimated"))

    order = np.concatenate([s for _, s in segments])
    movement = np.concatenate([np.full(len(s), i, np.int64) for i, (_, s) in
                               enumerate(segments)])
    seg_traj = [tid for tid, _ in segments]
    is_test = np.zeros(len(order), bool)
    split: dict[str, Any] = {"test_fraction": float(test)}
    n_traj = len(groups)
    if test > 0:
        if n_traj >= 2:
            k = max(1, round(test * n_traj))
            if k >= n_traj:
                raise LogError(f"{where}: --test {test:g} of {n_traj} trajectories leaves no "
                               "training trajectory")
            held = [tid for tid, _ in groups[-k:]]
            is_test = np.isin(np.repeat(seg_traj, [len(s) for _, s in segments]), held)
            split.update(method="whole trajectories: the last k in log order", k=k,
                         test_trajectories=held)
        else:
            n_test = math.ceil(test * len(order))
            if n_test < need or len(order) - n_test < need:
                raise LogError(f"{where}: --test {test:g} leaves a split shorter than the "
                               f"estimator's window ({need} samples)")
            is_test[len(order) - n_test:] = True
            # the held-out tail is its own movement: no sequence crosses the split
            b = len(order) - n_test
            if movement[b] == movement[b - 1]:
                movement[b:] += 1
                m = int(movement[b - 1])
                seg_traj.insert(m + 1, seg_traj[m])
            split.update(method="last fraction of the time", t_split_s=float(log.t[order[b]]))
    else:
        split["method"] = "none (no test split)"
    split["n_test"] = int(is_test.sum())
    split["n_train"] = int((~is_test).sum())
    rep.lines.append(f"split: {split['method']}; {split['n_train']} train / "
                     f"{split['n_test']} test samples"
                     + (f" (test trajectories {split['test_trajectories']})"
                        if "test_trajectories" in split else ""))

    data = {"t": log.t[order].astype(np.float64), "movement": movement, "is_test": is_test,
            "q": log.q[order], "qd": qd_all[order], "qdd": qdd_all[order], "tau": log.tau[order]}
    rep.warnings.extend(_unit_warnings(log, data, fs, segments))
    stats = {"rows_read": n_rows, "stale_rows_dropped": n_stale,
             "repeated_stamps_dropped": n_dup_stamp, "gaps_split": n_gaps,
             "short_segments_dropped": n_short, "short_segment_rows_dropped": short_rows,
             "samples": len(order), "trajectories": n_traj,
             "movements": int(movement.max()) + 1}
    rep.stats.update(stats)
    generation = {
        "source": "robot log",
        "log": name or log.source,
        "log_format": log.source.split(" ")[0],
        "recognised": dict(log.recognised),
        "joint_names": log.joint_names,
        "estimator": {"name": est.name, "params": dict(est.params), "method": method,
                      "causal": est.causal},
        "sample_rate_hz": fs,
        "dt_nominal_s": dt0,
        "max_gap_steps": float(max_gap),
        "jitter": jitter,
        **stats,
        "movement_trajectory": [int(v) for v in seg_traj],
        "split": split,
        "warnings": list(rep.warnings),
    }
    return Dataset(data, generation, infos, {"inputs": "q,qd,qdd", "target": "tau"})


def _unit_warnings(log: Log, data: dict[str, FloatArray], fs: float,
                   segments: list[tuple[int, NDArray[np.int64]]]) -> list[str]:
    out = []
    qmax = float(np.abs(data["q"]).max())
    if qmax > 4 * np.pi:
        out.append(f"|q| reaches {qmax:.4g}: more than 4π rad; are the positions in degrees? "
                   "(rlwpr expects rad)")
    if log.qd is not None:
        # the logged q̇ against the central difference of the logged q
        num = den = 0.0
        for _, s in segments:
            g = np.gradient(log.q[s], log.t[s], axis=0)
            num += float(np.sum(g * log.qd[s]))
            den += float(np.sum(log.qd[s] ** 2))
        if den > 0 and num != 0:
            ratio = num / den
            if not 0.5 <= ratio <= 2.0:
                out.append(f"the derivative of q is {ratio:.3g} × the logged qd (expected "
                           "≈ 1): q and qd in different units, or time not in seconds?")
    if not 1.0 <= fs <= 1e5:
        out.append(f"sample rate {fs:.4g} Hz is outside 1 Hz-100 kHz: is the time in seconds?")
    tmax = float(np.abs(data["tau"]).max())
    if tmax > 1e4:
        out.append(f"|tau| reaches {tmax:.4g}: are the torques in N m?")
    return out
