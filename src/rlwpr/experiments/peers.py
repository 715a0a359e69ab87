"""The learners a user would pick instead of LWPR, measured on E1's task.

Task (as E1's LWPR): inputs the desired (q, q̇, q̈) (18-D), target the
gravity-free feed-forward torque ``tau_ff`` (6 joints), the data set's split
by whole movements (``is_test``), nMSE = per-joint MSE / variance of the
target, averaged over joints. A second test set comes from another toolbox:
:func:`other_toolbox_set` draws other seeded minimum-jerk reaching movements
(same distribution of targets and durations, seed ``other_toolbox.seed``) and
computes their torques with the Robotics Toolbox's PUMA 560 (``rne``, no
gravity, no Coulomb friction: eq. 3 as the data set's target).

Every learner sees the inputs divided by the training std (the peers; LWPR
normalises itself the same way) and is timed in the same process as LWPR:
training seconds and µs per single-sample prediction (median of repeated
calls, batch time per row for the batch learners), also as ratios to LWPR.

Rows (``cfg["rows"]``, see ``configs/paper.json``):

=====================  ==============================================================
``lwpr``               rlwpr LWPR with E1's settings (E1's trained model when given)
``lwpr_linear``        the same with the on-line global linear part (``linear=True``)
``ridge``              ordinary least squares, Ridge α = 1 (scikit-learn)
``ssgpr_iso``          rlwpr SSGPR, one length-scale (fitted), ``ssgpr.n_features_iso`` features
``ssgpr_ard``          rlwpr SSGPR, ARD fitted on ``ssgpr.n_subsample`` rows (noise
                       floor ``ssgpr.min_noise``), shared
                       features (one Cholesky factor for all joints); with
                       ``ssgpr.linear`` the features include [x; 1]
                       (``ssgpr.orthogonal``: orthogonal random features), with
                       ``ssgpr.holdout`` the ℓ factor and noise ratio are chosen
                       on held-out blocks (``SSGPR.fit_hyperparameters``)
``ssgpr_ard_out``      the same with per-joint length-scales and features
``exact_gp``           exact GP per joint, ARD RBF + noise, on ``exact_gp.rows`` rows
                       (scikit-learn's GaussianProcessRegressor; hyper-parameters by
                       :mod:`rlwpr.gp_hyper` on ``exact_gp.fit_rows`` rows): the ceiling
``mlp``                scikit-learn MLP 2×128
``hgb``                HistGradientBoosting, one per joint
``river_linear``       river linear regression, shuffled stream
``river_hat``          river Hoeffding adaptive tree, one per joint
``knn``                k-nearest neighbours, k = 80
``semiparametric``     rlwpr SemiparametricDynamics: the PUMA 560's kinematics with each
                       link's mass and inertia scaled by a seeded wrong factor
                       (``semiparametric.inertia_factors`` range, friction unknown: 0),
                       parameters by RLS toward it, ``semiparametric.residual`` on the
                       rest, one shuffled pass of ``update`` (needs Pinocchio)
=====================  ==============================================================

The semiparametric row is given what a user with a URDF has (the kinematics, an
approximate inertial model); the other rows are given nothing but data.

scikit-learn and river are peers only (test extras): rows whose package is
missing are reported as skipped.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .e1 import nmse

__all__ = ["ROWS", "markdown", "other_toolbox_set", "run_peers"]

FloatArray = NDArray[np.float64]

ROWS: dict[str, str] = {
    "lwpr": "rlwpr LWPR, E1 settings",
    "lwpr_linear": "rlwpr LWPR + on-line linear part (linear=True)",
    "ridge": "least squares on the 18 inputs (Ridge α=1)",
    "ssgpr_iso": "rlwpr SSGPR, isotropic",
    "ssgpr_ard": "rlwpr SSGPR, ARD, shared features",
    "ssgpr_ard_out": "rlwpr SSGPR, ARD per joint",
    "exact_gp": "exact GP, ARD RBF + noise, per joint",
    "mlp": "scikit-learn MLP 2×128",
    "hgb": "HistGradientBoosting ×6",
    "river_linear": "river linear regression (shuffled)",
    "river_hat": "river Hoeffding adaptive tree ×6",
    "knn": "KNN (k=80)",
    "semiparametric": "rlwpr semiparametric: wrong-inertia PUMA model + LWPR residual",
}
ONLINE = {"lwpr": "yes", "lwpr_linear": "yes", "ssgpr_iso": "yes", "ssgpr_ard": "yes",
          "ssgpr_ard_out": "yes", "river_linear": "yes", "river_hat": "yes", "ridge": "—",
          "knn": "—", "exact_gp": "no", "mlp": "no", "hgb": "no", "semiparametric": "yes"}


def other_toolbox_set(n_samples: int = 5000, seed: int = 1000) -> tuple[FloatArray, FloatArray]:
    """(X (N, 18) desired (q, q̇, q̈), Y (N, 6) tau_ff [N m]) of new reaching movements,
    torques by the Robotics Toolbox's PUMA 560 (needs ``roboticstoolbox-python``).

    Movements as :func:`rlwpr.datasets.make_dataset`'s (start at ``qn``, targets
    uniform in the limits shrunk by 10 %, durations uniform in [1, 3] s on the
    10 ms grid), sampled at 100 Hz.
    """
    import roboticstoolbox.models.DH as dh

    from ..robots import puma560
    from ..sim.trajectory import Trajectory, reaching_movements

    nominal = puma560()
    rng = np.random.default_rng(seed)
    durations, total = [], 0
    while total < n_samples:
        k = int(rng.integers(100, 301))
        durations.append(k / 100.0)
        total += k
    traj = Trajectory(list(reaching_movements(rng, nominal.qn, nominal.qlim,
                                              durations=durations)))
    t = np.arange(n_samples) / 100.0
    q, qd, qdd = traj(t)
    rtb = dh.Puma560().nofriction(coulomb=True, viscous=False)
    tau = np.asarray(rtb.rne(q, qd, qdd, gravity=[0.0, 0.0, 0.0]), dtype=np.float64)
    return np.hstack([q, qd, qdd]), tau


def _median_us(f: Callable[[FloatArray], Any], X: FloatArray, n: int = 300) -> float:
    for i in range(min(20, len(X))):
        f(X[i])
    ts = []
    for i in range(min(n, len(X))):
        t0 = time.perf_counter()
        f(X[i])
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) * 1e6)


def _batch_us(f: Callable[[FloatArray], Any], X: FloatArray) -> float:
    t0 = time.perf_counter()
    f(X)
    return (time.perf_counter() - t0) / len(X) * 1e6


class _Row:
    """What one learner produced: predictions on both test sets and its timings."""

    def __init__(self, pred: Callable[[FloatArray], FloatArray], train_s: float,
                 us_predict: float, batch: bool = False, us_update: float | None = None,
                 note: str = "") -> None:
        self.pred, self.train_s, self.us_predict = pred, train_s, us_predict
        self.batch, self.us_update, self.note = batch, us_update, note


def _lwpr(d: Mapping[str, Any], cfg: Mapping[str, Any], model: Any, seconds: float | None,
          linear: bool, seed: int) -> _Row:
    from ..lwpr import LWPR
    from .e1 import train_with_curve

    if model is None:
        params = dict(cfg["lwpr_params"])
        if linear:
            params["linear"] = True
        model = LWPR(18, 6, **params)
        P = int(cfg["lwpr_presentations"])
        ev = {"train": (d["Xtr"][:200], d["Ytr"][:200], np.zeros(200)),
              "test": (d["Xte"][:200], d["Yte"][:200], np.zeros(200))}
        _, seconds = train_with_curve(model, d["Xtr"], d["Ytr"], np.zeros(len(d["Xtr"])), P, P,
                                      ev, seed=seed)
    out = np.zeros(6)
    us = _median_us(lambda x: model.predict(x, out=out), d["Xte"])
    import copy

    m2 = copy.deepcopy(model)  # time updates with true (x, y) pairs on a copy
    upd = _median_us(lambda i: m2.update(d["Xtr"][int(i[0])], d["Ytr"][int(i[0])], out=out),
                     np.arange(300.0)[:, None], n=200)
    return _Row(lambda X: model.predict(X), float(seconds or 0.0), us, us_update=upd,
                note=f"{sum(model.num_rfs)} RFs")


def fit_ssgpr(X: np.ndarray, Y: np.ndarray, gp: Mapping[str, Any], seed: int = 0,
              params: Mapping[str, Any] | None = None, ell_from_std: bool = True
              ) -> tuple[Any, float]:
    """SSGPR configured as this table's ARD row, on raw inputs: ``gp`` is the config's
    ``peers.ssgpr`` (n_features, linear, orthogonal, n_subsample, min_noise, holdout,
    n_select). The ARD length-scales start at the inputs' std (the same start as
    dividing the inputs by their std), are fitted by marginal likelihood with the
    hold-out selection, then the posterior takes one shuffled pass of the rows.
    Returns the model and the seconds of that pass."""
    from ..ssgpr import SSGPR

    p = {"n_features": int(gp["n_features"]), "linear": bool(gp["linear"]),
         "orthogonal": bool(gp["orthogonal"]), "seed": int(seed), **(params or {})}
    if ell_from_std:
        std = X.std(0)
        p["length_scales"] = np.where(std > 0, std, 1.0)
    m = SSGPR(X.shape[1], Y.shape[1], **p)
    m.fit_hyperparameters(X, Y, n_subsample=int(gp["n_subsample"]), seed=seed,
                          min_noise=float(gp["min_noise"]), holdout=float(gp["holdout"]),
                          n_select=int(gp["n_select"]))
    idx = np.random.default_rng(seed).permutation(len(X))
    t = time.perf_counter()
    m.partial_fit(X[idx], Y[idx])
    return m, time.perf_counter() - t


def _ssgpr(d: Mapping[str, Any], kind: str, cfg: Mapping[str, Any], seed: int) -> _Row:
    from ..ssgpr import SSGPR

    Xs, Ytr = d["Xs"], d["Ytr"]
    c = cfg["ssgpr"]
    note = ""
    t0 = time.perf_counter()
    if kind == "ssgpr_iso":
        nf = int(c["n_features_iso"])
        m = SSGPR(18, 6, n_features=nf, seed=seed)
        m.fit_hyperparameters(Xs, Ytr, n_subsample=int(c["n_subsample"]), seed=seed,
                              isotropic=True, min_noise=float(c["min_noise"]))
        note = (f"{nf} features, ℓ = {m.length_scales[0, 0]:.3g} fit "
                f"{m.hyperparameter_fit['seconds']:.1f} s")
    elif kind == "ssgpr_ard" and c["linear"] and c["orthogonal"]:
        # the preset a user calls (SSGPR.from_data): raw inputs, the same model as on
        # inputs divided by their std (linear_scale), learned in the same seeded order
        m = SSGPR.from_data(d["Xtr"], Ytr, n_features=int(c["n_features"]), seed=seed,
                            holdout=float(c["holdout"]), n_subsample=int(c["n_subsample"]),
                            min_noise=float(c["min_noise"]), n_select=int(c["n_select"]))
        note = "SSGPR.from_data: " + _ssgpr_note(m, int(c["n_features"]), True, True)
        return _ssgpr_row(m, d["Xtr"], Ytr, d["Xte"], 1.0, time.perf_counter() - t0, note)
    else:
        nf = int(c["n_features_per_output" if kind == "ssgpr_ard_out" else "n_features"])
        ell = np.ones((6, 18)) if kind == "ssgpr_ard_out" else 1.0
        lin, orth = bool(c["linear"]), bool(c["orthogonal"])
        m = SSGPR(18, 6, n_features=nf, length_scales=ell, linear=lin, orthogonal=orth,
                  seed=seed)
        # Xs is in time order (the data set's train rows): contiguous hold-out blocks
        m.fit_hyperparameters(Xs, Ytr, n_subsample=int(c["n_subsample"]), seed=seed,
                              min_noise=float(c["min_noise"]), holdout=float(c["holdout"]),
                              n_select=int(c["n_select"]))
        note = _ssgpr_note(m, nf, lin, orth)
    rng = np.random.default_rng(seed)
    idx = rng.permutation(len(Xs))
    m.partial_fit(Xs[idx], Ytr[idx])  # one pass: a posterior counts each sample once
    return _ssgpr_row(m, Xs, Ytr, d["Xtes"], d["std"], time.perf_counter() - t0, note)


def _ssgpr_row(m: Any, Xtr: FloatArray, Ytr: FloatArray, Xte: FloatArray, scale: Any,
               train_s: float, note: str) -> _Row:
    """A trained SSGPR's row: µs per predict on Xte and per update (true pairs of Xtr,
    on a copy); it predicts raw inputs divided by ``scale`` (what it was trained on)."""
    import copy

    out = np.zeros(6)
    us = _median_us(lambda x: m.predict(x, out=out), Xte)
    m2 = copy.deepcopy(m)  # time updates with true (x, y) pairs on a copy
    upd = _median_us(lambda i: m2.update(Xtr[int(i[0])], Ytr[int(i[0])], out=out),
                     np.arange(300.0)[:, None], n=200)
    return _Row(lambda X: m.predict(X / scale), train_s, us, us_update=upd, note=note)


def _ssgpr_note(m: Any, nf: int, lin: bool, orth: bool) -> str:
    """The row's note: features, hyper-parameter time, the hold-out selection."""
    h = m.hyperparameter_fit
    sel = ""
    if "scale" in h["groups"][0]:
        sc = [g["scale"] for g in h["groups"]]
        ra = [g["ratio"] for g in h["groups"]]
        sel = (f", hold-out: ℓ×{sc[0]:g}, σ_n²/σ_f² {ra[0]:.0e}" if len(sc) == 1 else
               f", hold-out: ℓ×{min(sc):g}–{max(sc):g}, σ_n²/σ_f² {min(ra):.0e}–"
               f"{max(ra):.0e}")
    return (f"{nf}{' orthogonal' if orth else ''} features{' + linear' if lin else ''}, "
            f"hyper-parameters {h['seconds']:.1f} s{sel}")


def _exact_gp(d: Mapping[str, Any], cfg: Mapping[str, Any], seed: int) -> _Row:
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel

    from ..gp_hyper import fit_gp_hyperparameters

    c = cfg["exact_gp"]
    rng = np.random.default_rng(seed)
    n_rows, n_fit = int(c["rows"]), int(c["fit_rows"])
    idx = rng.permutation(len(d["Xs"]))
    Xr, Yr = d["Xs"][idx[:n_rows]], d["Ytr"][idx[:n_rows]]
    t0 = time.perf_counter()
    gps = []
    for j in range(6):
        s = float(np.sqrt((Yr[:n_fit, j] ** 2).mean())) or 1.0
        # no noise floor: the exact GP is the ceiling, not a random-feature model
        h = fit_gp_hyperparameters(Xr[:n_fit], Yr[:n_fit, j:j + 1] / s, min_noise=1e-8)
        k = ConstantKernel(h["signal_var"] * s * s, "fixed") * RBF(h["length_scales"], "fixed")
        gps.append(GaussianProcessRegressor(k, alpha=h["noise_var"] * s * s,
                                            optimizer=None).fit(Xr, Yr[:, j]))
    train_s = time.perf_counter() - t0

    def pred(X: FloatArray) -> FloatArray:
        return np.column_stack([g.predict(X / d["std"]) for g in gps])

    us = _median_us(lambda x: pred(x[None, :]), d["Xte"], n=50)
    return _Row(pred, train_s, us, note=f"{n_rows} rows, hyper-parameters on {n_fit}")


def _semiparametric(d: Mapping[str, Any], cfg: Mapping[str, Any], seed: int) -> _Row:
    """The PUMA's kinematics and a wrong inertial model (link i's mass and inertia × fᵢ,
    fᵢ ~ U(lo, hi) seeded, no friction) learned on-line, plus a residual learner."""
    from ..robots import puma560
    from ..semiparametric import SemiparametricDynamics

    sp = cfg.get("semiparametric", {})
    lo, hi = sp.get("inertia_factors", [0.8, 1.25])
    f = np.random.default_rng(seed).uniform(float(lo), float(hi), size=6)
    zero = np.zeros(6)
    nominal = puma560().with_scaled_inertias(f).with_friction(zero, zero, zero)
    m = SemiparametricDynamics(nominal, residual=sp.get("residual", "lwpr"), gravity=False)
    t0 = time.perf_counter()
    m.fit(d["Xtr"], d["Ytr"], shuffle=True, seed=seed)
    train_s = time.perf_counter() - t0
    us = _median_us(m.predict, d["Xte"], n=200)
    upd = _median_us(lambda i: m.update(d["Xtr"][int(i[0])], d["Ytr"][int(i[0])]),
                     np.arange(200.0)[:, None], n=200)
    note = (f"link inertias × {np.round(f, 2).tolist()}; {m.n_params} parameters"
            + (f", {sum(m.num_rfs)} RFs" if any(m.num_rfs) else ""))
    return _Row(m.predict, train_s, us, us_update=upd, note=note)


def _sklearn_batch(d: Mapping[str, Any], kind: str, seed: int) -> _Row:
    from sklearn.ensemble import HistGradientBoostingRegressor
    from sklearn.linear_model import Ridge
    from sklearn.multioutput import MultiOutputRegressor
    from sklearn.neighbors import KNeighborsRegressor
    from sklearn.neural_network import MLPRegressor

    est: Any
    if kind == "ridge":
        est = Ridge(alpha=1.0)
    elif kind == "mlp":
        est = MLPRegressor(hidden_layer_sizes=(128, 128), max_iter=200, random_state=seed)
    elif kind == "hgb":
        est = MultiOutputRegressor(HistGradientBoostingRegressor(random_state=seed))
    else:
        est = KNeighborsRegressor(n_neighbors=80)
    ys = d["Ytr"].std(axis=0)
    t0 = time.perf_counter()
    est.fit(d["Xs"], d["Ytr"] / ys)
    train_s = time.perf_counter() - t0

    def pred(X: FloatArray) -> FloatArray:
        return est.predict(X / d["std"]) * ys

    if kind == "knn":
        us = _median_us(lambda x: pred(x[None, :]), d["Xte"], n=50)
        return _Row(pred, train_s, us)
    return _Row(pred, train_s, _batch_us(pred, d["Xte"]), batch=True)


def _river(d: Mapping[str, Any], kind: str, seed: int) -> _Row:
    from river import linear_model, preprocessing, tree

    names = [f"x{i}" for i in range(18)]
    ys = d["Ytr"].std(axis=0)
    if kind == "river_linear":
        models = [preprocessing.StandardScaler() | linear_model.LinearRegression()
                  for _ in range(6)]
    else:
        models = [tree.HoeffdingAdaptiveTreeRegressor(seed=seed) for _ in range(6)]
    rng = np.random.default_rng(seed)
    idx = rng.permutation(len(d["Xs"]))
    t0 = time.perf_counter()
    for i in idx:
        x = dict(zip(names, d["Xs"][i].tolist(), strict=True))
        for j, m in enumerate(models):
            m.learn_one(x, float(d["Ytr"][i, j] / ys[j]))
    train_s = time.perf_counter() - t0

    def one(x: FloatArray) -> FloatArray:
        xd = dict(zip(names, (x / d["std"]).tolist(), strict=True))
        return np.array([m.predict_one(xd) for m in models]) * ys

    def pred(X: FloatArray) -> FloatArray:
        return np.array([one(x) for x in X])

    return _Row(pred, train_s, _median_us(one, d["Xte"], n=200))


def run_peers(ds: Any, cfg: Mapping[str, Any], lwpr: Any = None,
              lwpr_seconds: float | None = None, seed: int = 0,
              progress: Callable[[str], Any] | None = None,
              on_row: Callable[[dict[str, Any]], Any] | None = None) -> dict[str, Any]:
    """Train and measure every row of ``cfg["rows"]`` on the data set ``ds``.

    ``lwpr`` / ``lwpr_seconds``: E1's trained LWPR and its training time (else
    LWPR is trained here with ``cfg["lwpr_params"]`` for
    ``cfg["lwpr_presentations"]``; ``cfg["reference"] = False`` and no "lwpr" row:
    no LWPR, no ratios — for splitting a long run over processes). Returns
    ``{"rows": [...], "other_toolbox": {...},
    "reference": "lwpr"}``; each row has name, online, test_nmse, other_nmse,
    per-joint values, train_s, us_predict, us_update, their ratios to LWPR's, note.
    """
    tr, te = ds.train, ds.test
    Xtr, Ytr, Xte, Yte = tr.inputs(), tr.targets(), te.inputs(), te.targets()
    std = Xtr.std(axis=0)
    std = np.where(std > 1e-12, std, 1.0)
    ot = cfg["other_toolbox"]
    oth: tuple[FloatArray, FloatArray] | None
    try:
        oth = other_toolbox_set(int(ot["n_samples"]), int(ot["seed"]))
        oth_note = "Robotics Toolbox Puma560.rne, gravity-free, viscous friction"
    except ImportError as exc:
        oth, oth_note = None, f"skipped: {exc}"
        oth_missing = exc.name or str(exc)
    else:
        oth_missing = None
    d = {"Xtr": Xtr, "Ytr": Ytr, "Xte": Xte, "Yte": Yte, "std": std, "Xs": Xtr / std,
         "Xtes": Xte / std}
    rows: list[dict[str, Any]] = []
    rows_cfg = list(cfg["rows"])
    if "lwpr" not in rows_cfg and cfg.get("reference", True):
        rows_cfg.insert(0, "lwpr")
    for kind in rows_cfg:
        if kind not in ROWS:
            raise ValueError(f"unknown peers row {kind!r}; rows: {', '.join(ROWS)}")
        if progress is not None:
            progress(f"peers: {ROWS[kind]} ...")
        try:
            if kind in ("lwpr", "lwpr_linear"):
                r = _lwpr(d, cfg, lwpr if kind == "lwpr" else None,
                          lwpr_seconds if kind == "lwpr" else None, kind == "lwpr_linear",
                          seed)
            elif kind.startswith("ssgpr"):
                r = _ssgpr(d, kind, cfg, seed)
            elif kind == "exact_gp":
                r = _exact_gp(d, cfg, seed)
            elif kind.startswith("river"):
                r = _river(d, kind, seed)
            elif kind == "semiparametric":
                r = _semiparametric(d, cfg, seed)
            else:
                r = _sklearn_batch(d, kind, seed)
        except ImportError as exc:
            rows.append({"key": kind, "name": ROWS[kind], "skipped": missing_text(exc.name)})
            continue
        test, test_j = nmse(np.asarray(r.pred(Xte)), Yte)
        row = {"key": kind, "name": ROWS[kind], "online": ONLINE[kind],
               "test_nmse": test, "test_nmse_per_joint": test_j.tolist(),
               "train_s": r.train_s, "us_predict": r.us_predict, "batch_predict": r.batch,
               "us_update": r.us_update, "note": r.note}
        if oth is not None:
            o, o_j = nmse(np.asarray(r.pred(oth[0])), oth[1])
            row["other_nmse"], row["other_nmse_per_joint"] = o, o_j.tolist()
        rows.append(row)
        if on_row is not None:
            on_row(row)
        if progress is not None:
            progress(f"peers: {ROWS[kind]}: test nMSE {test:.4f}, train {r.train_s:.1f} s, "
                     f"{r.us_predict:.1f} µs/predict")
    ref = next((r for r in rows if r["key"] == "lwpr"), {})
    for r in rows:
        if "skipped" in r:
            continue
        for k in ("train_s", "us_predict", "us_update"):
            a, b = r.get(k), ref.get(k)
            r[f"{k}_ratio"] = (a / b) if (a is not None and b) else None
    return {"rows": rows, "reference": "lwpr",
            "other_toolbox": {"n_samples": int(ot["n_samples"]),
                              "seed": int(ot["seed"]), "source": oth_note,
                              "missing": oth_missing},
            "config": dict(cfg)}


def _g(x: Any, fmt: str) -> str:
    return "—" if x is None else format(x, fmt)


def _nmse(x: float) -> str:
    """An nMSE for the table: 4 decimals, or 3 significant digits below 0.001."""
    return f"{x:.4f}" if x >= 1e-3 or x == 0 else f"{x:.3g}"


def markdown(res: Mapping[str, Any]) -> list[str]:
    """The peers section of the report (a list of Markdown lines)."""
    p = res.get("peers")
    if not p:
        return []
    ot = p["other_toolbox"]
    other = not (ot.get("missing") or str(ot["source"]).startswith("skipped"))
    if other:
        oth_text = (f"*Other-toolbox set*: {ot['n_samples']} samples of new reaching movements "
                    f"(seed {ot['seed']}), torques from {ot['source']}.")
    else:
        oth_text = (f"The other-toolbox check (the learners on new movements whose torques come "
                    f"from the Robotics Toolbox) is not run: {missing_text(ot.get('missing'))}.")
    lines = ["## Peers: the learners a user would pick instead", "",
             "E1's task (desired q, q̇, q̈ → gravity-free torque, 18 → 6), the data set's "
             f"split by whole movements, nMSE averaged over the joints. {oth_text} Times in "
             "this run on this machine; ratios to "
             "rlwpr LWPR (E1's network) in brackets. µs/predict: one sample "
             "(median), or batch time per row for batch learners.", "",
             "| learner | online | test nMSE | " + ("other-toolbox nMSE | " if other else "")
             + "train s | µs/predict | µs/update | note |",
             "|---|---|---|---|---|---|---|" + ("---|" if other else "")]
    skipped = []
    for r in p["rows"]:
        if "skipped" in r:
            skipped.append(r)
            continue
        rp = r.get("us_predict_ratio")
        ru = r.get("us_update_ratio")
        rt = r.get("train_s_ratio")
        o = r.get("other_nmse")
        oth_cell = f"{'—' if o is None else _nmse(o)} | " if other else ""
        lines.append(
            f"| {r['name']} | {r['online']} | {_nmse(r['test_nmse'])} | "
            f"{oth_cell}{r['train_s']:.1f} ({_g(rt, '.2f')}×) | "
            f"{r['us_predict']:.1f}{' (batch)' if r['batch_predict'] else ''} "
            f"({_g(rp, '.2f')}×) | {_g(r.get('us_update'), '.0f')}"
            f"{f' ({ru:.2f}×)' if ru is not None else ''} | {r['note']} |")
    if skipped:
        lines += ["", "Not run: " + "; ".join(f"{r['name']} — {r['skipped']}" for r in skipped)
                  + "."]
    best = min((r for r in p["rows"] if "skipped" not in r), key=lambda r: r["test_nmse"])
    lines += ["", f"Best test nMSE: {best['name']} ({_nmse(best['test_nmse'])})."]
    if any(r["key"] == "semiparametric" and "skipped" not in r for r in p["rows"]):
        lo, hi = p.get("config", {}).get("semiparametric", {}).get("inertia_factors",
                                                                    [0.8, 1.25])
        lines += ["", f"The semiparametric row is not given only data: it has the robot's "
                  f"kinematics and an inertial model with every link's mass and inertia "
                  f"scaled by a factor in [{lo:g}, {hi:g}] and friction coefficients starting "
                  "from 0. The simulated "
                  "plant is a rigid-body model of exactly that structure, so here only its "
                  "parameters are wrong; on a real arm part of the torque is not rigid-body "
                  "dynamics (docs/semiparametric.md, KUKA LWR)."]
    lines.append("")
    return lines


#: pip packages of the optional modules the report's rows need, by import name.
PIP_NAMES = {"roboticstoolbox": "roboticstoolbox-python", "sklearn": "scikit-learn",
             "river": "river", "pinocchio": "pin"}


def missing_text(module: str | None) -> str:
    """One clause: which module is missing and how to get it."""
    if not module:
        return "an optional package is missing"
    pkg = PIP_NAMES.get(module.split(".")[0], module)
    return (f"the optional package {pkg} is not installed (`pip install {pkg}`; "
            "`pip install \".[all,test]\"` installs it with the test tools)")
