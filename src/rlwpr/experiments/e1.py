"""Experiment E1: off-line learning of the PUMA 560 inverse dynamics (Table I, Fig. 3).

The paper trains LWPR on the desired (q, q̇, q̈) (18 inputs) and RLWPR on the
desired (q, q̇) only (12 inputs; acceleration information is meant to come
through the recurrence) for 120,000 presentations of the 45,000 training
samples and reports nMSE on the training and test sets along the way:
LWPR 0.0935 / 0.024 (640 RFs, 1 h 15 min), RLWPR 0.0430 / 0.016 (381 RFs,
under 30 min).

Here (:func:`train_with_curve`):

* a *presentation* is one training sample given to ``update``. LWPR sees the
  training samples in a seeded random order, epoch after epoch (as
  ``LWPR.fit``); RLWPR sees whole training movements in a seeded random order,
  each from a reset state (as ``RLWPR.fit``), so a curve point falls at the
  end of the movement that crosses the ``eval_every`` boundary;
* every ``eval_every`` presentations the nMSE (MSE / variance of the target,
  per joint, then averaged over joints) is measured on a fixed subset of the
  training movements and on a fixed subset of the test movements — whole
  movements, so RLWPR is evaluated *free-running* (``predict_sequence`` from a
  reset state: its recurrent input is its own past output, as in control);
* training time excludes the evaluations.

:func:`run_e1` trains both networks; :func:`ablation` trains RLWPR variants
(recurrence order, local/global, teacher forcing, ...) for a shorter budget.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..lwpr import LWPR
from ..network import Network
from ..recurrent import RLWPR, split_sequences

__all__ = [
    "PAPER_TABLE1",
    "Curve",
    "E1Result",
    "ablation",
    "nmse",
    "run_e1",
    "select_movements",
    "train_with_curve",
]

FloatArray = NDArray[np.float64]

#: Table I of the paper: train nMSE, test nMSE, RFs, training time [s].
PAPER_TABLE1: dict[str, dict[str, float]] = {
    "LWPR": {"train_nmse": 0.0935, "test_nmse": 0.024, "rfs": 640, "seconds": 4500.0},
    "RLWPR": {"train_nmse": 0.0430, "test_nmse": 0.016, "rfs": 381, "seconds": 1800.0},
}


def nmse(Y_hat: FloatArray, Y: FloatArray) -> tuple[float, FloatArray]:
    """nMSE as in the paper: per output MSE / variance of the target; returns (mean, (n_out,))."""
    var = Y.var(axis=0)
    per = ((Y_hat - Y) ** 2).mean(axis=0) / np.where(var > 1e-12, var, 1.0)
    return float(per.mean()), per


@dataclass
class Curve:
    """The learning curve of one network: nMSE on train/test subsets against presentations."""

    presentations: list[int] = field(default_factory=list)
    train_nmse: list[float] = field(default_factory=list)
    test_nmse: list[float] = field(default_factory=list)
    rfs: list[list[int]] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class E1Result:
    """Outcome of :func:`run_e1`: per network its curve, final numbers and model."""

    curves: dict[str, Curve]
    final: dict[str, dict[str, Any]]
    models: dict[str, Network]
    ablation: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"curves": {k: c.to_dict() for k, c in self.curves.items()},
                "final": self.final, "ablation": self.ablation, "paper": PAPER_TABLE1}


def select_movements(movement: NDArray[Any], n_samples: int, seed: int) -> NDArray[np.bool_]:
    """A seeded mask of whole movements totalling about ``n_samples`` rows (at least one)."""
    ids = np.unique(movement)
    rng = np.random.default_rng(seed)
    mask = np.zeros(len(movement), dtype=bool)
    for i in rng.permutation(ids):
        if mask.sum() >= n_samples:
            break
        mask |= movement == i
    return mask


def _evaluate(model: Network, X: FloatArray, Y: FloatArray, groups: NDArray[Any]
              ) -> tuple[float, FloatArray]:
    if isinstance(model, RLWPR):
        parts = [model.predict_sequence(Xs) for Xs, _ in split_sequences(X, Y, groups)]
        Y_hat = np.concatenate(parts)
        model.reset()
    else:
        Y_hat = model.predict(X)
    return nmse(np.asarray(Y_hat), Y)


#: Samples per ``partial_fit`` call of a feed-forward network in :func:`train_with_curve`
#: (a progress report after each; the per-call overhead is negligible at this size).
_CHUNK = 1000


def train_with_curve(
    model: Network,
    X: FloatArray,
    Y: FloatArray,
    groups: NDArray[Any],
    presentations: int,
    eval_every: int,
    evals: Mapping[str, tuple[FloatArray, FloatArray, NDArray[Any]]],
    seed: int = 0,
    progress: Callable[[int], object] | None = None,
) -> tuple[Curve, float]:
    """Train ``model`` for ``presentations`` samples, measuring nMSE every ``eval_every``.

    X, Y are the training rows in time order, ``groups`` their movement ids.
    ``evals`` maps "train"/"test" to (X, Y, movement ids) of the evaluation
    subsets. Norms are set to the training data's standard deviations first
    (as ``fit`` does). Returns the curve and the training time (evaluations
    excluded). ``progress`` is called with the number of new presentations.
    """
    model._estimate_norms(X, Y)  # as fit(): norm_in/norm_out from the training data
    rng = np.random.default_rng(seed)
    curve = Curve()
    recurrent = isinstance(model, RLWPR)
    seqs = split_sequences(X, Y, groups) if recurrent else None
    done, next_eval, train_s = 0, eval_every, 0.0

    def record() -> None:
        curve.presentations.append(done)
        for name in ("train", "test"):
            Xe, Ye, ge = evals[name]
            getattr(curve, f"{name}_nmse").append(_evaluate(model, Xe, Ye, ge)[0])
        curve.rfs.append(list(model.num_rfs))
        curve.seconds.append(train_s)

    while done < presentations:
        if recurrent:
            assert seqs is not None
            for i in rng.permutation(len(seqs)):
                if done >= presentations:
                    break
                t = time.perf_counter()
                model.learn_sequence(*seqs[i])  # type: ignore[attr-defined]
                train_s += time.perf_counter() - t
                n = len(seqs[i][0])
                done += n
                if progress is not None:
                    progress(n)
                if done >= next_eval and done < presentations:
                    record()
                    next_eval += eval_every
        else:
            idx = rng.permutation(len(X))
            pos = 0
            while pos < len(idx) and done < presentations:
                # chunks of at most _CHUNK samples so that progress is reported often
                n = min(next_eval - done, len(idx) - pos, presentations - done, _CHUNK)
                t = time.perf_counter()
                model.partial_fit(X[idx[pos:pos + n]], Y[idx[pos:pos + n]])
                train_s += time.perf_counter() - t
                pos += n
                done += n
                if progress is not None:
                    progress(n)
                if done >= next_eval and done < presentations:
                    record()
                    next_eval += eval_every
    record()
    return curve, train_s


def _data(ds: Any, inputs: str, cfg: Mapping[str, Any], seed: int) -> dict[str, Any]:
    tr, te = ds.train, ds.test
    mtr = select_movements(tr.movement, int(cfg["eval_train_samples"]), seed)
    mte = select_movements(te.movement, int(cfg["eval_test_samples"]), seed + 1)
    Xtr, Ytr, Xte, Yte = tr.inputs(inputs), tr.targets(), te.inputs(inputs), te.targets()
    return {"X": Xtr, "Y": Ytr, "groups": tr.movement,
            "evals": {"train": (Xtr[mtr], Ytr[mtr], tr.movement[mtr]),
                      "test": (Xte[mte], Yte[mte], te.movement[mte])},
            "X_test": Xte, "Y_test": Yte, "groups_test": te.movement}


def _final(model: Network, curve: Curve, train_s: float, d: Mapping[str, Any]
           ) -> dict[str, Any]:
    test_full, test_joint = _evaluate(model, d["X_test"], d["Y_test"], d["groups_test"])
    return {"train_nmse": curve.train_nmse[-1], "test_nmse": curve.test_nmse[-1],
            "test_nmse_full": test_full, "test_nmse_per_joint": [float(v) for v in test_joint],
            "rfs_per_output": list(model.num_rfs), "rfs_total": int(sum(model.num_rfs)),
            "rfs_mean": float(np.mean(model.num_rfs)), "seconds": train_s,
            "presentations": curve.presentations[-1], "n_in": model.n_in}


def run_e1(ds: Any, cfg: Mapping[str, Any], seed: int = 0,
           progress: Callable[[str, int, int], Any] | None = None) -> E1Result:
    """Train LWPR (``cfg["lwpr"]``) and RLWPR (``cfg["rlwpr"]``) on the data set ``ds``.

    ``cfg["rlwpr_variants"]`` (name → parameter overrides of RLWPR) adds
    further RLWPR networks trained with the same budget and curves (e.g. the
    global recurrence); they appear in the results under their names.

    ``cfg`` is the ``e1`` section of the configuration (see ``configs/paper.json``).
    ``progress(name, total, step)`` is a factory for progress callbacks: it is
    called once per network with its name and total, and returns a callable
    taking the number of new presentations (or None).
    """
    P, every = int(cfg["presentations"]), int(cfg["eval_every"])
    curves, final, models = {}, {}, {}
    todo: list[tuple[str, type[Network], str, dict[str, Any]]] = [
        ("LWPR", LWPR, cfg["lwpr"]["inputs"], dict(cfg["lwpr"].get("params", {}))),
        ("RLWPR", RLWPR, cfg["rlwpr"]["inputs"], dict(cfg["rlwpr"].get("params", {})))]
    for vname, over in cfg.get("rlwpr_variants", {}).items():
        todo.append((vname, RLWPR, cfg["rlwpr"]["inputs"],
                     {**cfg["rlwpr"].get("params", {}), **over}))
    for name, cls, inputs, params in todo:
        d = _data(ds, inputs, cfg, seed)
        model = cls(d["X"].shape[1], d["Y"].shape[1], **params)
        cb = progress(name, P, 0) if progress is not None else None
        curve, secs = train_with_curve(model, d["X"], d["Y"], d["groups"], P, every,
                                       d["evals"], seed=seed, progress=cb)
        curves[name], models[name] = curve, model
        final[name] = _final(model, curve, secs, d)
    return E1Result(curves, final, models)


def ablation(ds: Any, cfg: Mapping[str, Any], seed: int = 0,
             variants: Mapping[str, Mapping[str, Any]] | None = None,
             progress: Callable[[str, int, int], Any] | None = None) -> list[dict[str, Any]]:
    """RLWPR variants, each trained for ``cfg["ablation"]["presentations"]``.

    Every variant changes the base RLWPR parameters of ``cfg["rlwpr"]`` by
    the given overrides; the base itself and LWPR on (q, q̇) only (the
    honest baseline for "does the recurrence replace q̈?") are included.
    Returns rows with final train/test nMSE (free-running), RFs and time.
    """
    ab = cfg["ablation"]
    P = int(ab["presentations"])
    base = dict(cfg["rlwpr"].get("params", {}))
    inputs = cfg["rlwpr"]["inputs"]
    d = _data(ds, inputs, cfg, seed)
    rows = []
    todo: list[tuple[str, type[Network], dict[str, Any]]] = [
        ("RLWPR (base)", RLWPR, base),
        (f"LWPR on {inputs} (no recurrence)", LWPR, dict(cfg["lwpr"].get("params", {})))]
    for vname, over in (variants if variants is not None else ab["variants"]).items():
        todo.append((f"RLWPR, {vname}", RLWPR, {**base, **over}))
    for name, cls, params in todo:
        model = cls(d["X"].shape[1], d["Y"].shape[1], **params)
        cb = progress(name, P, 0) if progress is not None else None
        curve, secs = train_with_curve(model, d["X"], d["Y"], d["groups"], P, P,
                                       d["evals"], seed=seed, progress=cb)
        f = _final(model, curve, secs, d)
        rows.append({"name": name, "params": {k: v for k, v in params.items()
                                              if k not in base or base[k] != v},
                     **{k: f[k] for k in ("train_nmse", "test_nmse", "test_nmse_full",
                                          "rfs_mean", "seconds", "presentations")}})
    return rows
