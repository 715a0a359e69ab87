"""RLWPR on a real arm without an acceleration sensor: the KUKA LWR log (prints markdown).

    python benchmarks/rlwpr_real_arm.py [CSV] [--presentations N]

CSV: the KUKA LWR log (``kuka_lwr_log.csv``: columns traj, t, q1..q7, qd1..qd7,
tau1..tau7, about 100 Hz; default ``$RLWPR_KUKA_CSV`` or the development copy
``../shared/realdata/kuka_lwr/kuka_lwr_log.csv``; the data have no licence and
are not part of the package). Skips with one line when the file is absent.

Trajectories 0-6 train, 7-9 are held out (70/30 by whole trajectories); the
target is the measured torque (gravity included), nMSE per joint averaged over
the 7 joints, free-running on every held-out trajectory from rest. Every
network gets E1's settings (``configs/paper.json`` section ``e1``: init_D 0.5,
w_gen 0.2; RLWPR in sample order with a burn-in of 10, guarded) and the same
number of presentations, through :func:`rlwpr.experiments.e1.train_with_curve`.

Rows: linear least squares (the baselines that could embarrass a learner),
LWPR on (q, q̇), LWPR given a q̈ estimate — causal (first-order low-pass of q̇
at 20 Hz, then a backward difference) and off-line (Savitzky-Golay derivative,
window 11, cubic: it uses the future) — RLWPR (q, q̇) with output recurrence
only, and RLWPR (q, q̇) with input history on q̇ (``input_history``: the
differences q̇_i(n) − q̇_i(n−1) in its local models).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

from rlwpr import LWPR, RLWPR
from rlwpr.experiments import e1

DEFAULT = Path(__file__).resolve().parents[1] / ".." / ".." / "shared" / "realdata" / \
    "kuka_lwr" / "kuka_lwr_log.csv"


def read_log(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """The log's columns by name (a small local reader: header row, then numbers)."""
    with open(path) as f:
        names = f.readline().strip().split(",")
    A = np.loadtxt(path, delimiter=",", skiprows=1)
    if A.ndim != 2 or A.shape[1] != len(names):
        raise ValueError(f"{path}: expected {len(names)} columns")
    return {n: A[:, i] for i, n in enumerate(names)}


def _cols(d: dict[str, np.ndarray], prefix: str) -> np.ndarray:
    return np.column_stack([d[f"{prefix}{j}"] for j in range(1, 8)])


def qdd_causal(qd: np.ndarray, dt: float, fc: float = 20.0) -> np.ndarray:
    """First-order low-pass of q̇ at fc Hz (exact discretisation), then a backward
    difference / dt; the first sample's estimate is 0 (at rest before)."""
    a = 1.0 - np.exp(-2.0 * np.pi * fc * dt)
    z = np.empty_like(qd)
    z[0] = qd[0]
    for n in range(1, len(qd)):
        z[n] = z[n - 1] + a * (qd[n] - z[n - 1])
    out = np.zeros_like(qd)
    out[1:] = np.diff(z, axis=0) / dt
    return out


def qdd_offline(qd: np.ndarray, dt: float) -> np.ndarray:
    from scipy.signal import savgol_filter
    return savgol_filter(qd, 11, 3, deriv=1, delta=dt, axis=0)


def trajectories(path) -> list[dict[str, np.ndarray]]:
    d = read_log(path)
    out = []
    for k in np.unique(d["traj"]):
        m = d["traj"] == k
        t = d["t"][m]
        dt = float(np.median(np.diff(t)))
        q, qd, tau = _cols(d, "q")[m], _cols(d, "qd")[m], _cols(d, "tau")[m]
        out.append({"q": q, "qd": qd, "tau": tau, "qdd_causal": qdd_causal(qd, dt),
                    "qdd_offline": qdd_offline(qd, dt), "traj": np.full(len(t), int(k))})
    return out


def nmse(P: np.ndarray, Y: np.ndarray) -> float:
    return float(np.mean(np.mean((P - Y) ** 2, 0) / np.var(Y, 0)))


def stack(trs, fields):
    X = np.concatenate([np.hstack([tr[f] for f in fields]) for tr in trs])
    Y = np.concatenate([tr["tau"] for tr in trs])
    g = np.concatenate([tr["traj"] for tr in trs])
    return X, Y, g


def linear(train, test, fields, lag=False) -> float:
    def feats(trs):
        F = []
        for tr in trs:
            X = np.hstack([tr[f] for f in fields])
            if lag:
                prev = np.vstack([tr["qd"][:1], tr["qd"][:-1]])
                X = np.hstack([X, prev])
            F.append(np.hstack([X, np.ones((len(X), 1))]))
        return np.concatenate(F)
    A, Y = feats(train), np.concatenate([t["tau"] for t in train])
    b = np.linalg.lstsq(A, Y, rcond=None)[0]
    return nmse(feats(test) @ b, np.concatenate([t["tau"] for t in test]))


def main(argv: list[str]) -> int:
    args = [a for a in argv if not a.startswith("--")]
    P = 60_000
    if "--presentations" in argv:
        P = int(argv[argv.index("--presentations") + 1])
        args = [a for a in args if a != str(P)]
    path = Path(args[0]) if args else Path(os.environ.get("RLWPR_KUKA_CSV", DEFAULT))
    if not path.exists():
        print(f"skipped: the KUKA LWR log is not at {path}")
        return 0
    trs = trajectories(path)
    train, test = trs[:7], trs[7:]
    cfg = {"e1": {"rlwpr": {"presentation": "samples", "burn_in": 10, "chunk": 0}}}
    params = dict(init_D=0.5, w_gen=0.2)
    rows = [("linear bᵀ[q, q̇, 1]", "static", linear(train, test, ["q", "qd"]), "—", 0.0),
            ("linear bᵀ[q, q̇, q̇(n−1), 1]", "static", linear(train, test, ["q", "qd"], True),
             "—", 0.0),
            ("linear bᵀ[q, q̇, q̈ causal, 1]", "static",
             linear(train, test, ["q", "qd", "qdd_causal"]), "—", 0.0)]
    nets = [("LWPR (q, q̇)", LWPR, ["q", "qd"], {}),
            ("LWPR (q, q̇, q̈ causal: 20 Hz low-pass, difference)", LWPR,
             ["q", "qd", "qdd_causal"], {}),
            ("LWPR (q, q̇, q̈ off-line: Savitzky-Golay)", LWPR, ["q", "qd", "qdd_offline"], {}),
            ("RLWPR (q, q̇), output recurrence", RLWPR, ["q", "qd"], {}),
            ("RLWPR (q, q̇), input history on q̇", RLWPR, ["q", "qd"],
             {"input_history": list(range(7, 14))})]
    sel = os.environ.get("RLWPR_ARM_ROWS")
    for i, (name, cls, fields, extra) in enumerate(nets):
        if sel and str(i) not in sel.split(","):
            continue
        X, Y, g = stack(train, fields)
        Xe, Ye, ge = stack(test, fields)
        ev = stack(train[:2], fields)
        model = cls(X.shape[1], 7, **params, **extra)
        t = time.perf_counter()
        evals = {"train": ev, "test": (Xe, Ye, ge)}
        order = e1._order_of(cfg["e1"]) if cls is RLWPR else {}
        curve, _ = e1.train_with_curve(model, X, Y, g, P, P, evals, seed=0, **order)
        ev_name = "free-running" if cls is RLWPR else "static"
        rows.append((name, ev_name, curve.test_nmse[-1], str(list(model.num_rfs)),
                     time.perf_counter() - t))
        if cls is RLWPR:
            rows.append(("  its recurrence kept per joint", "", float("nan"),
                         str(getattr(model, "recurrence_kept_", "?")), 0.0))
        print(f"| {rows[-1 - (cls is RLWPR)][0]} | {curve.test_nmse[-1]:.4f} |", file=sys.stderr,
              flush=True)
    print(f"\n### KUKA LWR, held-out trajectories 7-9, test nMSE ({P} presentations)\n")
    print("| predictor | evaluation | test nMSE | RFs per output | s |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]:.4f} | {r[3]} | {r[4]:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
