"""RLWPR on a real arm without an acceleration sensor: the KUKA LWR log (prints markdown).

    python benchmarks/rlwpr_real_arm.py [CSV] [--presentations N]

CSV: the KUKA LWR log (``kuka_lwr_log.csv``: columns traj, t, q1..q7, qd1..qd7,
tau1..tau7, about 100 Hz; default ``$RLWPR_KUKA_CSV``, else ``kuka_lwr_log.csv`` in
``$RLWPR_KUKA_LWR``, else the development copy in ``shared/realdata/kuka_lwr`` above
the repository; the data have no licence and are not part of the package). Skips
with one line when the file is absent.

The protocol is that of the command line, ``rlwpr import LOG --test 0.3`` then
``rlwpr train --model M --inputs ...`` with its defaults: the importer's data set
(stale rows dropped; trajectories 0-6 train, 7-9 held out), the configuration's E1
parameters (``configs/paper.json`` section ``e1``: init_D 0.5, w_gen 0.2; RLWPR
with ``template_projections`` and ``input_history`` on q̇ as configured, in sample
order with a burn-in of 10, guarded on the training split), 10 shuffled epochs of
the training split (``--presentations N`` to change), through
:func:`rlwpr.experiments.e1.train_with_curve`; the target is the measured torque
(gravity included), nMSE per joint averaged over the 7 joints, RLWPR free-running
on every held-out trajectory from rest. ``RLWPR_ARM_ROWS=0,3`` runs only those
learner rows (0-4).

Rows: linear least squares (the baselines that could embarrass a learner; on the
log as read, causal q̈ by a 20 Hz first-order low-pass of q̇ and a difference),
LWPR on (q, q̇), LWPR given the importer's q̈ estimate — causal (``butter-causal``,
its default) and off-line (``savgol``: it uses the future) — RLWPR (q, q̇) with
output recurrence only, and RLWPR (q, q̇) as ``rlwpr train`` makes it (input
history on q̇: the differences q̇_i(n) − q̇_i(n−1) in its local models). RLWPR
predicts with its default ``outside="clip"`` (inputs clipped into the box of its
training inputs; ``docs/algorithm/rlwpr.md`` §1c), LWPR at the inputs as given;
``benchmarks/rlwpr_protocols.py`` shows both treatments for both networks.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

from rlwpr import LWPR, RLWPR
from rlwpr.experiments import e1

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from qdd_estimators import kuka_log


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


def trajectories(path) -> list[dict[str, np.ndarray]]:
    d = read_log(path)
    out = []
    for k in np.unique(d["traj"]):
        m = d["traj"] == k
        t = d["t"][m]
        dt = float(np.median(np.diff(t)))
        q, qd, tau = _cols(d, "q")[m], _cols(d, "qd")[m], _cols(d, "tau")[m]
        out.append({"q": q, "qd": qd, "tau": tau, "qdd_causal": qdd_causal(qd, dt),
                    "traj": np.full(len(t), int(k))})
    return out


def nmse(P: np.ndarray, Y: np.ndarray) -> float:
    return float(np.mean(np.mean((P - Y) ** 2, 0) / np.var(Y, 0)))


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


def _cli_rows(path: str, P: int | None, sel: list[str] | None) -> list[tuple]:
    """The rows of ``rlwpr train`` on ``rlwpr import LOG --test 0.3``: the same import,
    the configuration's E1 parameters, 10 shuffled epochs of the training split, the
    guard on the whole training split, test nMSE on the held-out trajectories."""
    from rlwpr.commands.train import EPOCHS_IMPORTED
    from rlwpr.data import import_log
    from rlwpr.experiments.reproduce import load_config

    cfg = load_config()["e1"]
    causal = import_log(path, test=0.3)  # the importer's default q̈: butter-causal
    offline = import_log(path, test=0.3, estimator="savgol")  # uses the future
    rl = cfg["rlwpr"]
    lw_params = dict(cfg["lwpr"]["params"])
    rl_params = e1.rlwpr_params(causal.train, rl, "q,qd")  # what `rlwpr train` gives RLWPR
    nets = [("LWPR (q, q̇)", LWPR, causal, "q,qd", lw_params),
            ("LWPR (q, q̇, q̈ causal: the import's butter-causal)", LWPR, causal, "q,qd,qdd",
             lw_params),
            ("LWPR (q, q̇, q̈ off-line: the import's savgol)", LWPR, offline, "q,qd,qdd",
             lw_params),
            ("RLWPR (q, q̇), output recurrence only", RLWPR, causal, "q,qd",
             {**rl_params, "input_history": []}),
            ("RLWPR (q, q̇), `rlwpr train` defaults (input history on q̇)", RLWPR, causal,
             "q,qd", rl_params)]
    rows = []
    for i, (name, cls, ds, inputs, params) in enumerate(nets):
        if sel and str(i) not in sel:
            continue
        tr, te = ds.train, ds.test
        X, Y = tr.inputs(inputs), tr.targets()
        evals = {"train": (X, Y, tr.movement),
                 "test": (te.inputs(inputs), te.targets(), te.movement)}
        model = cls(X.shape[1], Y.shape[1], **params)
        n = int(P or EPOCHS_IMPORTED * len(X))
        t = time.perf_counter()
        order = e1._order_of(cfg) if cls is RLWPR else {}
        curve, _ = e1.train_with_curve(model, X, Y, tr.movement, n, n, evals, seed=0, **order)
        _, per = e1.nmse(*_predict(model, evals["test"]))
        kept = getattr(model, "recurrence_kept_", None)
        rows.append((name, "free-running" if cls is RLWPR else "static", curve.test_nmse[-1],
                     f"{min(model.num_rfs)}-{max(model.num_rfs)}",
                     time.perf_counter() - t, " ".join(f"{v:.2f}" for v in per),
                     "—" if kept is None else str(sum(kept))))
        print(f"| {name} | {curve.test_nmse[-1]:.4f} |", file=sys.stderr, flush=True)
    return rows


def _predict(model, ev):
    X, Y, g = ev
    if isinstance(model, RLWPR):
        from rlwpr.recurrent import split_sequences
        P = np.concatenate([model.predict_sequence(Xs) for Xs, _ in split_sequences(X, Y, g)])
        model.reset()
        return P, Y
    return model.predict(X), Y


def main(argv: list[str]) -> int:
    args = [a for a in argv if not a.startswith("--")]
    P = None
    if "--presentations" in argv:
        P = int(argv[argv.index("--presentations") + 1])
        args = [a for a in args if a != str(P)]
    path = Path(args[0]) if args else Path(os.environ.get("RLWPR_KUKA_CSV") or kuka_log())
    if not path.exists():
        print(f"skipped: the KUKA LWR log is not at {path} (set RLWPR_KUKA_LWR)")
        return 0
    sel = os.environ.get("RLWPR_ARM_ROWS")
    trs = trajectories(path)
    train, test = trs[:7], trs[7:]
    rows = [("linear bᵀ[q, q̇, 1]", "static", linear(train, test, ["q", "qd"]), "—", 0.0,
             "", "—"),
            ("linear bᵀ[q, q̇, q̇(n−1), 1]", "static", linear(train, test, ["q", "qd"], True),
             "—", 0.0, "", "—"),
            ("linear bᵀ[q, q̇, q̈ causal, 1]", "static",
             linear(train, test, ["q", "qd", "qdd_causal"]), "—", 0.0, "", "—")]
    rows += _cli_rows(str(path), P, sel.split(",") if sel else None)
    n = "10 epochs of the training split" if P is None else f"{P} presentations"
    print(f"\n### KUKA LWR, held-out trajectories 7-9, test nMSE ({n})\n")
    print("| predictor | evaluation | test nMSE | per joint | RFs per output | "
          "outputs with recurrence kept | s |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]:.4f} | {r[5]} | {r[3]} | {r[6]} | {r[4]:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
