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
from ..recurrent import RLWPR, SampleOrder, split_sequences

__all__ = [
    "PAPER_TABLE1",
    "Curve",
    "E1Result",
    "ablation",
    "final_numbers",
    "nmse",
    "run_e1",
    "select_movements",
    "train_with_curve",
    "training_data",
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
    table: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"curves": {k: c.to_dict() for k, c in self.curves.items()},
                "final": self.final, "ablation": self.ablation, "table1": self.table,
                "paper": PAPER_TABLE1}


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
    if isinstance(model, RLWPR) or getattr(model, "is_recurrent", False):
        # (a SemiparametricDynamics with an RLWPR residual: its batch predict is one
        # trajectory from a reset state, as predict_sequence)
        seq = model.predict_sequence if isinstance(model, RLWPR) else model.predict
        parts = [seq(Xs) for Xs, _ in split_sequences(X, Y, groups)]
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
    chunk: int = 0,
    presentation: str = "sequences",
    burn_in: int = 10,
) -> tuple[Curve, float]:
    """Train ``model`` for ``presentations`` samples, measuring nMSE every ``eval_every``.

    X, Y are the training rows in time order, ``groups`` their movement ids.
    ``evals`` maps "train"/"test" to (X, Y, movement ids) of the evaluation
    subsets. Norms are set to the training data's standard deviations first
    (as ``fit`` does). Returns the curve and the training time (evaluations
    excluded). ``progress`` is called with the number of new presentations.

    ``chunk`` > 0 (RLWPR only): present pieces of ``chunk`` consecutive samples
    of the training movements, all pieces in a seeded random order, each from
    the true previous target (``learn_sequence(..., y_prev=Y[start − 1])``; the
    movement's first piece from rest), instead of whole movements: the local
    models then see the workspace about as a shuffled LWPR does, while the
    recurrent part still learns along (short) free-running stretches.

    ``presentation="samples"`` (RLWPR only, E1's default): the training samples
    in a seeded random order, epoch after epoch, as LWPR sees them, each
    learned after a free-running burn-in of ``burn_in`` samples of its movement
    (:class:`rlwpr.recurrent.SampleOrder`); a curve point falls exactly every
    ``eval_every`` presentations, and the training time includes the burn-in
    predictions. ``"sequences"``: whole movements (or ``chunk`` pieces) as above.

    RLWPR: before every curve point (and at the end) the network-level guard
    ``guard_recurrence`` is applied on the "train" evaluation movements (free-running,
    as ``fit`` does at its end); its time counts as training time.
    """
    if presentation not in ("sequences", "samples"):
        raise ValueError(f"presentation must be 'sequences' or 'samples', got {presentation!r}")
    model._estimate_norms(X, Y)  # as fit(): norm_in/norm_out from the training data
    rng = np.random.default_rng(seed)
    curve = Curve()
    recurrent = isinstance(model, RLWPR)
    seqs = split_sequences(X, Y, groups) if recurrent else None
    prevs: list[FloatArray | None] = [None] * (len(seqs) if seqs else 0)
    if recurrent and chunk > 0:
        assert seqs is not None
        pieces: list[tuple[FloatArray, FloatArray]] = []
        prevs = []
        for Xs, Ys in seqs:
            for a in range(0, len(Xs), int(chunk)):
                pieces.append((Xs[a:a + chunk], Ys[a:a + chunk]))
                prevs.append(Ys[a - 1] if a > 0 else None)
        seqs = pieces
    done, next_eval, train_s = 0, eval_every, 0.0

    guard = split_sequences(*evals["train"]) if recurrent else None

    def record() -> None:
        if guard is not None:  # the network delivered at this point: guarded (RLWPR docs)
            t = time.perf_counter()
            model.guard_recurrence(guard)  # type: ignore[attr-defined]
            nonlocal train_s
            train_s += time.perf_counter() - t
        curve.presentations.append(done)
        for name in ("train", "test"):
            Xe, Ye, ge = evals[name]
            getattr(curve, f"{name}_nmse").append(_evaluate(model, Xe, Ye, ge)[0])
        curve.rfs.append(list(model.num_rfs))
        curve.seconds.append(train_s)

    def learned(n: int, t: float) -> None:
        """Book ``n`` presentations learned since ``t``; a curve point when one is due."""
        nonlocal train_s, done, next_eval
        train_s += time.perf_counter() - t
        done += n
        if progress is not None:
            progress(n)
        if done >= next_eval and done < presentations:
            record()
            next_eval += eval_every

    if recurrent and presentation == "samples":
        assert seqs is not None
        so = SampleOrder(model, seqs, burn_in=burn_in, seed=seed)  # type: ignore[arg-type]
        while done < presentations:
            n = min(next_eval - done, presentations - done, _CHUNK)
            t = time.perf_counter()
            so.learn(n)
            learned(n, t)
        record()
        return curve, train_s
    while done < presentations:
        if recurrent:
            assert seqs is not None
            for i in rng.permutation(len(seqs)):
                if done >= presentations:
                    break
                t = time.perf_counter()
                model.learn_sequence(*seqs[i], y_prev=prevs[i])  # type: ignore[attr-defined]
                learned(len(seqs[i][0]), t)
        else:
            idx = rng.permutation(len(X))
            pos = 0
            while pos < len(idx) and done < presentations:
                # chunks of at most _CHUNK samples so that progress is reported often
                n = min(next_eval - done, len(idx) - pos, presentations - done, _CHUNK)
                t = time.perf_counter()
                model.partial_fit(X[idx[pos:pos + n]], Y[idx[pos:pos + n]])
                pos += n
                learned(n, t)
    record()
    return curve, train_s


def _prev_rows(A: FloatArray, groups: NDArray[Any], k: int = 1) -> FloatArray:
    """A(n−k) within each movement (a movement's first row stands for its past)."""
    out = A.copy()
    first = np.r_[True, groups[1:] != groups[:-1]]
    for _ in range(k):
        sh = np.vstack([out[:1], out[:-1]])
        sh[first] = out[first]
        out = sh
    return out


def inputs_of(part: Any, names: str) -> FloatArray:
    """``part.inputs(names)``, plus the derived input ``dqd_d``: the backward difference
    (q̇_d(n) − q̇_d(n−1))/Δt within each movement (the acceleration a learner can
    compute from the velocities it is given, never given q̈ itself)."""
    cols = []
    for nm in names.split(","):
        nm = nm.strip()
        if nm == "dqd_d":
            qd = part.inputs("qd_d")
            dt = float(np.median(np.diff(part.t))) if len(part.t) > 1 else 0.01
            cols.append((qd - _prev_rows(qd, part.movement)) / dt)
        else:
            cols.append(part.inputs(nm))
    return np.hstack(cols)


def default_inputs(ds: Any, section: str, cfg: Mapping[str, Any]) -> str:
    """The inputs a learner of config section ``section`` ("lwpr" or "rlwpr") takes on
    ``ds`` when not told: a simulated PUMA set, the configuration's (the desired state);
    an imported robot log, its own default fields (measured q, q̇, q̈), without the
    acceleration for the recurrent network (whose point is to need none)."""
    if ds.generation.get("source") != "robot log":
        return str(cfg[section]["inputs"])
    own = [f for f in ds.defaults["inputs"].split(",")]
    if section == "rlwpr":
        own = [f for f in own if f != "qdd"] or own
    return ",".join(own)


def training_data(ds: Any, inputs: str, cfg: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """E1's arrays for one network on the inputs ``inputs`` (e.g. "q_d,qd_d"): the
    training rows ``X``, ``Y``, ``groups`` (movement ids, time order), the evaluation
    subsets ``evals`` (whole movements, about ``cfg["eval_train_samples"]`` /
    ``cfg["eval_test_samples"]`` rows, seeded) for :func:`train_with_curve`, and the
    whole test set ``X_test``, ``Y_test``, ``groups_test`` for :func:`final_numbers`."""
    tr, te = ds.train, ds.test
    mtr = select_movements(tr.movement, int(cfg["eval_train_samples"]), seed)
    mte = select_movements(te.movement, int(cfg["eval_test_samples"]), seed + 1)
    Xtr, Ytr = inputs_of(tr, inputs), tr.targets()
    Xte, Yte = inputs_of(te, inputs), te.targets()
    return {"X": Xtr, "Y": Ytr, "groups": tr.movement,
            "evals": {"train": (Xtr[mtr], Ytr[mtr], tr.movement[mtr]),
                      "test": (Xte[mte], Yte[mte], te.movement[mte])},
            "X_test": Xte, "Y_test": Yte, "groups_test": te.movement}


def final_numbers(model: Network, curve: Curve, train_s: float, d: Mapping[str, Any]
                  ) -> dict[str, Any]:
    """The final row of a trained network (``d`` from :func:`training_data`): the
    curve's last train/test nMSE, the nMSE on the whole test set (overall and per
    joint; RLWPR free-running), RF counts, training time, presentations, n_in (the
    inputs given; an RLWPR's local models also see its ``input_history`` differences)."""
    test_full, test_joint = _evaluate(model, d["X_test"], d["Y_test"], d["groups_test"])
    kept = getattr(model, "recurrence_kept_", None)  # RLWPR: the guard's verdict per output
    extra = {} if kept is None else {"recurrence_kept": [bool(v) for v in kept]}
    return {"train_nmse": curve.train_nmse[-1], "test_nmse": curve.test_nmse[-1],
            "test_nmse_full": test_full, "test_nmse_per_joint": [float(v) for v in test_joint],
            "rfs_per_output": list(model.num_rfs), "rfs_total": int(sum(model.num_rfs)),
            "rfs_mean": float(np.mean(model.num_rfs)), "seconds": train_s,
            "presentations": curve.presentations[-1],
            "n_in": int(getattr(model, "n_in_raw", model.n_in)),  # the inputs it is given
            "input_history": [int(i) for i in getattr(model, "input_history", ())], **extra}


def run_e1(ds: Any, cfg: Mapping[str, Any], seed: int = 0,
           progress: Callable[[str, int, int], Any] | None = None) -> E1Result:
    """Train LWPR (``cfg["lwpr"]``) and RLWPR (``cfg["rlwpr"]``) on the data set ``ds``.

    ``cfg["rlwpr_variants"]`` (name → parameter overrides of RLWPR) adds
    further RLWPR networks trained with the same budget and curves (e.g. the
    global recurrence); they appear in the results under their names.

    ``cfg`` is the ``e1`` section of the configuration (see ``configs/paper.json``);
    ``cfg["rlwpr"]["chunk"]`` is :func:`train_with_curve`'s ``chunk`` (0: whole movements).
    ``progress(name, total, step)`` is a factory for progress callbacks: it is
    called once per network with its name and total, and returns a callable
    taking the number of new presentations (or None).
    """
    P, every = int(cfg["presentations"]), int(cfg["eval_every"])
    curves, final, models = {}, {}, {}
    todo: list[tuple[str, type[Network], str, dict[str, Any]]] = [
        ("LWPR", LWPR, cfg["lwpr"]["inputs"], dict(cfg["lwpr"].get("params", {}))),
        ("RLWPR", RLWPR, cfg["rlwpr"]["inputs"], rlwpr_params(ds.train, cfg["rlwpr"]))]
    for lname, lin in cfg.get("extra_lwpr", {}).items():  # LWPR on other inputs, same settings
        todo.append((lname, LWPR, lin, dict(cfg["lwpr"].get("params", {}))))
    for vname, over in cfg.get("rlwpr_variants", {}).items():
        todo.append((vname, RLWPR, cfg["rlwpr"]["inputs"],
                     {**rlwpr_params(ds.train, cfg["rlwpr"]), **over}))
    for name, cls, inputs, params in todo:
        d = training_data(ds, inputs, cfg, seed)
        model = cls(d["X"].shape[1], d["Y"].shape[1], **params)
        cb = progress(name, P, 0) if progress is not None else None
        curve, secs = train_with_curve(model, d["X"], d["Y"], d["groups"], P, every,
                                       d["evals"], seed=seed, progress=cb,
                                       **_order_of(cfg))
        curves[name], models[name] = curve, model
        final[name] = final_numbers(model, curve, secs, d)
        final[name]["inputs"] = inputs
    res = E1Result(curves, final, models)
    res.table = table1_rows(res, ds, cfg)
    return res


def history_indices(part: Any, inputs: str, fields: str | None) -> list[int]:
    """Columns of ``inputs_of(part, inputs)`` that belong to the fields named in
    ``fields`` (comma-separated, e.g. "qd_d"): RLWPR's ``input_history`` for them
    (``e1.rlwpr.input_history``, docs/algorithm/rlwpr.md §1b); a named field that is not
    among the inputs contributes nothing (``rlwpr train --inputs q_d`` then has none)."""
    if not fields:
        return []
    names = [n.strip() for n in inputs.split(",")]
    want = [f.strip() for f in fields.split(",")]
    out, at = [], 0
    for nm in names:
        w = int(inputs_of(part, nm).shape[1])
        if nm in want:
            out.extend(range(at, at + w))
        at += w
    return out


#: The time span [s] of RLWPR's input history on a data set that states its sample rate:
#: ``history_lag = max(1, round(HISTORY_SPAN_S · rate))``. Chosen by measurement on
#: KUKA (103 Hz), E1 (100 Hz) and four synthetic 1 kHz logs (q̇ logged / estimated, slow
#: / fast paths, trajectory and time splits): the one-step difference (L = 1) was best
#: at 100 Hz, best on average at 1 kHz and tied with L = 3, 10 where q̈ matters, so the
#: span is 0 — one sample at every rate (docs/rlwpr-e1.md §12).
HISTORY_SPAN_S = 0.0


def history_lag(rate_hz: float | None, span_s: float | None = None) -> int:
    """RLWPR's ``history_lag`` for data sampled at ``rate_hz`` [Hz]: the number of
    samples in ``span_s`` seconds (default :data:`HISTORY_SPAN_S`; round half to even),
    at least 1 (1 when the rate is unknown, None). With the default span: 1 at every
    rate."""
    if rate_hz is None:
        return 1
    span = HISTORY_SPAN_S if span_s is None else float(span_s)
    return max(1, round(span * float(rate_hz)))


def rlwpr_params(part: Any, rcfg: Mapping[str, Any], inputs: str | None = None,
                 rate_hz: float | None = None) -> dict[str, Any]:
    """RLWPR's parameters of an ``e1.rlwpr`` section: its ``params`` and, when the section
    names ``input_history`` fields, their columns among the inputs and — unless the
    section's ``params`` give ``history_lag`` — the lag :func:`history_lag` chooses for
    data sampled at ``rate_hz`` (None: unknown, lag 1)."""
    params = dict(rcfg.get("params", {}))
    cols = history_indices(part, inputs or rcfg["inputs"], rcfg.get("input_history"))
    if cols:
        params["input_history"] = cols
        params.setdefault("history_lag", history_lag(rate_hz))
    return params


def _order_of(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """How RLWPR is presented its training data (``e1.rlwpr``: presentation, burn_in, chunk)."""
    r = cfg["rlwpr"]
    return {"chunk": int(r["chunk"]), "presentation": str(r["presentation"]),
            "burn_in": int(r["burn_in"])}


def _range_check(Y_hat: FloatArray, Y_train: FloatArray) -> dict[str, Any]:
    """How far predictions leave the training targets' range: the count of values
    outside twice the range (the range widened by half of it on either side) and
    the largest |prediction| relative to the largest |training target|, per joint."""
    lo, hi = Y_train.min(0), Y_train.max(0)
    half = 0.5 * (hi - lo)
    out = (Y_hat < lo - half) | (Y_hat > hi + half)
    return {"outside_twice_range": int(out.sum()),
            "max_abs_ratio": [float(v) for v in np.abs(Y_hat).max(0) / np.abs(Y_train).max(0)]}


def table1_rows(res: E1Result, ds: Any, cfg: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Table I with every predictor labelled as what it is, all on every test movement.

    *free-running*: what a controller gets — a feed-forward network on the
    desired state, or RLWPR fed its own past output. *series-parallel*: the true
    past torque τ_ff(n−1) is fed in — RLWPR through ``history``, and the two
    echoes that need no learning at all: persistence τ̂(n) = τ_ff(n−1) and linear
    extrapolation 2τ_ff(n−1) − τ_ff(n−2). A series-parallel number is a one-step
    echo of a measured torque, not a model of the torque.
    """
    te, tr = ds.test, ds.train
    Y, g = te.targets(), te.movement
    rows: list[dict[str, Any]] = []
    for name, model in res.models.items():
        f = res.final[name]
        inputs = f.get("inputs", "")
        X = inputs_of(te, inputs)
        row = {"name": name, "inputs": inputs, "evaluation": "free-running",
               "train_nmse": f["train_nmse"], "test_nmse": f["test_nmse_full"],
               "rfs_mean": f["rfs_mean"]}
        if isinstance(model, RLWPR):
            seqs = split_sequences(X, Y, g)
            P = np.concatenate([model.predict_sequence(Xs) for Xs, _ in seqs])
            row.update(_range_check(P, tr.targets()))
            rows.append(row)
            S = np.concatenate([model.predict_sequence(Xs, history=Ys) for Xs, Ys in seqs])
            model.reset()
            rows.append({"name": f"{name}, fed the true τ_ff(n−1)", "inputs": inputs,
                         "evaluation": "series-parallel", "test_nmse": nmse(S, Y)[0],
                         "rfs_mean": f["rfs_mean"]})
        else:
            rows.append(row)
    rows.append({"name": "persistence τ̂(n) = τ_ff(n−1)", "inputs": "true past torque",
                 "evaluation": "series-parallel",
                 "test_nmse": nmse(_prev_rows(Y, g), Y)[0]})
    rows.append({"name": "linear extrapolation 2τ_ff(n−1) − τ_ff(n−2)",
                 "inputs": "true past torque", "evaluation": "series-parallel",
                 "test_nmse": nmse(2 * _prev_rows(Y, g) - _prev_rows(Y, g, 2), Y)[0]})
    return rows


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
    base = rlwpr_params(ds.train, cfg["rlwpr"])
    inputs = cfg["rlwpr"]["inputs"]
    d = training_data(ds, inputs, cfg, seed)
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
                                       d["evals"], seed=seed, progress=cb,
                                       **_order_of(cfg))
        f = final_numbers(model, curve, secs, d)
        rows.append({"name": name, "params": {k: v for k, v in params.items()
                                              if k not in base or base[k] != v},
                     **{k: f[k] for k in ("train_nmse", "test_nmse", "test_nmse_full",
                                          "rfs_mean", "seconds", "presentations")}})
    return rows
