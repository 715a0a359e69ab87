"""Experiment E4: a task where output feedback is the right tool — actuator dynamics.

E1 shows that inverse dynamics is the wrong fit for an output recurrence
(``docs/rlwpr-e1.md``): the torque is a static function of (q, q̇, q̈), and an
all-pole feedback of the model's own output cannot form q̈ from (q, q̇). A
system *with memory of its own output* is the right fit, and a robot has one
in its actuators: the torque a drive delivers follows the command through its
own dynamics. Here every joint of the simulated PUMA 560 gets a first-order lag
(:class:`rlwpr.sim.Plant`, ``actuator_time_constant``)

    T·dτ/dt = τ_cmd − τ,   T = 30 ms on every joint,

30 ms being in the range of a geared DC drive's electrical plus amplifier
dynamics and of a muscle's activation time constant (20-50 ms); at the 100 Hz
sampling of the data the lag is exp(−10/30) = 0.72 per sample, so the delivered
torque of one sample is mostly the previous one. The task: learn the delivered
torque τ(n) from the measured (q, q̇) and the commanded torque τ_cmd(n) along
held-out reaching movements, **free-running** (a model of the drive used in a
controller or a simulator never sees the true delivered torque).

The models, all with the same training budget (epochs over the training movements):

* LWPR (PLS local models, E1's settings) and RFWR (full RLS local models) on
  (q, q̇, τ_cmd) — the feed-forward baselines on the same inputs;
* the same two on (q, q̇, τ_cmd, true τ(n−1)) — series-parallel, the true past
  delivered torque fed in (what no free-running model can use);
* RLWPR on (q, q̇, τ_cmd) with RLS local models, free-running, local and global
  recurrence (and, for reference, fed the true τ(n−1) through ``history``);
* two references without learning: the command itself (τ̂ = τ_cmd: "ideal
  actuators"), and the known lag (τ̂(n) = a·τ̂(n−1) + (1−a)·τ_cmd(n) with the
  true a = exp(−Δt/T)), the physics answer (not exact: the command varies
  within a 10 ms sample).

The relation to learn is linear (τ(n) ≈ a·τ(n−1) + (1−a)·τ_cmd(n) per joint, with
q and q̇ irrelevant), so the measured settings are wide, fixed receptive fields
(``init_D = 0.001``, ``update_D = False``: one linear model per output) with the
full RLS local model; PLS with its two initial projections cannot isolate one
command among 18 correlated inputs (LWPR's rows), and RFWR's distance-metric
learning on 18 inputs diverged in the measurements (docs/rlwpr-e1.md, E4).

Targets (issue 12): RLWPR ≥ 5× better nMSE than the feed-forward learners on the
same inputs, and within 2× of the series-parallel ones.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..lwpr import LWPR, RFWR
from ..recurrent import RLWPR, split_sequences
from .e1 import nmse

__all__ = ["E4Data", "E4Result", "make_lag_data", "run_e4"]

FloatArray = NDArray[np.float64]

_SAMPLE_RATE_HZ = 100.0
_STEP_S = 1e-3


@dataclass
class E4Data:
    """Samples at 100 Hz: measured q, q̇ (N, 6), commanded and delivered torque (N, 6),
    movement id and test flag (N,)."""

    q: FloatArray
    qd: FloatArray
    tau_cmd: FloatArray
    tau: FloatArray
    movement: NDArray[np.int64]
    is_test: NDArray[np.bool_]
    time_constant: float

    def inputs(self, mask: NDArray[np.bool_], true_past: bool = False) -> FloatArray:
        """(q, q̇, τ_cmd) rows of ``mask``; with ``true_past`` also the true τ(n−1)
        (0 at the first sample of every movement, where the previous movement's
        last torque is not that movement's past)."""
        X = np.hstack([self.q, self.qd, self.tau_cmd])
        if true_past:
            prev = np.vstack([self.tau[:1], self.tau[:-1]])
            first = np.r_[True, self.movement[1:] != self.movement[:-1]]
            prev[first] = self.tau[first]  # steady state before a movement starts
            X = np.hstack([X, prev])
        return X[mask]


def make_lag_data(n_samples: int, n_test: int, time_constant: float = 0.03, seed: int = 0,
                  progress: Callable[[int], object] | None = None) -> E4Data:
    """Simulate reaching movements of the PUMA 560 whose actuators lag the command.

    The same controller and movements as E1's data set (PD at 3 Hz bandwidth,
    ζ = 0.7, nominal RNE feed-forward and gravity compensation, 1 kHz RK4, 1-3 s
    minimum-jerk movements), but the plant's delivered torque follows the
    command with time constant ``time_constant`` [s] on every joint.
    """
    from ..datasets import plan_movement_lengths
    from ..robots import puma560
    from ..sim import PDFeedforward, Plant, Trajectory, bandwidth_gains, simulate
    from ..sim.trajectory import reaching_movements

    rng = np.random.default_rng(seed)
    robot = puma560()
    train_len = plan_movement_lengths(rng, n_samples - n_test)
    test_len = plan_movement_lengths(rng, n_test)
    lengths = np.concatenate([train_len, test_len])
    flag = np.r_[np.zeros(len(train_len), dtype=bool), np.ones(len(test_len), dtype=bool)]
    order = rng.permutation(len(lengths))
    lengths, flag = lengths[order], flag[order]
    movements = list(reaching_movements(rng, robot.qn, robot.qlim,
                                        durations=list(lengths / _SAMPLE_RATE_HZ), shrink=0.1))
    kp, kd = bandwidth_gains(robot, 3.0, 0.7)
    controller = PDFeedforward(robot, kp, kd, feedforward=True, gravity_compensation=True,
                               viscous=True, coulomb=False)
    plant = Plant(robot, viscous=True, coulomb=False, gravity=True,
                  actuator_time_constant=time_constant)
    rec = simulate(plant, controller, Trajectory(movements), duration=n_samples / _SAMPLE_RATE_HZ,
                   q0=robot.qn, qd0=np.zeros(robot.n), t0=0.0, dt=_STEP_S, record_every=10,
                   progress=progress)
    movement = np.repeat(np.arange(len(lengths), dtype=np.int64), lengths)
    return E4Data(q=rec.q, qd=rec.qd, tau_cmd=rec.tau_cmd, tau=rec.tau, movement=movement,
                  is_test=np.repeat(flag, lengths), time_constant=float(time_constant))


@dataclass
class E4Result:
    """nMSE on the held-out movements per model (free-running unless labelled
    series-parallel), RFs, training time, and one test movement for the figure."""

    rows: list[dict[str, Any]]
    example: dict[str, Any] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"rows": self.rows, "example": self.example, "config": self.config}

    def nmse_of(self, name: str) -> float:
        for r in self.rows:
            if r["name"] == name:
                return float(r["test_nmse"])
        raise KeyError(name)


LWPR_FF = "LWPR (q, q̇, τ_cmd)"
RFWR_FF = "RFWR (q, q̇, τ_cmd)"
LWPR_SP = "LWPR (q, q̇, τ_cmd, true τ(n−1))"
RFWR_SP = "RFWR (q, q̇, τ_cmd, true τ(n−1))"
RLWPR_LOCAL = "RLWPR (q, q̇, τ_cmd), local recurrence"
RLWPR_GLOBAL = "RLWPR (q, q̇, τ_cmd), global recurrence"
CMD = "τ̂ = τ_cmd (ideal actuators, no learning)"
KNOWN = "known lag filter on τ_cmd (true T, no learning)"


def _find(rows: list[dict[str, Any]], name: str) -> float:
    return next(float(r["test_nmse"]) for r in rows if r["name"] == name)


def _known_lag(d: E4Data, mask: NDArray[np.bool_]) -> FloatArray:
    a = float(np.exp(-1.0 / (_SAMPLE_RATE_HZ * d.time_constant)))
    U, g = d.tau_cmd[mask], d.movement[mask]
    out = np.empty_like(U)
    for i in range(len(U)):
        if i == 0 or g[i] != g[i - 1]:
            out[i] = U[i]
        else:
            out[i] = a * out[i - 1] + (1.0 - a) * U[i]
    return out


def run_e4(cfg: Mapping[str, Any], seed: int = 0,
           progress: Callable[[str], object] | None = None) -> E4Result:
    """Run E4 per ``cfg`` (the ``e4`` section of ``configs/paper.json``, every key
    required: the sizes are the configuration's, not this function's): ``n_samples``,
    ``n_test``, ``time_constant`` [s], ``epochs``, ``params`` (parameters of RFWR and
    RLWPR, whose local model is the full RLS one), ``lwpr_params`` (LWPR's),
    ``example_joint`` (0-based, for the figure)."""
    say = progress if progress is not None else (lambda _msg: None)
    d = make_lag_data(int(cfg["n_samples"]), int(cfg["n_test"]), float(cfg["time_constant"]),
                      seed=seed)
    say("E4 data")
    tr, te = ~d.is_test, d.is_test
    Ytr, Yte = d.tau[tr], d.tau[te]
    gtr, gte = d.movement[tr], d.movement[te]
    epochs = int(cfg["epochs"])
    params = dict(cfg["params"])
    rows: list[dict[str, Any]] = []
    preds: dict[str, FloatArray] = {}

    def row(name: str, kind: str, P: FloatArray, rfs: Any, secs: float) -> None:
        tot, per = nmse(P, Yte)
        preds[name] = P
        rows.append({"name": name, "evaluation": kind, "test_nmse": tot,
                     "test_nmse_per_joint": [float(v) for v in per], "rfs": rfs,
                     "seconds": secs, "max_abs_pred": float(np.abs(P).max())})

    row(CMD, "free-running", d.tau_cmd[te], None, 0.0)
    row(KNOWN, "free-running", _known_lag(d, te), None, 0.0)
    lw_params = dict(cfg["lwpr_params"])
    for name, cls, kw, sp in ((LWPR_FF, LWPR, lw_params, False), (LWPR_SP, LWPR, lw_params, True),
                              (RFWR_FF, RFWR, params, False), (RFWR_SP, RFWR, params, True)):
        X = d.inputs(tr, sp)
        t = time.perf_counter()
        m = cls(X.shape[1], 6, **kw).fit(X, Ytr, epochs=epochs, seed=seed)
        secs = time.perf_counter() - t
        row(name, "series-parallel" if sp else "free-running", m.predict(d.inputs(te, sp)),
            m.num_rfs, secs)
        say(name)
    for name, rec in ((RLWPR_LOCAL, "local"), (RLWPR_GLOBAL, "global")):
        t = time.perf_counter()
        r = RLWPR(18, 6, **{**params, "local_model": "rls", "recurrence": rec}).fit(
            split_sequences(d.inputs(tr), Ytr, gtr), epochs=epochs, seed=seed)
        # the guard judged as this network is used: each movement from the command at its start
        r.guard_recurrence([(X, Y, X[0, 12:18]) for X, Y in
                            split_sequences(d.inputs(tr), Ytr, gtr)])
        secs = time.perf_counter() - t
        seqs = split_sequences(d.inputs(te), Yte, gte)
        P = np.concatenate([r.predict_sequence(X, y_prev=X[0, 12:18]) for X, _ in seqs])
        row(name, "free-running", P, r.num_rfs, secs)
        if rec == "local":
            PS = np.concatenate([r.predict_sequence(X, y_prev=X[0, 12:18], history=Y)
                                 for X, Y in seqs])
            row(name + ", fed the true τ(n−1)", "series-parallel", PS, r.num_rfs, secs)
            rfs = r.receptive_fields(int(cfg["example_joint"]))
            beta_example = rfs["beta_rec_effective"][:, 0].tolist()
        say(name)
    ff_best = min(_find(rows, LWPR_FF), _find(rows, RFWR_FF))
    sp_best = min(_find(rows, LWPR_SP), _find(rows, RFWR_SP))
    rl = _find(rows, RLWPR_LOCAL)
    targets = {"rlwpr": rl, "best_feedforward_same_inputs": ff_best,
               "best_series_parallel": sp_best,
               "gain_over_feedforward": ff_best / rl, "ratio_to_series_parallel": rl / sp_best,
               "target_gain": 5.0, "target_ratio": 2.0,
               "met_gain": bool(ff_best / rl >= 5.0), "met_ratio": bool(rl / sp_best <= 2.0),
               "beta_rec_example_joint": beta_example}
    # one held-out movement for the figure: where the lag matters most on that joint
    j = int(cfg["example_joint"])
    ids = np.unique(gte)
    lag_err = [float(np.abs(Yte[gte == i, j] - d.tau_cmd[te][gte == i, j]).mean()) for i in ids]
    sel = gte == ids[int(np.argmax(lag_err))]
    example = {"joint": j, "t": (np.arange(int(sel.sum())) / _SAMPLE_RATE_HZ).tolist(),
               "tau": Yte[sel, j].tolist(), "tau_cmd": d.tau_cmd[te][sel, j].tolist(),
               **{n: preds[n][sel, j].tolist() for n in (RFWR_FF, RLWPR_LOCAL, RFWR_SP)}}
    conf = {"targets": targets, "n_samples": int(cfg["n_samples"]), "n_test": int(cfg["n_test"]),
            "time_constant": float(cfg["time_constant"]), "epochs": epochs, "params": params,
            "lwpr_params": lw_params,
            "n_train_movements": len(np.unique(gtr)),
            "n_test_movements": len(ids),
            "lag_per_sample": float(np.exp(-1.0 / (_SAMPLE_RATE_HZ * d.time_constant)))}
    return E4Result(rows, example, conf)


#: File name of E4's figure in the report folder.
FIGURE = "e4_actuator_lag.png"


def plot_e4(r: E4Result, path: str) -> str:
    """Left: the delivered torque of one held-out movement and the free-running
    predictions; right: test nMSE of every model (log scale), free-running and
    series-parallel told apart."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    ex = r.example
    fig = plt.figure(figsize=(14, 6.4), constrained_layout=True)
    gs = fig.add_gridspec(2, 2, width_ratios=[1, 1.25], height_ratios=[1.4, 1])
    a1, a3, a2 = fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[1, 0]), fig.add_subplot(gs[:, 1])
    t = np.asarray(ex["t"])
    tau = np.asarray(ex["tau"])
    a1.plot(t, ex["tau_cmd"], color="0.6", lw=1, ls="--", label="command τ_cmd (input)")
    a1.plot(t, tau, "k", lw=1.6, label="delivered τ (target)")
    a3.plot(t, np.asarray(ex["tau_cmd"]) - tau, color="0.6", lw=1, ls="--")
    for name, col in ((RFWR_FF, "tab:blue"), (RLWPR_LOCAL, "tab:red"),
                      (RFWR_SP, "tab:green")):
        a1.plot(t, ex[name], color=col, lw=1, label=name)
        a3.plot(t, np.asarray(ex[name]) - tau, color=col, lw=1)
    a1.set_ylabel(f"τ{ex['joint'] + 1} [N m]")
    a1.set_title(f"E4: held-out movement, joint {ex['joint'] + 1}, lag T = "
                 f"{1000 * r.config['time_constant']:.0f} ms", fontsize=10)
    a3.set(xlabel="t [s]", ylabel="prediction − τ [N m]")
    a3.axhline(0.0, color="k", lw=0.5)
    a1.tick_params(labelbottom=False)
    a1.grid(alpha=0.3)
    a3.grid(alpha=0.3)
    names = [row["name"] for row in r.rows]
    vals = [row["test_nmse"] for row in r.rows]
    kinds = {"series-parallel (true τ(n−1) fed in)": "tab:green",
             "RLWPR, free-running": "tab:red",
             "feed-forward learner, free-running": "tab:blue",
             "no learning (τ_cmd, or the known lag filter)": "0.6"}
    cols = [kinds["series-parallel (true τ(n−1) fed in)"] if row["evaluation"] ==
            "series-parallel" else
            (kinds["no learning (τ_cmd, or the known lag filter)"] if "no learning" in row["name"]
             else (kinds["RLWPR, free-running"] if row["name"].startswith("RLWPR") else
                   kinds["feed-forward learner, free-running"])) for row in r.rows]
    y = np.arange(len(names))
    a2.barh(y, vals, color=cols)
    a2.set_yticks(y, [f"{n} [{row['evaluation']}]" for n, row in zip(names, r.rows, strict=True)],
                  fontsize=8)
    a2.invert_yaxis()
    a2.set_xscale("log")
    a2.set_xlabel("test nMSE (mean over 6 joints, log)")
    a2.set_title("all held-out movements", fontsize=10)
    a2.set_axisbelow(True)
    a2.grid(axis="x", which="major", alpha=0.3)
    used = [k for k, c in kinds.items() if c in cols]
    # both legends below the panels: none covers a curve or a bar
    h, lab = a1.get_legend_handles_labels()
    fig.legend(h, lab, fontsize=8, loc="outside lower left", ncols=2,
               title="left: the movement's curves", title_fontsize=8)
    fig.legend(handles=[Patch(color=kinds[k], label=k) for k in used], fontsize=8,
               loc="outside lower right", ncols=2, title="right: bar colours",
               title_fontsize=8)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
