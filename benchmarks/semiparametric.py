"""Acceptance experiments of the semiparametric learner (docs/semiparametric.md).

``python benchmarks/semiparametric.py kuka [--folds 0,1,2,3,4] [--epochs 5] [--residual lwpr]``
    KUKA LWR (the real arm of ../shared/realdata/kuka_lwr, $RLWPR_KUKA_LWR, or ``--data DIR``),
    leave-two-trajectories-out (5 folds: trajectories 2k, 2k+1 held out), nMSE per joint,
    mean over joints and folds; beside it the URDF's RNE and the physics part alone.
``python benchmarks/semiparametric.py e1 [--n-samples 20000]``
    Simulated PUMA 560 (E1 data set with viscous + Coulomb friction in the plant), the
    nominal model's link masses and inertias scaled by known wrong factors (0.8-1.25),
    friction unknown: test nMSE, and the base parameters against the truth.
``python benchmarks/semiparametric.py synthetic [--params JSON]``
    The synthetic 7-DoF log of :mod:`rlwpr.data.synthetic` (5 trajectories of 30 s at
    100 Hz, noise on q, q̇, τ; imported with the KUKA's q̈ estimator), the learner starting
    from the arm with link masses and inertias scaled by known wrong factors (0.8-1.25) and
    no friction (the plant's Coulomb law is a tanh, not the basis' ramp):
    leave-one-trajectory-out, 5 folds, the physics part and the whole model.
``python benchmarks/semiparametric.py order``
    the three update orders, on E1 and KUKA (fold 0).
``python benchmarks/semiparametric.py cost``
    time per update / predict on the 7-joint arm, LWPR residual; the regressor alone.

Data absent: one line saying so, exit 0. Single-threaded (set NUMBA_NUM_THREADS=1).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

import numpy as np

KUKA_DIR = os.environ.get("RLWPR_KUKA_LWR") or os.path.normpath(
    os.path.join(os.path.abspath(__file__), "../../../shared/realdata/kuka_lwr"))


def nmse_per_joint(P: np.ndarray, Y: np.ndarray) -> np.ndarray:
    return np.mean((P - Y) ** 2, axis=0) / Y.var(axis=0)


#: q̈ of the KUKA log: a zero-phase Savitzky-Golay derivative of q̇ (15 samples, cubic), the
#: estimator of the issue's figures (rlwpr import's default is the causal Butterworth one).
KUKA_ESTIMATOR = "savgol:window_s=0.15,polyorder=3"


def read_kuka(folder: str, estimator: str = KUKA_ESTIMATOR) -> dict[int, dict[str, np.ndarray]]:
    """The KUKA CSV imported by :func:`rlwpr.data.import_log` (stale rows dropped, q̈
    estimated), by trajectory: q, qd, qdd, tau."""
    from rlwpr.data import import_log

    ds = import_log(os.path.join(folder, "kuka_lwr_log.csv"), estimator=estimator)
    out: dict[int, dict[str, np.ndarray]] = {}
    for k in np.unique(ds.movement):
        sel = ds.movement == k
        out[int(k)] = {f: np.asarray(ds[f])[sel] for f in ("q", "qd", "qdd", "tau")}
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
        if args.plot and f == folds[0]:
            plot_fold(args.plot, te[args.plot_traj], m, robot, f, 2 * f + args.plot_traj)
        print(f"fold {f}: RNE {rows['rne'][-1].mean():.3f}  physics "
              f"{rows['physics'][-1].mean():.4f}  model {rows['model'][-1].mean():.4f}  "
              f"({dt:.0f} s, {1e6 * dt / (len(X) * args.epochs):.0f} us/update)", flush=True)
    res = {k: {"nmse": float(np.mean(v)), "per_joint": np.mean(v, axis=0).round(4).tolist()}
           for k, v in rows.items()}
    print(json.dumps(res))
    return res


def plot_fold(path: str, d: dict[str, np.ndarray], m: Any, robot: Any, fold: int,
              traj: int) -> None:
    """Measured torque against the URDF's RNE, the physics part and the whole model on one
    held-out trajectory, one panel per joint; unless ``residual_outside`` is
    ``"extrapolate"``, also the same trained model queried with it (the residual's local
    models carried beyond their data)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rlwpr._files import save_figure

    X = np.hstack([d["q"], d["qd"], d["qdd"]])
    rne = robot.inverse_dynamics(d["q"], d["qd"], d["qdd"], viscous=False)
    phys, full = m.physics(X), m.predict(X)
    unclipped = None
    mode = m.params["residual_outside"]
    if mode != "extrapolate" and m.residual is not None:
        m._params["residual_outside"] = "extrapolate"  # the same trained model
        unclipped = m.predict(X)
        m._params["residual_outside"] = mode
    t = np.arange(len(X)) * 0.0097
    fig, axes = plt.subplots(7, 1, figsize=(9, 13), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(t, d["tau"][:, j], "k", lw=1.2, label="measured")
        ax.plot(t, rne[:, j], color="0.6", lw=0.8, label="URDF RNE")
        ax.plot(t, phys[:, j], "C0", lw=0.9, label="identified physics")
        if unclipped is not None:
            ax.plot(t, unclipped[:, j], color="C1", lw=0.7, ls="--",
                    label="physics + residual extrapolated")
        ax.plot(t, full[:, j], "C3", lw=0.9, label="physics + residual")
        ax.set_ylabel(f"τ{j + 1} [N m]")
    axes[0].legend(loc="lower center", bbox_to_anchor=(0.5, 1.02), fontsize=7, ncol=5)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"KUKA LWR, held-out trajectory {traj} (fold {fold})", y=0.995)
    fig.tight_layout()
    save_figure(fig, path, dpi=90)
    plt.close(fig)


def scaled_puma(seed: int) -> tuple[Any, np.ndarray]:
    """The PUMA 560 with link i's mass and inertia scaled by f_i ~ U(0.8, 1.25) (seeded),
    and no friction: the wrong nominal model the learner starts from."""
    from rlwpr.robots import puma560

    f = np.random.default_rng(seed).uniform(0.8, 1.25, size=6)
    zero = np.zeros(6)
    return puma560().with_scaled_inertias(f).with_friction(zero, zero, zero), f


def true_theta(model: Any) -> np.ndarray:
    """The simulated truth's θ in ``model``'s layout (offset: 0 — the plant has none)."""
    from rlwpr.robots import puma560

    r = puma560()
    th = [r.pin_model.inertias[i].toDynamicParameters() for i in range(1, 7)]
    cp, cn = r.coulomb_pos, r.coulomb_neg
    per = {"viscous": r.viscous, "coulomb": 0.5 * (cp - cn), "coulomb_even": 0.5 * (cp + cn),
           "offset": np.zeros(6), "armature": r.armature}
    joint = [per[k][j] for j in range(6) for k in model._kind_names]
    return np.concatenate([np.concatenate(th), joint])


def base_error(model: Any, X: np.ndarray) -> dict[str, float]:
    """Error of the identifiable combinations B·θ (B: the row space of the stacked regressor
    over X, SVD), relative to the prior's error in the same combinations."""
    A = np.vstack([model.regressor(x) for x in X])
    _, s, Vt = np.linalg.svd(A, full_matrices=False)
    r = int(np.sum(s > 1e-8 * s[0]))
    B = Vt[:r]
    true = B @ true_theta(model)
    left = np.abs(B @ model.theta - true) / np.maximum(np.abs(B @ model.theta0 - true), 1e-300)
    good = s[:r] > 1e-2 * s[0]
    return {"n_base": r, "n_well_excited": int(good.sum()),
            "max_left_well_excited": float(left[good].max()),
            "median_left_all": float(np.median(left))}


def e1_data(n_samples: int) -> Any:
    """The E1 set with Coulomb friction (seed 0); cached in the file $RLWPR_E1_CACHE if set."""
    from rlwpr.datasets import load_dataset, make_dataset, save_dataset

    cache = os.environ.get("RLWPR_E1_CACHE")
    if cache and os.path.isfile(cache):
        ds = load_dataset(cache)
        if ds.n_samples == n_samples:
            return ds
    t0 = time.perf_counter()
    ds = make_dataset(n_samples, seed=0, n_test=n_samples // 4, coulomb=True)
    if cache:
        save_dataset(cache, ds)
    print(f"E1 data set: {n_samples} samples (viscous + Coulomb friction in the plant), "
          f"{time.perf_counter() - t0:.0f} s", flush=True)
    return ds


E1_CONFIGS = {
    "defaults (viscous, coulomb ramp, coulomb_even, offset), no residual": {"residual": None},
    "defaults + LWPR residual": {"residual": "lwpr"},
    "defaults + LWPR residual, residual_outside='extrapolate'": {
        "residual": "lwpr", "residual_outside": "extrapolate"},
    "defaults + LWPR residual on q": {"residual": "lwpr", "residual_inputs": "q"},
    "defaults, consistent=True, no residual": {"residual": None, "consistent": True},
    "tanh sign, no residual": {"residual": None, "coulomb_shape": "tanh"},
    "(viscous, coulomb tanh, offset), no residual": {
        "residual": None, "friction": ("viscous", "coulomb", "offset"),
        "coulomb_shape": "tanh"},
}


def e1(args: argparse.Namespace, configs: dict[str, dict[str, Any]] | None = None
       ) -> dict[str, Any]:
    from rlwpr import LWPR
    from rlwpr.semiparametric import SemiparametricDynamics

    ds = e1_data(args.n_samples)
    tr, te = ds.train, ds.test
    X, Y = tr.inputs("q_d,qd_d,qdd_d"), tr.targets()
    Xt, Yt = te.inputs("q_d,qd_d,qdd_d"), te.targets()
    nom, f = scaled_puma(args.seed)
    print(f"nominal model: link mass/inertia factors {np.round(f, 3).tolist()}")
    out: dict[str, Any] = {"factors": f.tolist()}
    prior = SemiparametricDynamics(nom, residual=None, gravity=False)
    out["nominal RNE (the prior)"] = {"nmse": float(nmse_per_joint(prior.predict(Xt),
                                                                   Yt).mean())}
    lw = LWPR(18, 6, init_D=0.5, w_gen=0.2, norm_in=X.std(0).tolist())
    lw.fit(X, Y, epochs=1, shuffle=True, seed=0)
    out["LWPR from scratch (1 pass)"] = {"nmse": float(nmse_per_joint(lw.predict(Xt),
                                                                      Yt).mean())}
    for k, v in out.items():
        if k != "factors":
            print(f"{k}: test nMSE {v['nmse']:.3g}")
    for name, kw in (configs or E1_CONFIGS).items():
        m = SemiparametricDynamics(nom, gravity=False, **kw)
        t0 = time.perf_counter()
        m.fit(X, Y)
        dt = time.perf_counter() - t0
        row = {"nmse": float(nmse_per_joint(m.predict(Xt), Yt).mean()),
               "nmse_physics": float(nmse_per_joint(m.physics(Xt), Yt).mean()),
               "us_per_update": 1e6 * dt / len(X), **base_error(m, Xt[::10])}
        out[name] = row
        print(f"{name}: test nMSE {row['nmse']:.3g} (physics {row['nmse_physics']:.3g}); "
              f"base parameters: {row['n_well_excited']} of {row['n_base']} well excited, "
              f"prior error left <= {row['max_left_well_excited']:.2g}; "
              f"{row['us_per_update']:.0f} us/update", flush=True)
    return out


def synthetic_trajectories(seed: int = 0) -> dict[int, dict[str, np.ndarray]]:
    """The synthetic 7-DoF log (5 trajectories of 30 s at 100 Hz), written as a CSV and
    imported like the KUKA's (q̈ by :data:`KUKA_ESTIMATOR`), by trajectory."""
    import tempfile

    from rlwpr.data import import_log
    from rlwpr.data.synthetic import synthetic_log, write_csv

    log = synthetic_log(seconds=30.0, rate_hz=100.0, seed=seed, n_trajectories=5)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "synthetic.csv")
        write_csv(path, log)
        ds = import_log(path, estimator=KUKA_ESTIMATOR)
    return {int(k): {f: np.asarray(ds[f])[ds.movement == k] for f in ("q", "qd", "qdd", "tau")}
            for k in np.unique(ds.movement)}


def synthetic(args: argparse.Namespace) -> dict[str, Any]:
    """Leave-one-trajectory-out on the synthetic 7-DoF log, from a wrong nominal model."""
    from rlwpr.data.synthetic import seven_dof_arm
    from rlwpr.semiparametric import SemiparametricDynamics

    f = np.random.default_rng(args.seed).uniform(0.8, 1.25, size=7)
    zero = np.zeros(7)
    nom = seven_dof_arm().with_scaled_inertias(f).with_friction(zero, zero, zero)
    trajs = synthetic_trajectories()
    params = json.loads(args.params) if args.params else {}
    rows: dict[str, list[np.ndarray]] = {"prior": [], "physics": [], "model": []}
    for k in sorted(trajs):
        tr = [trajs[i] for i in sorted(trajs) if i != k]
        X = np.vstack([np.hstack([d["q"], d["qd"], d["qdd"]]) for d in tr])
        Y = np.vstack([d["tau"] for d in tr])
        Xt = np.hstack([trajs[k]["q"], trajs[k]["qd"], trajs[k]["qdd"]])
        Yt = trajs[k]["tau"]
        m = SemiparametricDynamics(nom, residual=args.residual, **params)
        rows["prior"].append(nmse_per_joint(m.physics(Xt), Yt))
        m.fit(X, Y, epochs=args.epochs, shuffle=True, seed=k)
        rows["physics"].append(nmse_per_joint(m.physics(Xt), Yt))
        rows["model"].append(nmse_per_joint(m.predict(Xt), Yt))
        print(f"held out {k}: prior {rows['prior'][-1].mean():.3g}  physics "
              f"{rows['physics'][-1].mean():.3g}  model {rows['model'][-1].mean():.3g}",
              flush=True)
    res = {k: {"nmse": float(np.mean(v)), "per_fold": np.mean(v, axis=1).tolist()}
           for k, v in rows.items()}
    print(json.dumps(res))
    return res


def order(args: argparse.Namespace) -> dict[str, Any]:
    """The three update orders with an LWPR residual, on E1 and on KUKA fold 0."""
    res: dict[str, Any] = {}
    cfg = {f"order={o}": {"residual": "lwpr", "order": o}
           for o in ("physics_first", "residual_first", "joint")}
    res["e1"] = e1(args, cfg)
    if os.path.isfile(os.path.join(args.data, "kuka_lwr_log.csv")):
        for o in ("physics_first", "residual_first", "joint"):
            a = argparse.Namespace(**{**vars(args), "folds": "0",
                                      "params": json.dumps({**json.loads(args.params or "{}"),
                                                            "order": o})})
            print(f"KUKA order={o}:")
            res[f"kuka order={o}"] = kuka(a)
    return res


def cost(args: argparse.Namespace) -> dict[str, Any]:
    """Per-call times on the 7-joint KUKA model with an LWPR residual trained on one fold
    (median of single calls from Python, after warm-up)."""
    import pinocchio as pin

    from rlwpr.semiparametric import SemiparametricDynamics

    urdf = os.path.join(args.data, "kuka_lwr.urdf")
    trajs = read_kuka(args.data)
    X = np.vstack([np.hstack([d["q"], d["qd"], d["qdd"]]) for k, d in trajs.items() if k > 1])
    Y = np.vstack([d["tau"] for k, d in trajs.items() if k > 1])
    params = json.loads(args.params) if args.params else {}
    m = SemiparametricDynamics(urdf, residual=args.residual, **params)
    m.fit(X, Y, epochs=1, shuffle=True)
    rf = None if m.residual is None else getattr(m.residual, "num_rfs", None)

    def timed(fn: Any, rows: np.ndarray, n: int = 2000) -> float:
        ts = np.empty(n)
        for i in range(n):
            t0 = time.perf_counter()
            fn(i % len(rows))
            ts[i] = time.perf_counter() - t0
        return float(np.median(ts) * 1e6)

    model, data = m._pin, m._pin.createData()
    q = X[:, :7].copy()
    qd, qdd = X[:, 7:14].copy(), X[:, 14:].copy()
    out = {
        "residual RFs per joint": rf,
        "regressor (pin.computeJointTorqueRegressor) us": timed(
            lambda i: pin.computeJointTorqueRegressor(model, data, q[i], qd[i], qdd[i]), X),
        "rnea us": timed(lambda i: pin.rnea(model, data, q[i], qd[i], qdd[i]), X),
        "predict us": timed(lambda i: m.predict(X[i]), X),
        "update us": timed(lambda i: m.update(X[i], Y[i]), X),
    }
    if m.residual is not None:
        Xr = np.ascontiguousarray(X[:, :m._rk])
        out["residual predict us"] = timed(lambda i: m.residual.predict(Xr[i]), X)
    print(json.dumps(out, indent=1))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=("kuka", "e1", "synthetic", "order", "cost"))
    ap.add_argument("--data", default=KUKA_DIR)
    ap.add_argument("--folds", default="0,1,2,3,4")
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--residual", default="lwpr")
    ap.add_argument("--params", default="", help="JSON of SemiparametricDynamics parameters")
    ap.add_argument("--n-samples", type=int, default=20_000, help="E1 data set size")
    ap.add_argument("--plot", default=None, help="kuka: figure of the first fold's held-out "
                    "trajectory (PNG)")
    ap.add_argument("--plot-traj", type=int, default=0, choices=(0, 1),
                    help="kuka --plot: which of the fold's two held-out trajectories")
    ap.add_argument("--seed", type=int, default=3, help="seed of the wrong-model factors")
    args = ap.parse_args(argv)
    if args.what in ("kuka", "cost") and not os.path.isfile(
            os.path.join(args.data, "kuka_lwr_log.csv")):
        print(f"skipped: no KUKA LWR data in {args.data}")
        return 0
    {"kuka": kuka, "e1": e1, "synthetic": synthetic, "order": order,
     "cost": cost}[args.what](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
