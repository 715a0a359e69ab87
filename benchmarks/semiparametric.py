"""Acceptance experiments of the semiparametric learner (docs/semiparametric.md).

``python benchmarks/semiparametric.py kuka [--folds 0,1,2,3,4] [--epochs 5] [--residual lwpr]``
    KUKA LWR (the real arm of /work/shared/realdata/kuka_lwr, or ``--data DIR``),
    leave-two-trajectories-out (5 folds: trajectories 2k, 2k+1 held out), nMSE per joint,
    mean over joints and folds; beside it the URDF's RNE and the physics part alone.
``python benchmarks/semiparametric.py e1 [--n-samples 20000]``
    Simulated PUMA 560 (E1 data set with viscous + Coulomb friction in the plant), the
    nominal model's link masses and inertias scaled by known wrong factors (0.8-1.25),
    friction unknown: test nMSE, and the base parameters against the truth.
``python benchmarks/semiparametric.py order``
    the three update orders, on E1 and KUKA (fold 0).
``python benchmarks/semiparametric.py cost``
    time per update / predict on the 7-joint arm, LWPR residual; the regressor alone.

Data absent: one line saying so, exit 0. Single-threaded (set NUMBA_NUM_THREADS=1).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from typing import Any

import numpy as np

KUKA_DIR = os.environ.get("RLWPR_KUKA_DIR", "/work/shared/realdata/kuka_lwr")


def nmse_per_joint(P: np.ndarray, Y: np.ndarray) -> np.ndarray:
    return np.mean((P - Y) ** 2, axis=0) / Y.var(axis=0)


def read_kuka(folder: str) -> dict[int, dict[str, np.ndarray]]:
    """The KUKA CSV by trajectory: q, qd, tau and qdd (Savitzky-Golay derivative of qd)."""
    from scipy.signal import savgol_filter

    with open(os.path.join(folder, "kuka_lwr_log.csv"), newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], np.array(rows[1:], dtype=np.float64)
    col = {h: i for i, h in enumerate(head)}
    out: dict[int, dict[str, np.ndarray]] = {}
    for k in np.unique(body[:, col["traj"]]).astype(int):
        b = body[body[:, col["traj"]] == k]
        t = b[:, col["t"]]
        dt = float(np.median(np.diff(t)))
        cols = {p: b[:, [col[f"{p}{j}"] for j in range(1, 8)]] for p in ("q", "qd", "tau")}
        cols["qdd"] = savgol_filter(cols["qd"], 15, 3, deriv=1, delta=dt, axis=0)
        out[int(k)] = cols
    return out


def kuka(args: argparse.Namespace) -> dict[str, Any]:
    from rlwpr.robots import from_urdf
    from rlwpr.semiparametric import SemiparametricDynamics

    urdf = os.path.join(args.data, "kuka_lwr.urdf")
    trajs = read_kuka(args.data)
    robot = from_urdf(urdf)
    folds = [int(f) for f in args.folds.split(",")]
    params = json.loads(args.params) if args.params else {}
    rows: dict[str, list[np.ndarray]] = {"rne": [], "physics": [], "model": []}
    for f in folds:
        test = {2 * f, 2 * f + 1}
        tr = [trajs[k] for k in sorted(trajs) if k not in test]
        te = [trajs[k] for k in sorted(test)]
        X = np.vstack([np.hstack([d["q"], d["qd"], d["qdd"]]) for d in tr])
        Y = np.vstack([d["tau"] for d in tr])
        Xt = np.vstack([np.hstack([d["q"], d["qd"], d["qdd"]]) for d in te])
        Yt = np.vstack([d["tau"] for d in te])
        m = SemiparametricDynamics(urdf, residual=args.residual, **params)
        t0 = time.perf_counter()
        m.fit(X, Y, epochs=args.epochs, shuffle=True, seed=f)
        dt = time.perf_counter() - t0
        rne = robot.inverse_dynamics(Xt[:, :7], Xt[:, 7:14], Xt[:, 14:], viscous=False)
        rows["rne"].append(nmse_per_joint(rne, Yt))
        rows["physics"].append(nmse_per_joint(m.physics(Xt), Yt))
        rows["model"].append(nmse_per_joint(m.predict(Xt), Yt))
        print(f"fold {f}: RNE {rows['rne'][-1].mean():.3f}  physics "
              f"{rows['physics'][-1].mean():.4f}  model {rows['model'][-1].mean():.4f}  "
              f"({dt:.0f} s, {1e6 * dt / (len(X) * args.epochs):.0f} us/update)", flush=True)
    res = {k: {"nmse": float(np.mean(v)), "per_joint": np.mean(v, axis=0).round(4).tolist()}
           for k, v in rows.items()}
    print(json.dumps(res))
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=("kuka", "e1", "order", "cost"))
    ap.add_argument("--data", default=KUKA_DIR)
    ap.add_argument("--folds", default="0,1,2,3,4")
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--residual", default="lwpr")
    ap.add_argument("--params", default="", help="JSON of SemiparametricDynamics parameters")
    args = ap.parse_args(argv)
    if args.what == "kuka":
        if not os.path.isfile(os.path.join(args.data, "kuka_lwr_log.csv")):
            print(f"skipped: no KUKA LWR data in {args.data}")
            return 0
        kuka(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
