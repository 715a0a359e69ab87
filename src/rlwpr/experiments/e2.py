"""Experiment E2: the cost of prediction and update of the 6-output model (Table II).

The paper (2008 hardware, C and C++) reports per call: RNE 0.037 s; RLWPR
predict 0.010 s / update 0.020 s; RLWPR with neighbour vectors 0.0006 s /
0.001 s. Here everything is measured in one run on one machine:

* RNE — the recursive Newton-Euler inverse dynamics of the PUMA 560 through
  Pinocchio (``pinocchio.rnea`` on preallocated data, and the public
  ``Robot.inverse_dynamics`` with its validation), and the Robotics Toolbox's
  ``Puma560().rne`` (its C extension) if it is installed;
* RLWPR with the full scan and with neighbour search (``set_lookup``) on the
  12 inputs (q_d, q̇_d), LWPR on the 18 inputs (q_d, q̇_d, q̈_d);
* every learner call from Python, one sample at a time, on test trajectories
  in time order (temporal coherence is what neighbour search exploits);
  updates run on copies of the models, with the samples' own targets;
* medians over rounds of many calls; ratios against Pinocchio's RNE.

:func:`scaling` shows how the speed-up of neighbour search grows with the
number of RFs (models with about 100, 400 and 1,600 RFs per output).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..lwpr import LWPR
from ..network import Network
from ..recurrent import RLWPR

#: Table II of the paper: (predict s, update s)
PAPER_TABLE2 = {"RNE": (0.037, 0.037), "RLWPR": (0.010, 0.020), "RLWPR-NV": (0.0006, 0.001)}


@dataclass
class E2Row:
    name: str
    predict_us: float
    update_us: float | None
    rfs_per_output: list[int] | None = None
    note: str = ""


@dataclass
class E2Result:
    rows: list[E2Row] = field(default_factory=list)
    scaling: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"rows": [r.__dict__ for r in self.rows], "scaling": self.scaling,
                "paper": PAPER_TABLE2}


def median_us(fn: Callable[..., Any], args: Sequence[tuple], rounds: int = 3) -> float:
    """Median over ``rounds`` of the mean time per call of ``fn(*a)`` for a in args [µs]."""
    out = []
    for _ in range(rounds):
        t = time.perf_counter()
        for a in args:
            fn(*a)
        out.append((time.perf_counter() - t) / len(args) * 1e6)
    return float(np.median(out))


def _learner_times(model: Network, X: np.ndarray, Y: np.ndarray, rounds: int,
                   starts: Sequence[int]) -> tuple[float, float]:
    """(µs per predict, µs per update) along the rows of X in order."""
    xs = [(np.ascontiguousarray(x),) for x in X]
    recurrent = isinstance(model, RLWPR)
    work = copy.deepcopy(model)
    if recurrent:
        def pred(x: np.ndarray) -> Any:
            return work.predict_one(x)
    else:
        pred = work.predict
    p_times, u_times = [], []
    for _ in range(rounds):
        if recurrent:
            work.reset()
        p_times.append(median_us(pred, xs, 1))
    upd = copy.deepcopy(model)
    pairs = [(np.ascontiguousarray(x), np.ascontiguousarray(y)) for x, y in zip(X, Y,
                                                                              strict=True)]
    for r in range(rounds):
        if recurrent:
            upd.reset()
        u_times.append(median_us(upd.update, pairs[starts[r % len(starts)]:], 1))
    return float(np.median(p_times)), float(np.median(u_times))


def rne_rows(robot: Any, Q: np.ndarray, Qd: np.ndarray, Qdd: np.ndarray, rounds: int
             ) -> list[E2Row]:
    """RNE timings: raw Pinocchio, the public Robot API, and the Robotics Toolbox (if any)."""
    import pinocchio as pin

    rows = []
    model = robot.model if hasattr(robot, "model") else robot.pin_model
    data = model.createData()
    args = [(model, data, np.ascontiguousarray(q), np.ascontiguousarray(qd),
             np.ascontiguousarray(qdd)) for q, qd, qdd in zip(Q, Qd, Qdd, strict=True)]
    t = median_us(pin.rnea, args, rounds)
    rows.append(E2Row("RNE (Pinocchio rnea)", t, t, note="C++ via Python, preallocated data"))
    args2 = [(q, qd, qdd) for q, qd, qdd in zip(Q, Qd, Qdd, strict=True)]
    t2 = median_us(robot.inverse_dynamics, args2, rounds)
    rows.append(E2Row("RNE (rlwpr Robot.inverse_dynamics)", t2, t2,
                      note="with validation and friction terms"))
    try:
        import roboticstoolbox as rtb

        p560 = rtb.models.DH.Puma560()
        t3 = median_us(p560.rne, args2[: max(len(args2) // 4, 50)], rounds)
        rows.append(E2Row("RNE (Robotics Toolbox Puma560.rne)", t3, t3, note="its C extension"))
    except ImportError as exc:
        from .peers import missing_text

        rows.append(E2Row("RNE (Robotics Toolbox)", float("nan"), None,
                          note=f"not measured: {missing_text(exc.name)}"))
    except Exception as exc:
        rows.append(E2Row("RNE (Robotics Toolbox)", float("nan"), None,
                          note=f"not measured: {type(exc).__name__}: {str(exc)[:100]}"))
    return rows


def run_e2(rlwpr: RLWPR, lwpr: LWPR | None, X12: np.ndarray, X18: np.ndarray | None,
           Y: np.ndarray, robot: Any = None, rounds: int = 5,
           q_slices: tuple[slice, slice, slice] | None = None) -> E2Result:
    """Time the models along the trajectory rows X12 (and X18 for LWPR), targets Y.

    ``robot`` (optional) adds the RNE rows, computed on the same states
    (X18 = [q, q̇, q̈] when given, else X12 with zero acceleration).
    """
    res = E2Result()
    if robot is not None:
        S = X18 if X18 is not None else np.hstack([X12, np.zeros((len(X12), 6))])
        res.rows += rne_rows(robot, S[:, :6], S[:, 6:12], S[:, 12:18], rounds)
    starts = [0, len(X12) // 3, 2 * len(X12) // 3]
    full = copy.deepcopy(rlwpr)
    full.set_lookup("full")
    p, u = _learner_times(full, X12, Y, rounds, starts)
    res.rows.append(E2Row("RLWPR (full scan)", p, u, full.num_rfs))
    nv = copy.deepcopy(rlwpr)
    nv.set_lookup("neighbours")
    p, u = _learner_times(nv, X12, Y, rounds, starts)
    res.rows.append(E2Row("RLWPR-NV (neighbour search)", p, u, nv.num_rfs))
    if lwpr is not None and X18 is not None:
        lw = copy.deepcopy(lwpr)
        lw.set_lookup("full")
        p, u = _learner_times(lw, X18, Y, rounds, starts)
        res.rows.append(E2Row(f"LWPR, {X18.shape[1]} inputs (full scan)", p, u, lw.num_rfs))
        lw.set_lookup("neighbours")
        p, u = _learner_times(lw, X18, Y, rounds, starts)
        res.rows.append(E2Row(f"LWPR-NV, {X18.shape[1]} inputs", p, u, lw.num_rfs))
    return res


def semiparametric_rows(model: Any, X: np.ndarray, Y: np.ndarray, rounds: int = 5
                        ) -> list[E2Row]:
    """Timings of a :class:`rlwpr.SemiparametricDynamics` along the rows X = (q, q̇, q̈)
    in order, targets Y: predict and update from Python (the update continues learning on
    ``model`` itself), and the rigid-body regressor alone (Pinocchio's
    ``computeJointTorqueRegressor`` on preallocated data, the physics' fixed cost)."""
    import pinocchio as pin

    xs = [(np.ascontiguousarray(x),) for x in X]
    pairs = [(np.ascontiguousarray(x), np.ascontiguousarray(y))
             for x, y in zip(X, Y, strict=True)]
    p = median_us(model.predict, xs, rounds)
    u = median_us(model.update, pairs, rounds)
    model.reset()
    n = model.n
    pm = pin.Model(model._pin)
    data = pm.createData()
    args = [(pm, data, x[:n].copy(), x[n:2 * n].copy(), x[2 * n:].copy()) for (x,) in xs]
    t = median_us(pin.computeJointTorqueRegressor, args, rounds)
    res = model.params["residual"]
    rfs = model.num_rfs if any(model.num_rfs) else None
    return [E2Row(f"Semiparametric (regressor + joint basis + {res})", p, u, rfs,
                  note=f"{model.n_params} parameters"),
            E2Row("Semiparametric: its regressor alone (Pinocchio)", t, None,
                  note="computeJointTorqueRegressor, preallocated data")]


def scaling(sequences: Sequence[tuple[np.ndarray, np.ndarray]], X_eval: np.ndarray,
            Y_eval: np.ndarray, init_Ds: Sequence[float] = (0.15, 0.5, 2.0),
            rounds: int = 3, seed: int = 0) -> list[dict[str, Any]]:
    """Speed-up of neighbour search against the number of RFs per output.

    Trains one RLWPR per init_D (narrower RFs, more of them: about 100, 400 and
    1,600 per output for the PUMA data and the defaults), then times full scan
    and neighbour search along X_eval.
    """
    out = []
    X0 = np.concatenate([s[0] for s in sequences])
    Y0 = np.concatenate([s[1] for s in sequences])
    for D in init_Ds:
        m = RLWPR(X0.shape[1], Y0.shape[1], init_D=float(D), w_gen=0.2,
                  norm_in=X0.std(0), norm_out=Y0.std(0))
        m.fit(sequences, epochs=1, seed=seed)
        row: dict[str, Any] = {"init_D": float(D), "rfs_per_output": m.num_rfs,
                               "mean_rfs": float(np.mean(m.num_rfs))}
        for lookup in ("full", "neighbours"):
            mm = copy.deepcopy(m)
            mm.set_lookup(lookup)
            p, u = _learner_times(mm, X_eval, Y_eval, rounds, [0])
            row[f"{lookup}_predict_us"], row[f"{lookup}_update_us"] = p, u
        row["speedup_predict"] = row["full_predict_us"] / row["neighbours_predict_us"]
        row["speedup_update"] = row["full_update_us"] / row["neighbours_update_us"]
        out.append(row)
    return out


def table2_markdown(res: E2Result) -> str:
    """Table II beside the paper's, with ratios against Pinocchio's RNE."""
    rne = next((r.predict_us for r in res.rows if r.name.startswith("RNE (Pinocchio")), None)
    lines = ["| method | predict [µs] | update [µs] | predict / RNE | RFs per output | "
             "paper predict [s] | paper update [s] | paper predict / RNE |",
             "|---|---|---|---|---|---|---|---|"]
    missing = [r for r in res.rows if not np.isfinite(r.predict_us)]
    for r in res.rows:
        if not np.isfinite(r.predict_us):
            continue
        key = ("RNE" if r.name.startswith("RNE") else "RLWPR-NV" if r.name.startswith("RLWPR-NV")
               else "RLWPR" if r.name.startswith("RLWPR") else None)
        pp, pu = PAPER_TABLE2.get(key, (None, None)) if key else (None, None)
        ratio = f"{r.predict_us / rne:.3g}" if rne and np.isfinite(r.predict_us) else "—"
        pratio = f"{pp / PAPER_TABLE2['RNE'][0]:.3g}" if pp else "—"
        upd = f"{r.update_us:.1f}" if r.update_us is not None else "—"
        lines.append(f"| {r.name} | {r.predict_us:.1f} | {upd} | {ratio} | "
                     f"{r.rfs_per_output or '—'} | {pp if pp else '—'} | {pu if pu else '—'} | "
                     f"{pratio} |")
    if missing:
        lines += ["", "Not measured in this run: " + "; ".join(
            f"{r.name} — {r.note.removeprefix('not measured: ')}" for r in missing) + "."]
    if res.scaling:
        lines += ["", "| init_D | RFs per output (mean) | full predict [µs] | NV predict "
                  "[µs] | speed-up | full update [µs] | NV update [µs] | speed-up |",
                  "|---|---|---|---|---|---|---|---|"]
        for s in res.scaling:
            lines.append(f"| {s['init_D']} | {s['rfs_per_output']} ({s['mean_rfs']:.0f}) | "
                         f"{s['full_predict_us']:.1f} | {s['neighbours_predict_us']:.1f} | "
                         f"{s['speedup_predict']:.2f}× | {s['full_update_us']:.1f} | "
                         f"{s['neighbours_update_us']:.1f} | {s['speedup_update']:.2f}× |")
    return "\n".join(lines)
