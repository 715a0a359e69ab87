"""The report of ``rlwpr reproduce``: PNG figures and ``report.md``.

:func:`figures` draws Fig. 3 (E1 learning curves), Figs. 4-5 (E3, through
:func:`rlwpr.experiments.e3.plot_e3`), the arm's reaching movements (desired
against measured joint trajectories and the end-effector path) and the
learned feed-forward torques on a test movement. :func:`write_markdown`
writes the tables with the paper's numbers beside ours and their ratio, and
says in a sentence where we do not reach the paper.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from .e1 import PAPER_TABLE1

__all__ = ["figures", "write_markdown"]

FIGURES = {
    "fig3": "fig3_e1_learning_curves.png",
    "fig45": "fig4_5_e3_adaptation.png",
    "arm": "arm_reaching_tracking.png",
    "torque": "e1_torque_prediction.png",
}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_curves(r1: Any, path: str) -> str:
    """Fig. 3: nMSE against presentations for LWPR and RLWPR, train and test (log scale)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    palette = iter(["tab:green", "tab:purple", "tab:brown", "tab:olive"])
    colours = {"LWPR": "tab:blue", "RLWPR": "tab:red"}
    for name, c in r1.curves.items():
        col = colours.get(name) or next(palette, None)
        n_in = r1.final[name]["n_in"]
        ax.plot(c.presentations, c.train_nmse, "o--", ms=3, color=col,
                label=f"{name} ({n_in} inputs), train")
        ax.plot(c.presentations, c.test_nmse, "s-", ms=3, color=col,
                label=f"{name} ({n_in} inputs), test")
        p = PAPER_TABLE1.get(name)
        if p:  # the paper's final test value, for LWPR and (main) RLWPR only
            ax.axhline(p["test_nmse"], color=col, lw=0.8, ls=":",
                       label=f"{name} paper test {p['test_nmse']}")
    ax.set(xlabel="training presentations", ylabel="nMSE (mean over the 6 joints)",
           yscale="log", title="E1: off-line learning of the PUMA 560 feed-forward torque")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_arm(ds: Any, path: str, n_movements: int = 4) -> str:
    """Desired vs measured joint trajectories of the first movements and the end-effector path."""
    from ..robots import puma560

    plt = _plt()
    sel = np.isin(ds.movement, np.unique(ds.movement)[:n_movements])
    t, q, q_d = ds.t[sel], ds.q[sel], ds.q_d[sel]
    fig = plt.figure(figsize=(10, 5.2), constrained_layout=True)
    gs = fig.add_gridspec(3, 3)
    for j in range(6):
        ax = fig.add_subplot(gs[j % 3, j // 3])
        ax.plot(t, q_d[:, j], "k--", lw=1, label="desired $q_d$")
        ax.plot(t, q[:, j], "tab:red", lw=1, label="measured $q$")
        ax.set_ylabel(f"$q_{j + 1}$ [rad]", fontsize=8)
        ax.tick_params(labelsize=7)
        if j % 3 == 2:
            ax.set_xlabel("t [s]", fontsize=8)
        if j == 0:
            ax.legend(fontsize=7)
    ax3 = fig.add_subplot(gs[:, 2], projection="3d")
    robot = puma560()
    for arr, style, lab in ((q_d, "k--", "desired"), (q, "tab:red", "measured")):
        p = robot.fkine(arr)[:, :3, 3]
        ax3.plot(p[:, 0], p[:, 1], p[:, 2], style, lw=1, label=lab)
    ax3.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title="end-effector path")
    ax3.legend(fontsize=7)
    fig.suptitle(f"PUMA 560 reaching movements (first {n_movements} of the data set), "
                 "tracked at 1 kHz by PD + gravity + RNE feed-forward", fontsize=9)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def plot_torques(r1: Any, ds: Any, path: str) -> str:
    """Target feed-forward torque and both networks' predictions on one test movement."""
    plt = _plt()
    te = ds.test
    mv = te.movement == np.unique(te.movement)[0]
    Y = te.targets()[mv]
    preds = {}
    for name, model in r1.models.items():
        X = te.inputs("q_d,qd_d,qdd_d" if model.n_in == 18 else "q_d,qd_d")[mv]
        if hasattr(model, "predict_sequence"):
            preds[f"{name} (q, q̇), free-running"] = model.predict_sequence(X)
            model.reset()
        else:
            preds[f"{name} (q, q̇, q̈)"] = model.predict(X)
    t = te.t[mv] - te.t[mv][0]
    fig, axes = plt.subplots(2, 3, figsize=(10, 4.6), sharex=True, constrained_layout=True)
    for j, ax in enumerate(axes.ravel()):
        ax.plot(t, Y[:, j], "k", lw=1.2, label="target $\\tau_{FF}$")
        for (lab, Yp), col in zip(preds.items(), ("tab:blue", "tab:red", "tab:green",
                                                   "tab:purple", "tab:brown"), strict=False):
            ax.plot(t, Yp[:, j], color=col, lw=1, label=lab)
        ax.set_ylabel(f"τ{j + 1} [N m]", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]", fontsize=8)
    fig.suptitle("E1: feed-forward torque on a test movement", fontsize=9)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def figures(out: str, r1: Any, r3: Any, ds: Any) -> dict[str, str]:
    """Draw every figure into ``out``; returns {key: file name}."""
    from .e3 import plot_e3

    plot_curves(r1, os.path.join(out, FIGURES["fig3"]))
    plot_e3(r3, os.path.join(out, FIGURES["fig45"]))
    plot_arm(ds, os.path.join(out, FIGURES["arm"]))
    plot_torques(r1, ds, os.path.join(out, FIGURES["torque"]))
    return dict(FIGURES)


def _f(x: Any, fmt: str = ".4f") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return format(x, fmt)


def _ratio(ours: float, paper: float | None) -> str:
    if not paper or not math.isfinite(ours):
        return "—"
    return f"{ours / paper:.3g}×"


def _e1_section(res: Mapping[str, Any]) -> list[str]:
    e1 = res["e1"]
    fin = e1["final"]
    P = fin["LWPR"]["presentations"]
    lines = ["## E1 — off-line learning (Table I, Fig. 3)", "",
             f"{res['dataset']['n_train']} training / {res['dataset']['n_test']} test samples "
             f"(split by whole movements), {P} presentations per network; nMSE = MSE / variance "
             "of the target per joint, averaged over the 6 joints; train and test nMSE "
             "measured on subsets of whole movements (RLWPR free-running from a reset state). "
             "Ratio = ours / paper.", "",
             "| network | inputs | train nMSE | paper | ratio | test nMSE | paper | ratio | "
             "RFs per output (mean) | paper RFs | training time [s] | paper time [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name in fin:
        f = fin[name]
        p = PAPER_TABLE1.get(name, PAPER_TABLE1["RLWPR"] if f["n_in"] == 12 else
                             PAPER_TABLE1["LWPR"])
        lines.append(
            f"| {name} | {f['n_in']} | {_f(f['train_nmse'])} | {p['train_nmse']} | "
            f"{_ratio(f['train_nmse'], p['train_nmse'])} | {_f(f['test_nmse'])} | "
            f"{p['test_nmse']} | {_ratio(f['test_nmse'], p['test_nmse'])} | "
            f"{f['rfs_per_output']} ({f['rfs_mean']:.0f}) | {p['rfs']:.0f} | "
            f"{f['seconds']:.1f} | {p['seconds']:.0f} |")
    lines.append("")
    lw, rl = fin["LWPR"]["test_nmse"], fin["RLWPR"]["test_nmse"]
    notes = []
    for name in ("LWPR", "RLWPR"):
        ours, paper = fin[name]["test_nmse"], PAPER_TABLE1[name]["test_nmse"]
        if ours > paper:
            notes.append(f"{name}'s test nMSE ({ours:.4f}) is {ours / paper:.1f}× the paper's "
                         f"({paper})")
    if notes:
        lines.append("**Where we do not reach the paper:** " + "; ".join(notes) + ".")
    if rl > lw:
        lines.append(
            f"The paper's central claim of E1 — RLWPR on (q, q̇) beats LWPR on (q, q̇, q̈) — "
            f"is **not** reproduced: our RLWPR's free-running test nMSE ({rl:.4f}) is "
            f"{rl / lw:.1f}× LWPR's ({lw:.4f}). Our reading: feeding back the network's own "
            "past torque does not recover q̈ in free-running prediction (the torque increment "
            "between samples depends on the jerk, which (q, q̇) do not determine); see the "
            "ablation below and `benchmarks/rlwpr_ablation.py`.")
    else:
        lines.append(f"As in the paper, RLWPR on 12 inputs reaches a lower test nMSE "
                     f"({rl:.4f}) than LWPR on 18 ({lw:.4f}).")
    others = [n for n in fin if n not in ("LWPR", "RLWPR")]
    for n in others:
        lines.append(f"{n}: test nMSE {fin[n]['test_nmse']:.4f} "
                     f"({fin[n]['test_nmse'] / lw:.1f}× LWPR's).")
    for n in fin:
        if n == "LWPR":
            continue
        te_c = e1["curves"][n]["test_nmse"]
        if max(te_c) > 5 * min(te_c):
            worst = int(np.argmax(fin[n]["test_nmse_per_joint"]))
            lines.append(
                f"{n}'s free-running test nMSE is erratic along training (between "
                f"{min(te_c):.3g} and {max(te_c):.3g} at the curve points): single movements "
                f"diverge when the fed-back output drifts (worst joint at the end: "
                f"{worst + 1}, nMSE {fin[n]['test_nmse_per_joint'][worst]:.3g}).")
    lines.append("")
    lines.append(f"![Fig. 3]({res['figures']['fig3']})")
    lines.append("")
    lines.append(f"![torques]({res['figures']['torque']})")
    lines.append("")
    if e1.get("ablation"):
        lines += ["### RLWPR ablation", "",
                  f"Each model trained for {e1['ablation'][0]['presentations']} presentations "
                  "(shorter than the main run), same data and seed.", "",
                  "| model | changed parameters | train nMSE | test nMSE (subset) | "
                  "test nMSE (all test movements) | RFs per output (mean) | time [s] |",
                  "|---|---|---|---|---|---|---|"]
        for r in e1["ablation"]:
            ch = ", ".join(f"{k}={v}" for k, v in r["params"].items()) or "—"
            lines.append(f"| {r['name']} | {ch} | {_f(r['train_nmse'])} | "
                         f"{_f(r['test_nmse'])} | {_f(r['test_nmse_full'])} | "
                         f"{r['rfs_mean']:.0f} | {r['seconds']:.1f} |")
        lines.append("")
    return lines


def _e3_section(res: Mapping[str, Any]) -> list[str]:
    e3 = res["e3"]
    R = len(e3["payload_mass"])
    k = min(10, R)
    lines = ["## E3 — adaptation to unmodelled dynamics (Figs. 4-5)", "",
             f"One reaching movement repeated {R} times (paper: 50); at every repetition a new "
             f"payload U{tuple(e3['config']['payload_mass_range'])} kg and friction scale "
             f"U{tuple(e3['config']['friction_scale_range'])}, unknown to the nominal model. "
             f"Off-line network: {'E1' if e3['network'] == 'E1' else 'E3'}'s RLWPR"
             + (f" (E1's network failed: {res['e3_fallback']})" if res.get("e3_fallback")
                else "") + ". nMSE of joint tracking (q against q_d).", "",
             f"| run | nMSE rep {R} | paper rep 50 | ratio | nMSE mean last {k} | nMSE rep 1 | "
             f"effort [N m] | FF share |", "|---|---|---|---|---|---|---|---|"]
    s = e3["summary"]
    for run, d in s.items():
        lines.append(f"| {run} | {_f(d['nmse_final'], '.3e')} | {d['paper_nmse_rep50']} | "
                     f"{_ratio(d['nmse_final'], d['paper_nmse_rep50'])} | "
                     f"{_f(d[f'nmse_last{k}'], '.3e')} | {_f(d['nmse_first'], '.3e')} | "
                     f"{d[f'effort_last{k}']:.1f} | {d[f'ff_share_last{k}']:.2f} |")
    lines.append("")
    fin = {r: d["nmse_final"] for r, d in s.items()}
    if all(r in fin for r in ("RNE", "RLWPR_OFF", "RLWPR_FEL")):
        order = sorted(fin, key=fin.get)  # type: ignore[arg-type]
        if order[0] == "RLWPR_FEL":
            lines.append(f"As in the paper, RLWPR_FEL tracks best after {R} repetitions "
                         f"({fin['RLWPR_FEL']:.3e} against RLWPR_OFF {fin['RLWPR_OFF']:.3e} "
                         f"and RNE {fin['RNE']:.3e}).")
        else:
            lines.append(f"**Not as in the paper:** after {R} repetitions the best run is "
                         f"{order[0]} ({fin[order[0]]:.3e}); RLWPR_FEL reaches "
                         f"{fin['RLWPR_FEL']:.3e}.")
        k0 = max(1, min(10, R // 5))
        early = {r: float(np.mean(e3["nmse"][r][:k0])) for r in fin}
        if early["RLWPR_FEL"] > min(early["RNE"], early["RLWPR_OFF"]):
            lines.append(f"As in the paper, RLWPR_FEL is worse than another run over the first "
                         f"{k0} repetitions (mean {early['RLWPR_FEL']:.3e} against RNE "
                         f"{early['RNE']:.3e}, RLWPR_OFF {early['RLWPR_OFF']:.3e}).")
        else:
            lines.append(f"Unlike the paper (FEL worse for the first ~10 repetitions), "
                         f"RLWPR_FEL is already the best over the first {k0} repetitions "
                         f"(mean {early['RLWPR_FEL']:.3e} against RNE {early['RNE']:.3e}, "
                         f"RLWPR_OFF {early['RLWPR_OFF']:.3e}).")
        lines.append("Our absolute nMSE values are not comparable one-to-one with the paper's "
                     "(different controller gains, disturbance and movement, which the paper "
                     "does not specify); the ordering and the trend are what we compare.")
        if fin["RLWPR_OFF"] > fin["RNE"]:
            lines.append(f"RLWPR_OFF ({fin['RLWPR_OFF']:.3e}) tracks worse than RNE of the "
                         f"nominal model ({fin['RNE']:.3e}) here; in the paper the two are "
                         "close (0.1596 vs 0.1667).")
    lines += ["", f"![Figs. 4-5]({res['figures']['fig45']})", ""]
    return lines


def write_markdown(path: str, res: Mapping[str, Any], r2: Any) -> str:
    """Write ``report.md`` from the results dictionary and the E2 result."""
    from .e2 import table2_markdown

    sec = res["seconds"]
    m = res["machine"]
    lines = [f"# RLWPR paper reproduction ({res['mode']} run)", "",
             f"rlwpr {res['rlwpr_version']}, seed {res['seed']}, Python {m['python']} on "
             f"{m['platform']} ({m['cpus']} CPUs). Wall time {sec['total']:.0f} s "
             f"(data set {sec['dataset']:.0f} s, E1 {sec['e1']:.0f} s, E2 {sec['e2']:.0f} s, "
             f"E3 {sec['e3']:.0f} s). Every number is in `results.json`; the configuration "
             f"(config_version {res['config']['config_version']}) is repeated there.", ""]
    if res["mode"] == "quick":
        lines += ["**Quick mode:** reduced data set, presentations and repetitions — a smoke "
                  "test of the pipeline; its numbers are not the paper's setting. Run "
                  "`rlwpr reproduce` (without `--quick`) for the full experiments.", ""]
    lines += _e1_section(res)
    lines += ["## E2 — cost of prediction and update (Table II)", "",
              "Per call, one sample at a time from Python, along test trajectories; medians "
              "over rounds. The paper's times are seconds on 2008 hardware (C/C++), ours are "
              "microseconds: compare the ratios to RNE.", "", table2_markdown(r2), ""]
    rows = {r.name: r for r in r2.rows}
    rne = rows.get("RNE (Pinocchio rnea)")
    full = rows.get("RLWPR (full scan)")
    nv = rows.get("RLWPR-NV (neighbour search)")
    if rne and full and nv:
        lines.append(
            f"Paper: RLWPR predicts in 0.27× the time of RNE and RLWPR-NV in 0.016×. Ours: "
            f"{full.predict_us / rne.predict_us:.2g}× and {nv.predict_us / rne.predict_us:.2g}×"
            f"; neighbour search speeds prediction up by {full.predict_us / nv.predict_us:.3g}× "
            f"and update by {full.update_us / nv.update_us:.3g}× against the full scan (paper: "
            "17× and 20×; below 1 means it is slower). Pinocchio's RNE in C++ is far faster "
            "than the 2008 RNE, so the learners do not beat RNE here.")
        lines.append("")
    lines += _e3_section(res)
    from .peers import markdown as _peers_markdown

    lines += _peers_markdown(res)
    lines += ["## Files", "",
              "* `results.json` — every number above, the curves and the configuration;",
              "* " + ", ".join(f"`{v}`" for v in res["figures"].values()) + " — figures;",
              "* " + ", ".join(f"`{v}`" for v in res["models"]) + " — the trained E1 models "
              "(`rlwpr.load`, `rlwpr evaluate`, `rlwpr rules`);",
              "* `dataset.npz` — the data set (`rlwpr.datasets.load_dataset`).", "",
              f"![arm]({res['figures']['arm']})", ""]
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    return path
