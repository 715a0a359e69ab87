"""RLWPR (q, q̇) against LWPR on several protocols of one log (prints markdown and JSON).

    python benchmarks/rlwpr_protocols.py [CSV] [--protocols split,folds,time]
        [--rows 0,1,2,3] [--epochs 10] [--lag L] [--param NAME=VALUE ...]
        [--burn-in B] [--margins M,...] [--out FILE.jsonl]

CSV: a log ``rlwpr import`` reads (default: the KUKA LWR log, ``$RLWPR_KUKA_CSV`` or
``kuka_lwr_log.csv`` in ``$RLWPR_KUKA_LWR``; skips with one line when absent).
Protocols (each a list of train/test partitions of the imported log, by movement):

* ``split``: ``rlwpr import LOG --test 0.3`` — the last 30 % of the movements held out
  (KUKA: trajectories 7-9);
* ``folds``: leave two movements out, 5 folds (movements 2k, 2k+1 held out;
  ``benchmarks/semiparametric.py kuka``'s folds);
* ``time``: a time split inside every movement — its first 70 % train, its last 30 %
  test (the test piece predicted from the measured torque just before it, its input
  history from the sample before it).

Rows (the ``rlwpr train`` defaults: the configuration's E1 parameters, 10 epochs of the
training rows, RLWPR with input history on q̇ in sample order, guarded on the training
movements, free-running): 0 LWPR (q, q̇); 1 LWPR (q, q̇, q̈ causal, the importer's
``butter-causal``); 2 RLWPR (q, q̇) defaults; 3 RLWPR (q, q̇) output recurrence only;
4 LWPR on (q, q̇, q̇(n) − q̇(n−L)), the causal features of RLWPR's input history at lag
``--lag`` L (its feed-forward part when the guard closes every recurrence: the screen
of ``docs/rlwpr-e1.md`` §12). ``--lag`` also sets RLWPR's ``history_lag`` in rows 2-3
(default: what ``rlwpr train`` chooses from the log's sample rate).
Every trained network is also evaluated with its inputs clipped into the box of the
training inputs it has seen (``clip``: per input, the smallest and largest training
value — for RLWPR including its input-history differences), the same network, so the
two columns differ only by the treatment outside the training region; ``--margins
0.05,0.1`` adds columns ``clip+M``: clipped into the box widened by M times its width on
each side (a local model's slope kept for M of the box beyond it). Beside them:
the training torques' mean (a constant). nMSE per joint averaged over the joints.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from rlwpr import LWPR, RLWPR
from rlwpr.experiments import e1

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from qdd_estimators import kuka_log


def nmse(P: np.ndarray, Y: np.ndarray) -> float:
    return float(np.mean(np.mean((P - Y) ** 2, 0) / np.var(Y, 0)))


def partitions(ds: Any, protocol: str) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, train mask, test mask) over the rows of the imported data set ``ds``."""
    mv = np.asarray(ds.data["movement"])
    ids = np.unique(mv)
    if protocol == "split":
        test = np.asarray(ds.data["is_test"], dtype=bool)
        return [("split", ~test, test)]
    if protocol == "folds":
        out = []
        for f in range(len(ids) // 2):
            te = np.isin(mv, ids[2 * f:2 * f + 2])
            out.append((f"fold {f}", ~te, te))
        return out
    if protocol == "time":
        te = np.zeros(len(mv), dtype=bool)
        for k in ids:
            rows = np.flatnonzero(mv == k)
            te[rows[round(0.7 * len(rows)):]] = True
        return [("time 70/30", ~te, te)]
    raise ValueError(f"unknown protocol {protocol!r}")


def lagged_features(Xall: np.ndarray, mv: np.ndarray, cols: list[int], lag: int
                    ) -> np.ndarray:
    """Xall followed by x_i(n) − x_i(n − lag) of the columns ``cols``, within every
    movement of ``mv`` (x taken as constant before the movement's first row), computed
    here independently of RLWPR (row 4's features)."""
    D = np.zeros((len(Xall), len(cols)))
    for k in np.unique(mv):
        r = np.flatnonzero(mv == k)
        V = Xall[r][:, cols]
        D[r] = V - V[np.maximum(np.arange(len(r)) - lag, 0)]
    return np.hstack([Xall, D])


def pieces(mask: np.ndarray, mv: np.ndarray) -> list[np.ndarray]:
    """Row indices of the runs of consecutive rows of one movement inside ``mask``."""
    rows = np.flatnonzero(mask)
    cuts = np.flatnonzero((np.diff(rows) != 1) | (np.diff(mv[rows]) != 0)) + 1
    return np.split(rows, cuts)


def _windows(mask: np.ndarray, mv: np.ndarray, frac: float) -> np.ndarray:
    """The last ``frac`` of every run of ``mask`` (a boolean mask)."""
    w = np.zeros(len(mv), dtype=bool)
    for p in pieces(mask, mv):
        w[p[round((1.0 - frac) * len(p)):]] = True
    return w


def _sequences(model: RLWPR, Xall: np.ndarray, Yall: np.ndarray, mv: np.ndarray,
               mask: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, Any]]:
    """(network inputs, Y, y_prev) of every run of ``mask``: the input history from the
    movement's start, the measured torque before a run that starts inside it."""
    out = []
    for p in pieces(mask, mv):
        a = int(np.flatnonzero(mv == mv[p[0]])[0])
        full = model.with_input_history(Xall[a:p[-1] + 1])[p[0] - a:]
        out.append((full, Yall[p], Yall[p[0] - 1] if p[0] > a else None))
    return out


def _modes(margins: tuple[float, ...]) -> list[tuple[str, float | None]]:
    """(column, margin) of every evaluation: plain (None), clip (0), clip+M."""
    return [("plain", None), ("clip", 0.0), *((f"clip+{m:g}", m) for m in margins)]


def _widened(lo: np.ndarray, hi: np.ndarray, m: float) -> tuple[np.ndarray, np.ndarray]:
    """The box [lo, hi] widened by m times its width on each side."""
    return lo - m * (hi - lo), hi + m * (hi - lo)


@contextmanager
def _predicting(model: RLWPR, m: float | None) -> Iterator[None]:
    """RLWPR predicting as column ``m`` of :func:`_modes` (None: its inputs as they are;
    0: clipped into its box; M: into the box widened by M); its box and ``outside`` are
    restored after."""
    box = model._box.copy()
    model._clip = m is not None  # the network's own box (outside="clip")
    if m:
        model._box[0], model._box[1] = _widened(box[0], box[1], m)
    try:
        yield
    finally:
        model._box[:] = box
        model._clip = model.params["outside"] == "clip"


def _evaluate(model: Any, Xall: np.ndarray, Yall: np.ndarray, mv: np.ndarray,
              te: np.ndarray, lo: np.ndarray, hi: np.ndarray, res: dict[str, Any],
              prefix: str = "", margins: tuple[float, ...] = ()) -> None:
    """Test nMSE with the inputs as they are ("plain"), clipped into the box, and clipped
    into the box widened by each of ``margins``."""
    Yt = Yall[te]
    for mode, m in _modes(margins if not prefix else ()):
        if isinstance(model, RLWPR):
            with _predicting(model, m):
                P = np.vstack([model._predict_seq(Xn, 0.001, False, y0, None)
                               for Xn, _, y0 in _sequences(model, Xall, Yall, mv, te)])
        else:
            Xp = Xall[te] if m is None else np.clip(Xall[te], *_widened(lo, hi, m))
            P = model.predict(Xp)
        res[prefix + mode] = nmse(P, Yt)
        res[prefix + mode + "_per_joint"] = (np.mean((P - Yt) ** 2, 0)
                                             / np.var(Yt, 0)).round(3).tolist()
    if isinstance(model, RLWPR):
        res[prefix + "kept"] = int(sum(model.recurrence_kept_))
        model.reset()


def run_row(row: int, ds: Any, tr: np.ndarray, te: np.ndarray, epochs: int, cfg: dict,
            guard_window: float = 0.0, hold: bool = False, lag: int | None = None,
            extra: dict[str, Any] | None = None, margins: tuple[float, ...] = ()
            ) -> dict[str, Any]:
    """Train row ``row`` on the rows ``tr``, evaluate on ``te``. ``guard_window`` > 0
    (RLWPR): also re-apply the guard on the last ``guard_window`` of every training
    movement (keys ``gw_*``); ``hold``: those windows are left out of the training.
    ``lag``: RLWPR's ``history_lag`` and row 4's lag (None: from the log's rate);
    ``extra``: RLWPR parameters over the configuration's (rows 2-3, ``--param``);
    ``margins``: the ``clip+M`` columns (``--margins``)."""
    mv = np.asarray(ds.data["movement"])
    inputs = "q,qd,qdd" if row == 1 else "q,qd"
    Xall, Yall = ds.inputs(inputs), ds.targets()
    if lag is None:
        lag = e1.history_lag(ds.generation.get("sample_rate_hz"))
    if row == 4:
        Xall = lagged_features(Xall, mv, e1.history_indices(ds, inputs, "qd"), lag)
    win = _windows(tr, mv, guard_window) if guard_window > 0 else np.zeros(len(mv), bool)
    if hold:
        tr = tr & ~win
    train = ds.subset(tr, "train")
    X, Y, g = Xall[tr], Yall[tr], mv[tr]
    if row in (2, 3):
        params = e1.rlwpr_params(train, cfg["rlwpr"], "q,qd")
        if row == 3:
            params["input_history"] = []
        else:
            params["history_lag"] = lag
        params.update(extra or {})
        model: Any = RLWPR(X.shape[1], Y.shape[1], **params)
        order = e1._order_of(cfg)
    else:
        model = LWPR(X.shape[1], Y.shape[1], **cfg["lwpr"]["params"])
        order = {}
    n = epochs * len(X)
    ev = {"train": (X, Y, g), "test": (Xall[te], Yall[te], mv[te])}
    t = time.perf_counter()
    e1.train_with_curve(model, X, Y, g, n, n, ev, seed=0, **order)
    secs = time.perf_counter() - t
    # the box of the training inputs the network has seen (its network inputs)
    if isinstance(model, RLWPR):
        Xn = np.vstack([s[0] for s in _sequences(model, Xall, Yall, mv, tr)])
    else:
        Xn = X
    lo, hi = Xn.min(0), Xn.max(0)
    res: dict[str, Any] = {"secs": secs, "rfs": [min(model.num_rfs), max(model.num_rfs)],
                           "lag": lag}
    _evaluate(model, Xall, Yall, mv, te, lo, hi, res, margins=margins)
    if isinstance(model, RLWPR):
        res["box_matches"] = bool(np.array_equal(model.input_box[0], lo)
                                  and np.array_equal(model.input_box[1], hi))
        if guard_window > 0:
            for mode in ("plain", "clip"):  # the guard judged as the network will predict
                model._clip = mode == "clip"
                model._guard(_sequences(model, Xall, Yall, mv, win))
                _evaluate(model, Xall, Yall, mv, te, lo, hi, sub := {}, "gw_")
                res["gw_" + mode] = sub["gw_" + mode]
                res["gw_kept_" + mode] = sub["gw_kept"]
    res["outside"] = float(np.mean(((Xall[te] < Xall[tr].min(0)) | (Xall[te] > Xall[tr].max(0))
                                    ).any(1)))
    return res


def e1_rows(rows: list[int], out: str | None, lag: int | None = None,
            extra: dict[str, Any] | None = None, burn_in: int | None = None,
            margins: tuple[float, ...] = ()) -> None:
    """E1 quick (``configs/paper.json`` quick, seed 0): the same rows on E1's inputs
    (desired q_d, q̇_d; row 1 with q̈_d), the configuration's budget, the whole test set;
    ``lag``: as :func:`run_row` (None: from the data set's 100 Hz rate)."""
    from rlwpr.datasets import make_dataset
    from rlwpr.experiments.reproduce import load_config
    from rlwpr.recurrent import split_sequences

    cfg = load_config(quick=True)
    dc, c = cfg["dataset"], cfg["e1"]
    if burn_in is not None:
        c["rlwpr"]["burn_in"] = burn_in
    ds = make_dataset(n_samples=int(dc["n_samples"]), seed=0, n_test=int(dc["n_test"]),
                      coulomb=bool(dc["coulomb"]))
    if lag is None:
        lag = e1.history_lag(ds.generation.get("sample_rate_hz"))
    for r in rows:
        inputs = "q_d,qd_d,qdd_d" if r == 1 else "q_d,qd_d"
        d = e1.training_data(ds, inputs, c, 0)
        if r == 4:  # the lagged difference of q̇_d as LWPR features, per movement
            cols = e1.history_indices(ds.train, inputs, "qd_d")
            d = {**d, "X": lagged_features(d["X"], d["groups"], cols, lag),
                 "X_test": lagged_features(d["X_test"], d["groups_test"], cols, lag)}
            tr_ev = d["evals"]["train"]
            te_ev = d["evals"]["test"]
            d["evals"] = {k: (lagged_features(e[0], e[2], cols, lag), e[1], e[2])
                          for k, e in (("train", tr_ev), ("test", te_ev))}
        if r in (2, 3):
            params = e1.rlwpr_params(ds.train, c["rlwpr"])
            if r == 3:
                params["input_history"] = []
            else:
                params["history_lag"] = lag
            params.update(extra or {})
            model: Any = RLWPR(d["X"].shape[1], d["Y"].shape[1], **params)
            order = e1._order_of(c)
        else:
            model, order = LWPR(d["X"].shape[1], d["Y"].shape[1], **c["lwpr"]["params"]), {}
        P = int(c["presentations"])
        t = time.perf_counter()
        e1.train_with_curve(model, d["X"], d["Y"], d["groups"], P, P, d["evals"], seed=0,
                            **order)
        res: dict[str, Any] = {"protocol": "e1 quick", "part": "test", "row": ROWS[r],
                               "secs": time.perf_counter() - t, "lag": lag,
                               "burn_in": int(c["rlwpr"]["burn_in"]),
                               "rfs": [min(model.num_rfs), max(model.num_rfs)]}
        Xt, Yt, gt = d["X_test"], d["Y_test"], d["groups_test"]
        if isinstance(model, RLWPR):
            for mode, m in _modes(margins):
                with _predicting(model, m):
                    Pr = np.concatenate([model.predict_sequence(Xs)
                                         for Xs, _ in split_sequences(Xt, Yt, gt)])
                res[mode] = nmse(Pr, Yt)
            res["kept"] = int(sum(model.recurrence_kept_))
        else:
            X = d["X"]
            for mode, m in _modes(margins):
                Xp = Xt if m is None else np.clip(Xt, *_widened(X.min(0), X.max(0), m))
                res[mode] = nmse(model.predict(Xp), Yt)
        print(json.dumps(res), flush=True)
        if out:
            with open(out, "a") as f:
                f.write(json.dumps(res) + "\n")


ROWS = ["LWPR (q, q̇)", "LWPR (q, q̇, q̈ causal)", "RLWPR (q, q̇) defaults",
        "RLWPR (q, q̇) output recurrence only", "LWPR (q, q̇, q̇(n) − q̇(n−L))"]


def load_log(csv: str | None) -> tuple[Path, Any, dict[str, Any]] | None:
    """(path, ``rlwpr import LOG --test 0.3``'s data set, the configuration's E1 section)
    of ``csv`` or the KUKA log; None, having printed why, when there is no such file."""
    from rlwpr.data import import_log
    from rlwpr.experiments.reproduce import load_config

    path = Path(csv or os.environ.get("RLWPR_KUKA_CSV") or kuka_log())
    if not path.exists():
        print(f"skipped: no log at {path} (set RLWPR_KUKA_LWR)")
        return None
    return path, import_log(str(path), test=0.3), load_config()["e1"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("csv", nargs="?", default=None)
    ap.add_argument("--protocols", default="split,folds,time")
    ap.add_argument("--rows", default="0,1,2,3")
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--out", default=None)
    ap.add_argument("--only", default=None, help="partition names to run, comma-separated")
    ap.add_argument("--e1", action="store_true", help="E1 quick instead of a log")
    ap.add_argument("--guard-window", type=float, default=0.0,
                    help="RLWPR: re-guard on the last this fraction of every training movement")
    ap.add_argument("--hold", action="store_true",
                    help="with --guard-window: leave those windows out of the training")
    ap.add_argument("--lag", type=int, default=None,
                    help="RLWPR's history_lag and row 4's lag (default: from the log's rate)")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="an RLWPR parameter for rows 2-3 (VALUE as JSON), repeatable")
    ap.add_argument("--burn-in", type=int, default=None, metavar="B",
                    help="rows 2-3: the sample order's free-running burn-in (default: the "
                         "configuration's e1.rlwpr.burn_in)")
    ap.add_argument("--margins", default="", metavar="M,...",
                    help="also clip into the box widened by M times its width on each side")
    a = ap.parse_args(argv)
    try:
        margins = tuple(float(m) for m in a.margins.split(",") if m.strip())
    except ValueError:
        ap.error(f"--margins takes numbers separated by commas, got {a.margins!r}")
    if not all(np.isfinite(m) and m > 0 for m in margins):
        ap.error(f"--margins must be positive finite numbers, got {a.margins!r}")
    if a.burn_in is not None and a.burn_in < 0:
        ap.error(f"--burn-in must be a non-negative integer, got {a.burn_in}")
    extra: dict[str, Any] = {}
    for item in a.param:
        name, sep, value = item.partition("=")
        if not sep or not name:
            ap.error(f"--param takes NAME=VALUE, got {item!r}")
        try:
            extra[name] = json.loads(value)
        except json.JSONDecodeError:
            ap.error(f"--param {name}: VALUE must be JSON, got {value!r}")
    if a.e1:
        e1_rows([int(r) for r in a.rows.split(",")], a.out, a.lag, extra, a.burn_in, margins)
        return 0
    got = load_log(a.csv)
    if got is None:
        return 0
    _, ds, cfg = got
    if a.burn_in is not None:
        cfg["rlwpr"]["burn_in"] = a.burn_in
    rows = [int(r) for r in a.rows.split(",")]
    for proto in a.protocols.split(","):
        for name, tr, te in partitions(ds, proto):
            if a.only and name not in a.only.split(","):
                continue
            Y = ds.targets()
            mean = nmse(np.broadcast_to(Y[tr].mean(0), Y[te].shape), Y[te])
            rec = {"protocol": proto, "part": name, "row": "mean", "plain": mean,
                   "clip": mean}
            print(json.dumps(rec), flush=True)
            if a.out:
                with open(a.out, "a") as f:
                    f.write(json.dumps(rec) + "\n")
            for r in rows:
                res = run_row(r, ds, tr, te, a.epochs, cfg, a.guard_window, a.hold, a.lag,
                              extra, margins)
                rec = {"protocol": proto, "part": name, "row": ROWS[r],
                       "burn_in": int(cfg["rlwpr"]["burn_in"]), **res}
                print(json.dumps(rec), flush=True)
                if a.out:
                    with open(a.out, "a") as f:
                        f.write(json.dumps(rec) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
