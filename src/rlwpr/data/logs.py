"""Reading robot logs into columns: CSV, ``.npz``, ROS 1 and ROS 2 bags of JointState.

:func:`read_log` returns a :class:`Log`: the time stamps, an optional
trajectory id, and (n, N) arrays of joint positions q, velocities q̇,
accelerations q̈ and torques τ as they were logged (q̇, q̈ may be absent), plus
what was recognised (which column or array or topic gave which field). It does
not clean or differentiate anything (that is :mod:`rlwpr.data.importing`).

Conventional names, recognised with no options (case-insensitive):

===========  =====================================================
field        CSV columns / ``.npz`` arrays
===========  =====================================================
time         ``t`` or ``time`` (s)
q            ``q1..qN`` (or ``q0..q{N-1}``, ``q_1``…); npz: ``q`` (n, N)
qd           ``qd1..qdN`` or ``dq1..dqN``; npz: ``qd`` or ``dq``
tau          ``tau1..tauN`` or ``effort1..effortN``; npz: ``tau`` or ``effort``
qdd          optional ``qdd1..qddN`` or ``ddq1..``; npz: ``qdd`` or ``ddq``
trajectory   optional ``traj`` or ``trajectory`` (an integer id per row)
===========  =====================================================

Options name other columns: a comma-separated list of column names, or one
prefix followed by joint numbers (``--q pos_`` finds ``pos_1``, ``pos_2``, …).

ROS bags (``.bag``: ROS 1; a ROS 2 bag folder, ``.db3`` or ``.mcap``) are read
with the ``rosbags`` library (``pip install 'rlwpr[ros]'``): the messages of one
``sensor_msgs/msg/JointState`` topic (``topic``; by default the only one), the
header stamp as time, relative to the first message (the record times when every
stamp is zero), position →
q, velocity → q̇, effort → τ, in the order of ``joints`` (default the names of
the first message). One bag is one trajectory.
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["JOINT_FIELDS", "Log", "LogError", "read_log"]

FloatArray = NDArray[np.float64]

#: Joint-space fields of a log → conventional prefixes (first is canonical).
JOINT_FIELDS: dict[str, tuple[str, ...]] = {
    "q": ("q",),
    "qd": ("qd", "dq"),
    "qdd": ("qdd", "ddq"),
    "tau": ("tau", "effort"),
}
_TIME = ("t", "time")
_TRAJ = ("traj", "trajectory")
_MAX_BYTES = 4 << 30
#: Longest header line of a CSV log (characters).
_MAX_HEADER = 1 << 20


class LogError(ValueError):
    """A log that cannot be read as asked (the message says what and where)."""


@dataclass
class Log:
    """Columns of a robot log, as logged: ``t`` (n,), ``trajectory`` (n,) int64 or None,
    ``q``/``qd``/``qdd``/``tau`` (n, N) float64 or None; ``recognised`` maps each field to
    where it came from (column names, array name or topic)."""

    t: FloatArray
    q: FloatArray | None
    qd: FloatArray | None
    qdd: FloatArray | None
    tau: FloatArray | None
    trajectory: NDArray[np.int64] | None = None
    recognised: dict[str, str] = field(default_factory=dict)
    source: str = ""
    joint_names: list[str] | None = None

    @property
    def n_joints(self) -> int:
        """Number of joints N."""
        return int(next(a for a in (self.q, self.qd, self.tau) if a is not None).shape[1])


def _kind(path: str) -> str:
    low = path.lower()
    if os.path.isdir(path):
        if os.path.exists(os.path.join(path, "metadata.yaml")):
            return "ros2"
        raise LogError(f"{path}: is a folder but not a ROS 2 bag (no metadata.yaml)")
    for ext, kind in ((".csv", "csv"), (".txt", "csv"), (".npz", "npz"), (".bag", "ros1"),
                      (".db3", "ros2"), (".mcap", "ros2")):
        if low.endswith(ext):
            return kind
    raise LogError(f"{path}: unknown log type; expected .csv, .npz, .bag (ROS 1), a ROS 2 "
                   "bag folder, .db3 or .mcap")


def read_log(
    path: str | os.PathLike[str],
    *,
    q: str | None = None,
    qd: str | None = None,
    qdd: str | None = None,
    tau: str | None = None,
    time: str | None = None,
    trajectory: str | None = None,
    topic: str | None = None,
    joints: Sequence[str] | None = None,
) -> Log:
    """Read a robot log (see the module docstring); raises :class:`LogError` with one
    line naming what is missing or wrong."""
    p = os.fspath(path)
    if not os.path.exists(p):
        raise LogError(f"{p}: no such file")
    kind = _kind(p)
    if not os.path.isdir(p):  # a FIFO would block the open, /dev/zero stream for ever,
        # /proc/self/mem fail with EIO: regular, readable files only
        from .._files import read_head

        read_head(p, lambda msg: LogError(f"{p}: cannot be read as a log: {msg}"))
    if kind in ("csv", "npz") and os.path.getsize(p) > _MAX_BYTES:
        raise LogError(f"{p}: larger than {_MAX_BYTES >> 30} GiB")
    names = {"q": q, "qd": qd, "qdd": qdd, "tau": tau, "time": time, "trajectory": trajectory}
    if kind == "csv":
        return _read_csv(p, names)
    if kind == "npz":
        return _read_npz(p, names)
    if any(v is not None for v in names.values()):
        raise LogError("--q/--qd/--qdd/--tau/--time/--trajectory name CSV columns or npz "
                       "arrays; a bag is chosen by --topic and --joints")
    return _read_bag(p, kind, topic, joints)


# --------------------------------------------------------------------------- CSV


def _match_prefix(columns: list[str], prefix: str) -> list[str]:
    """Columns PREFIX<k> (optionally PREFIX_<k>) for consecutive k from 0 or 1, in order."""
    pat = re.compile(re.escape(prefix.lower()) + r"_?(\d+)$")
    found = {}
    for c in columns:
        m = pat.fullmatch(c.lower())
        if m:
            found[int(m.group(1))] = c
    if not found:
        return []
    start = 0 if 0 in found else 1
    out = []
    k = start
    while k in found:
        out.append(found[k])
        k += 1
    if len(out) != len(found):
        missing = sorted(set(range(start, max(found) + 1)) - set(found))
        raise LogError(f"columns {prefix}<k>: {prefix}{missing[0]} is missing "
                       f"(found {', '.join(found[i] for i in sorted(found))})")
    return out


def _columns_for(columns: list[str], name: str, given: str | None) -> tuple[list[str], str]:
    """The columns of joint field ``name`` (given by an option, or conventional)."""
    if given is not None:
        parts = [s.strip() for s in given.split(",") if s.strip()]
        if len(parts) > 1 or (parts and parts[0] in columns):
            absent = [c for c in parts if c not in columns]
            if absent:
                raise LogError(f"--{name}: no column(s) {', '.join(absent)} in the header "
                               f"({', '.join(columns)})")
            return parts, f"--{name}"
        cols = _match_prefix(columns, parts[0] if parts else "")
        if not cols:
            raise LogError(f"--{name} {given}: no column of that name or prefix in the header "
                           f"({', '.join(columns)})")
        return cols, f"--{name}"
    for prefix in JOINT_FIELDS[name]:
        cols = _match_prefix(columns, prefix)
        if cols:
            return cols, "conventional"
    return [], ""


def _one_column(columns: list[str], what: str, given: str | None, conventional: Sequence[str]
                ) -> str | None:
    if given is not None:
        if given not in columns:
            raise LogError(f"--{what}: no column {given!r} in the header ({', '.join(columns)})")
        return given
    low = {c.lower(): c for c in columns}
    return next((low[c] for c in conventional if c in low), None)


def _read_csv(p: str, names: dict[str, str | None]) -> Log:
    import csv

    with open(p, newline="", encoding="utf-8", errors="replace") as f:
        head = f.readline(_MAX_HEADER + 1)  # bounded: a file without line breaks is refused
    if len(head) > _MAX_HEADER:
        raise LogError(f"{p}: the first line (the header) is longer than {_MAX_HEADER} "
                       "characters; not a CSV log")
    if head.startswith("\ufeff"):
        head = head[1:]
    if "\x00" in head:
        raise LogError(f"{p}: the header holds NUL characters (a binary file, or a CSV in "
                       "UTF-16: save it as UTF-8)")
    if not head.strip():
        raise LogError(f"{p}: empty file, or no header row")
    columns = [c.strip() for c in next(csv.reader([head]))]
    if any(not c for c in columns):
        raise LogError(f"{p}: the header has an empty column name ({head.strip()[:200]})")
    if len(set(columns)) != len(columns):
        dup = sorted({c for c in columns if columns.count(c) > 1})
        raise LogError(f"{p}: repeated column name(s) {', '.join(dup)} in the header")
    if all(_is_number(c) for c in columns):
        raise LogError(f"{p}: the first row is numbers, not a header; the CSV needs a header "
                       "row naming the columns (t, q1.., qd1.., tau1..)")
    tcol = _one_column(columns, "time", names["time"], _TIME)
    if tcol is None:
        raise LogError(f"{p}: no time column (t or time; --time NAME) among "
                       f"{', '.join(columns)}")
    fields: dict[str, list[str]] = {}
    how: dict[str, str] = {}
    for k in JOINT_FIELDS:
        cols, h = _columns_for(columns, k, names[k])
        if cols:
            fields[k], how[k] = cols, h
    trcol = _one_column(columns, "trajectory", names["trajectory"], _TRAJ)
    _check_fields(p, fields)
    try:
        with warnings.catch_warnings():  # a header alone: the error below says so
            warnings.filterwarnings("ignore", "loadtxt: input contained no data",
                                    UserWarning)
            table = np.loadtxt(p, delimiter=",", skiprows=1, dtype=np.float64, ndmin=2,
                               encoding="utf-8")
    except ValueError as exc:
        raise LogError(f"{p}: {_csv_problem(p, len(columns), exc)}") from None
    if table.shape[0] == 0:
        raise LogError(f"{p}: no data rows after the header")
    if table.shape[1] != len(columns):
        raise LogError(f"{p}: rows have {table.shape[1]} values, the header names "
                       f"{len(columns)} columns")
    idx = {c: i for i, c in enumerate(columns)}
    used = [tcol, *(c for cols in fields.values() for c in cols)] + ([trcol] if trcol else [])
    _check_nan(p, table[:, [idx[c] for c in used]], [c for c in used], row_offset=2)
    rec = {"time": tcol, **{k: _span(v) + ("" if how[k] == "conventional" else f" ({how[k]})")
                            for k, v in fields.items()}}
    traj = None
    if trcol:
        traj = _trajectory_ids(p, table[:, idx[trcol]], trcol)
        rec["trajectory"] = trcol
    arrays = {k: np.ascontiguousarray(table[:, [idx[c] for c in fields[k]]]) if k in fields
              else None for k in JOINT_FIELDS}
    return Log(t=np.ascontiguousarray(table[:, idx[tcol]]), trajectory=traj, recognised=rec,
               source=f"csv {os.path.basename(p)}", **arrays)


def _span(cols: list[str]) -> str:
    return cols[0] if len(cols) == 1 else f"{cols[0]}..{cols[-1]}"


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _csv_problem(p: str, n_cols: int, exc: Exception) -> str:
    """Locate the first malformed row for a one-line message (loadtxt's is vague)."""
    import csv

    with open(p, newline="", encoding="utf-8", errors="replace") as f:
        r = csv.reader(f)
        next(r, None)
        for line, row in enumerate(r, start=2):
            if len(row) != n_cols:
                return (f"line {line} has {len(row)} values, the header names {n_cols} "
                        "columns")
            for c, v in enumerate(row):
                if not _is_number(v.strip()):
                    return f"line {line}, column {c + 1}: {v.strip()!r} is not a number"
    return str(exc).splitlines()[0]


def _check_nan(p: str, values: FloatArray, names: list[str], row_offset: int,
               unit: str = "lines") -> None:
    """Refuse NaN or inf, naming the first rows (``unit`` and number: a CSV's lines from
    ``row_offset``; an array's rows or a bag's messages from 0) and the columns."""
    bad = ~np.isfinite(values)
    if bad.any():
        rows = np.flatnonzero(bad.any(axis=1))
        cols = sorted({names[j] for j in np.flatnonzero(bad.any(axis=0))})
        where = ", ".join(str(int(r) + row_offset) for r in rows[:5])
        more = f" and {len(rows) - 5} more" if len(rows) > 5 else ""
        cmore = f" and {len(cols) - 8} more" if len(cols) > 8 else ""
        raise LogError(f"{p}: {len(rows)} row(s) with NaN or inf ({unit} {where}{more}; "
                       f"columns {', '.join(cols[:8])}{cmore}); remove or fill them first")


def _trajectory_ids(p: str, col: FloatArray, name: str) -> NDArray[np.int64]:
    if np.any(col != np.round(col)):
        raise LogError(f"{p}: trajectory column {name!r} holds non-integer values")
    return col.astype(np.int64)


def _check_fields(p: str, fields: dict[str, Any]) -> None:
    if "q" not in fields and "qd" not in fields:
        raise LogError(f"{p}: no joint positions (q1..qN, or --q) and no velocities "
                       "(qd1..qdN / dq1..dqN, or --qd)")
    if "tau" not in fields:
        raise LogError(f"{p}: no joint torques (tau1..tauN / effort1..effortN, or --tau)")
    widths = {k: len(v) if isinstance(v, list) else v for k, v in fields.items()}
    if len(set(widths.values())) != 1:
        desc = ", ".join(f"{k}: {widths[k]}" + (f" ({_span(v)})" if isinstance(v, list)
                                                 else "") for k, v in fields.items())
        raise LogError(f"{p}: the joint fields have different numbers of joints ({desc}): "
                       "a column is missing, or name the columns with --q/--qd/--qdd/--tau")


# --------------------------------------------------------------------------- npz


def _read_npz(p: str, names: dict[str, str | None]) -> Log:
    from .._files import NpzReader

    try:
        with NpzReader(p, "robot log") as z:
            avail = sorted(z.names)
            low = {a.lower(): a for a in avail}

            def pick(given: str | None, conventional: Sequence[str], what: str) -> str | None:
                if given is not None:
                    if given not in z.names:
                        raise LogError(f"--{what}: no array {given!r} in {p} "
                                       f"({', '.join(avail)})")
                    return given
                return next((low[c] for c in conventional if c in low), None)

            tname = pick(names["time"], _TIME, "time")
            if tname is None:
                raise LogError(f"{p}: no time array (t or time; --time NAME) among "
                               f"{', '.join(avail)}")
            t = z.read(tname, None, (None,)).astype(np.float64)
            n = len(t)
            arrays: dict[str, FloatArray | None] = {}
            rec = {"time": tname}
            for k, conv in JOINT_FIELDS.items():
                a = pick(names[k], conv, k)
                if a is None:
                    arrays[k] = None
                    continue
                v = z.read(a, None, (None, None))
                if v.shape[0] != n or v.dtype.kind not in "fiu":
                    raise LogError(f"{p}: array {a!r} has shape {v.shape} / dtype {v.dtype}; "
                                   f"expected ({n}, N) numbers like {tname!r}")
                arrays[k] = np.ascontiguousarray(v, dtype=np.float64)
                rec[k] = a
            trname = pick(names["trajectory"], _TRAJ, "trajectory")
            traj = None
            if trname is not None:
                col = z.read(trname, None, (n,)).astype(np.float64)
                rec["trajectory"] = trname
    except LogError:
        raise
    except ValueError as exc:
        raise LogError(str(exc)) from None
    _check_fields(p, {k: v.shape[1] for k, v in arrays.items() if v is not None})
    used = [("t", t[:, None])] + [(k, v) for k, v in arrays.items() if v is not None]
    if trname is not None:
        used.append(("trajectory", col[:, None]))
    _check_nan(p, np.hstack([v for _, v in used]),
               [k for k, v in used for _ in range(v.shape[1])], row_offset=0,
               unit="rows (from 0)")
    if trname is not None:
        traj = _trajectory_ids(p, col, trname)
    return Log(t=np.ascontiguousarray(t), trajectory=traj, recognised=rec,
               source=f"npz {os.path.basename(p)}", **arrays)


# --------------------------------------------------------------------------- ROS bags

_JOINT_STATE = ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")


def _read_bag(p: str, kind: str, topic: str | None, joints: Sequence[str] | None) -> Log:
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ModuleNotFoundError as exc:  # a clear message naming the extra
        raise ModuleNotFoundError("reading ROS bags needs the 'rosbags' package "
                                  "(pip install 'rlwpr[ros]')", name="rosbags") from exc
    path = p
    if kind == "ros2" and os.path.isfile(p):
        folder = os.path.dirname(os.path.abspath(p))
        if os.path.exists(os.path.join(folder, "metadata.yaml")):
            path = folder
    from pathlib import Path

    store = get_typestore(Stores.ROS1_NOETIC if kind == "ros1" else Stores.ROS2_HUMBLE)
    try:
        with AnyReader([Path(path)], default_typestore=store) as reader:
            states = [c for c in reader.connections if c.msgtype in _JOINT_STATE]
            topics = sorted({c.topic for c in reader.connections})
            listing = ", ".join(f"{c.topic} ({c.msgtype})" for c in reader.connections)
            if topic is None:
                names = sorted({c.topic for c in states})
                if len(names) != 1:
                    raise LogError(f"{p}: {'no' if not names else 'several'} "
                                   f"sensor_msgs/JointState topic(s); choose with --topic "
                                   f"(topics: {listing or 'none'})")
                topic = names[0]
            conns = [c for c in states if c.topic == topic]
            if not conns:
                raise LogError(f"{p}: no sensor_msgs/JointState topic {topic!r} "
                               f"(topics: {', '.join(topics) or 'none'})")
            rows_t, rows_q, rows_qd, rows_tau, rows_rec = [], [], [], [], []
            order: list[str] | None = list(joints) if joints else None
            for conn, stamp_ns, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                names_m = list(msg.name)
                if len(set(names_m)) != len(names_m):
                    dup = sorted({j for j in names_m if names_m.count(j) > 1})
                    raise LogError(f"{p}: the message at {stamp_ns} ns has repeated joint "
                                   f"name(s) {', '.join(dup)} (names: {', '.join(names_m)})")
                if order is None:
                    order = names_m
                try:
                    idx = [names_m.index(j) for j in order]
                except ValueError:
                    absent = [j for j in order if j not in names_m]
                    raise LogError(f"{p}: joint(s) {', '.join(absent)} not in the message at "
                                   f"{stamp_ns} ns (names: {', '.join(names_m)})") from None
                st = msg.header.stamp
                ns = int(st.sec) * 1_000_000_000 + int(getattr(st, "nanosec", None) or
                                                       getattr(st, "nsec", 0) or 0)
                rows_t.append(ns)
                rows_rec.append(int(stamp_ns))
                for rows, arr in ((rows_q, msg.position), (rows_qd, msg.velocity),
                                  (rows_tau, msg.effort)):
                    a = np.asarray(arr, dtype=np.float64)
                    rows.append(a[idx] if len(a) == len(names_m) else None)
    except LogError:
        raise
    except Exception as exc:  # rosbags raises its own error classes for corrupt bags
        # one line: rosbags' messages can quote whole multi-line message definitions
        why = " ".join(str(exc).split())
        why = why if len(why) <= 300 else why[:300] + " ..."
        raise LogError(f"{p}: cannot read the bag ({type(exc).__name__}: {why})") from None
    if not rows_t:
        raise LogError(f"{p}: topic {topic!r} has no messages")

    def column(rows: list[Any], what: str) -> FloatArray | None:
        if all(r is None for r in rows):
            return None
        if any(r is None for r in rows):
            k = next(i for i, r in enumerate(rows) if r is None)
            raise LogError(f"{p}: message {k} of {topic} has no {what} for every joint")
        return np.vstack(rows)

    q, qd, tau = column(rows_q, "position"), column(rows_qd, "velocity"), column(rows_tau,
                                                                                 "effort")
    fields = {k: v.shape[1] for k, v in (("q", q), ("qd", qd), ("tau", tau)) if v is not None}
    _check_fields(p, fields)
    # header stamps (the bag's record times if every stamp is zero), in integer
    # nanoseconds relative to the first message, then seconds: no float64 rounding of
    # an absolute epoch time (≈ 1.7e9 s) into the steps
    ns = np.asarray(rows_t if any(rows_t) else rows_rec, dtype=np.int64)
    t = (ns - ns[0]).astype(np.float64) * 1e-9
    used = [a for a in (t[:, None], q, qd, tau) if a is not None]
    _check_nan(p, np.hstack(used), ["t", *[k for k, w in fields.items() for _ in range(w)]],
               row_offset=0, unit="messages (from 0)")
    rec = {"time": f"{topic} header.stamp", **{k: f"{topic} {m}" for k, m in
                                               (("q", "position"), ("qd", "velocity"),
                                                ("tau", "effort")) if k in fields}}
    return Log(t=t, q=q, qd=qd, qdd=None, tau=tau, trajectory=None, recognised=rec,
               source=f"{kind} bag {os.path.basename(p)}", joint_names=order)
