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
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._files import save_figure, write_text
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
    """Fig. 3: nMSE against presentations for every E1 network, train (dashed, open markers)
    and test (solid, filled), with the paper's final test values (dotted) and nMSE = 1 (the
    error of predicting the mean) for reference; log scale, legends outside the axes."""
    plt = _plt()
    from matplotlib.lines import Line2D

    fig, ax = plt.subplots(figsize=(9.5, 4.8), constrained_layout=True)
    palette = iter(["tab:green", "tab:purple", "tab:brown", "tab:olive", "tab:cyan"])
    colours = {"LWPR": "tab:blue", "RLWPR": "tab:red"}
    nets = []
    for name, c in r1.curves.items():
        col = colours.get(name) or next(palette, "tab:gray")
        n_in = r1.final[name]["n_in"]
        # a network whose curves equal another's (RLWPR whose guard closed its recurrence
        # and LWPR on the same inputs) would hide under it: say so, draw it thinner on top
        twin = next((o for o, oc in r1.curves.items() if o != name
                     and np.array_equal(oc.presentations, c.presentations)
                     and np.allclose(oc.test_nmse, c.test_nmse, rtol=1e-9)
                     and np.allclose(oc.train_nmse, c.train_nmse, rtol=1e-9)), None)
        lw, z = (0.8, 3) if twin and name == "RLWPR" else (1.6, 2)
        ax.plot(c.presentations, c.train_nmse, "o--", ms=4, color=col, mfc="white",
                lw=0.75 * lw, zorder=z)
        ax.plot(c.presentations, c.test_nmse, "s-", ms=4 if z == 2 else 2.5, color=col, lw=lw,
                zorder=z)
        nh = len(r1.final[name].get("input_history", ()))  # RLWPR's input differences
        label = (f"{name} ({n_in} inputs" + (f" + {nh} differences" if nh else "") + ")"
                 + (f"; = {twin}" if twin else ""))
        nets.append(Line2D([], [], color=col, lw=3, label=label))
        p = PAPER_TABLE1.get(name)
        if p:  # the paper's final test value, for LWPR and (main) RLWPR only
            ax.axhline(p["test_nmse"], color=col, lw=1.0, ls=":")
            ax.annotate(f"paper {name} test {p['test_nmse']}", (0.0, p["test_nmse"]),
                        xycoords=("axes fraction", "data"), xytext=(4, 3),
                        textcoords="offset points", ha="left", fontsize=7, color=col)
    ax.axhline(1.0, color="0.3", lw=1.0, ls="-.")
    ax.set(xlabel="training presentations", ylabel="nMSE (mean over the 6 joints)",
           yscale="log", title="E1: off-line learning of the PUMA 560 feed-forward torque")
    ax.grid(True, which="both", alpha=0.3)
    styles = [Line2D([], [], color="k", ls="--", marker="o", mfc="white", label="train"),
              Line2D([], [], color="k", ls="-", marker="s", label="test (RLWPR free-running)"),
              Line2D([], [], color="k", ls=":", label="paper's final test nMSE"),
              Line2D([], [], color="0.3", ls="-.", label="nMSE = 1")]
    fig.legend(handles=nets, title="network (colour)", fontsize=8, title_fontsize=8,
               loc="outside right upper")
    fig.legend(handles=styles, title="line", fontsize=8, title_fontsize=8,
               loc="outside right lower")
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    return path


def plot_arm(ds: Any, path: str, n_movements: int = 4) -> str:
    """The first reaching movements of the data set: per joint (panels row-wise) the
    tracking error q − q_d (measured minus desired, which overlap at plotting scale) with
    the desired q_d on a second axis, and the end-effector path in 3-D."""
    from matplotlib.ticker import MaxNLocator

    from ..robots import puma560

    plt = _plt()
    sel = np.isin(ds.movement, np.unique(ds.movement)[:n_movements])
    t, q, q_d = ds.t[sel], ds.q[sel], ds.q_d[sel]
    err = 1e3 * (q - q_d)  # mrad
    fig = plt.figure(figsize=(13, 6.2), constrained_layout=True)
    gs = fig.add_gridspec(2, 4, width_ratios=(1, 1, 1, 1.5))
    for j in range(6):
        ax = fig.add_subplot(gs[j // 3, j % 3])
        ax.plot(t, err[:, j], color="tab:red", lw=1)
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_ylabel(f"$q_{j + 1} - q_{{d,{j + 1}}}$ [mrad]", fontsize=8, color="tab:red")
        ax.tick_params(labelsize=7)
        ax.set_title(f"joint {j + 1}: max |error| {np.abs(err[:, j]).max():.2g} mrad",
                     fontsize=8)
        ax2 = ax.twinx()
        ax2.plot(t, q_d[:, j], color="0.45", lw=0.8, ls="--")
        ax2.set_ylabel(f"$q_{{d,{j + 1}}}$ [rad]", fontsize=8, color="0.35", labelpad=1)
        ax2.tick_params(labelsize=7, pad=1)
        ax2.yaxis.set_major_locator(MaxNLocator(4))
        if j >= 3:
            ax.set_xlabel("t [s]", fontsize=8)
    # room between a panel's right axis and the next panel's left axis labels
    fig.get_layout_engine().set(w_pad=0.08, wspace=0.12)
    ax3 = fig.add_subplot(gs[:, 3], projection="3d")
    robot = puma560()
    p_d = robot.fkine(q_d)[:, :3, 3]
    p = robot.fkine(q)[:, :3, 3]
    ax3.plot(p_d[:, 0], p_d[:, 1], p_d[:, 2], "k-", lw=1.2, label="desired")
    ax3.plot(p[:, 0], p[:, 1], p[:, 2], color="tab:red", ls="--", lw=1, label="measured")
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax3.tick_params(labelsize=7)
    ax3.set_box_aspect(None, zoom=0.78)  # room for the z label inside the panel
    ax3.set_xlabel("x [m]", fontsize=8, labelpad=2)
    ax3.set_ylabel("y [m]", fontsize=8, labelpad=2)
    ax3.set_zlabel("z [m]", fontsize=8, labelpad=0)
    ax3.set_title(f"end-effector path (max |p − p_d| "
                  f"{1e3 * np.linalg.norm(p - p_d, axis=1).max():.2g} mm)", fontsize=9)
    ax3.legend(fontsize=7, loc="upper left")
    fig.suptitle(f"PUMA 560 reaching movements (first {n_movements} of the data set) tracked at "
                 "1 kHz by PD + gravity + RNE feed-forward: tracking error (red, left axes) "
                 "and desired trajectory (grey, right axes)", fontsize=9)
    save_figure(fig, path, dpi=130)
    plt.close(fig)
    return path


#: Line colours of the torque figure, in the order of the E1 networks.
TORQUE_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:brown")
_COLOUR_NAMES = {"tab:blue": "blue", "tab:red": "red", "tab:green": "green",
                 "tab:purple": "purple", "tab:brown": "brown"}


def torque_lines(final: Mapping[str, Mapping[str, Any]]) -> list[tuple[str, str, str, bool]]:
    """(network, legend label, colour, free-running) of each line of the torque figure, in
    the order of ``final`` (E1's networks: name → its final numbers with "inputs")."""
    out = []
    for name, col in zip(final, TORQUE_COLOURS, strict=False):
        inputs = final[name].get("inputs") or (
            "q_d,qd_d,qdd_d" if final[name].get("n_in") == 18 else "q_d,qd_d")
        pretty = ", ".join({"q_d": "q", "qd_d": "q̇", "qdd_d": "q̈", "dqd_d": "Δq̇/Δt"}.get(v, v)
                           for v in inputs.split(","))
        label = f"{name} on ({pretty})" if not name.startswith("LWPR (") else name
        rec = name.startswith("RLWPR")
        out.append((name, f"{label}, free-running" if rec else label, col, rec))
    return out


def torque_caption(final: Mapping[str, Mapping[str, Any]]) -> str:
    """Caption of the torque figure (also under it in report.md), written from what the
    figure draws: the networks of ``final`` with their colours, and whether each RLWPR kept
    its recurrence (``recurrence_kept``: per output, from the network-level guard)."""
    lines = torque_lines(final)
    colour = {n: _COLOUR_NAMES[c] for n, _, c, _ in lines}
    rec = [n for n, _, _, r in lines if r]
    if "RLWPR" not in colour:
        return "Each E1 network's prediction of the feed-forward torque on one test movement."
    kept = final["RLWPR"].get("recurrence_kept")
    parts = [f"RLWPR ({colour['RLWPR']}, dashed) runs free here, as in its test nMSE: from rest "
             "at the movement's start every step feeds the network's own previous output "
             "back."]
    ff = "LWPR (q, q̇)"
    if final["RLWPR"].get("input_history"):
        # its local models also see the one-step differences Δq̇ (input_history): the
        # feed-forward part is an LWPR on (q, q̇, Δq̇), which can form q̈ itself
        ff_text = "an LWPR on (q, q̇, Δq̇) (the input history, rlwpr.md §1b)"
        if kept is not None and not any(kept):
            parts.append("The recurrence guard closed all of RLWPR's output feedback (it "
                         "did not lower the training movements' free-running error), so it "
                         f"lies on its feed-forward part, {ff_text}: the q̈-driven part of "
                         "the torque can only come from the differences of its own inputs, "
                         "not from its output feedback.")
        elif kept is not None:
            parts.append(f"The recurrence guard kept RLWPR's output feedback on {sum(kept)} "
                         f"of {len(kept)} outputs; its feed-forward part is {ff_text}.")
        kept = None  # said
    elif ff in colour:
        ff_text = f"LWPR on (q, q̇) ({colour[ff]})"
    else:
        ff_text = "an LWPR on (q, q̇) (not drawn: this configuration does not train it)"
    given = [f"LWPR given q̈ ({colour['LWPR']})"] if "LWPR" in colour else []
    for n in colour:
        if "dqd_d" in (final[n].get("inputs") or ""):
            given.append(f"given Δq̇/Δt ({colour[n]})")
    reproduces = (" that " + " or ".join(given) + " reproduces") if given else ""
    if kept is not None and not any(kept):
        parts.append("On (q, q̇) that history adds nothing the inputs lack (an all-pole filter "
                     "cannot form q̈; docs/rlwpr-e1.md), so the recurrence guard closed all "
                     f"of RLWPR's gates and it lies on its feed-forward part, {ff_text}: it "
                     f"misses the q̈-driven part of the torque{reproduces}.")
    elif kept is not None:
        parts.append(f"The recurrence guard kept RLWPR's recurrence on {sum(kept)} of "
                     f"{len(kept)} outputs (it lowered the training movements' free-running "
                     f"error there); its feed-forward part is {ff_text}.")
    for n in rec:
        if n == "RLWPR":
            continue
        k = final[n].get("recurrence_kept")
        te, te0 = final[n].get("test_nmse"), final["RLWPR"].get("test_nmse")
        what = (f"keeps its recurrence on {sum(k)} of {len(k)} outputs (it lowered the "
                "training movements' free-running error)" if k and any(k) else
                "had its recurrence closed as well")
        nm = f"; test nMSE {te:.3g} against RLWPR's {te0:.3g}" if te is not None and \
            te0 is not None else ""
        parts.append(f"{n} ({colour[n]}, dashed) {what}{nm}.")
    return " ".join(parts)


def plot_torques(r1: Any, ds: Any, path: str) -> str:
    """Target feed-forward torque and every E1 network's prediction on one test movement
    (RLWPR free-running), one panel per joint, the legend and a caption below the panels."""
    import textwrap

    plt = _plt()
    te = ds.test
    mv = te.movement == np.unique(te.movement)[0]
    Y = te.targets()[mv]
    preds = {}
    from .e1 import inputs_of

    for name, label, col, rec in torque_lines(r1.final):
        model = r1.models[name]
        inputs = r1.final[name].get("inputs") or (
            "q_d,qd_d,qdd_d" if model.n_in == 18 else "q_d,qd_d")
        X = inputs_of(te, inputs)[mv]
        if rec:
            preds[label] = (model.predict_sequence(X), col, rec)
            model.reset()
        else:
            preds[label] = (model.predict(X), col, rec)
    t = te.t[mv] - te.t[mv][0]
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.6), sharex=True, constrained_layout=True)
    for j, ax in enumerate(axes.ravel()):
        ax.plot(t, Y[:, j], "k", lw=1.6, label="target $\\tau_{FF}$")
        for lab, (Yp, col, rec) in preds.items():
            # dashed on top: RLWPR may lie on its LWPR part
            ax.plot(t, Yp[:, j], color=col, lw=1.3 if rec else 1, ls="--" if rec else "-",
                    zorder=3 if rec else 2, label=lab)
        ax.set_ylabel(f"τ{j + 1} [N m]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]", fontsize=8)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 3),
               fontsize=8)
    fig.suptitle("E1: feed-forward torque on a test movement\n"
                 + textwrap.fill(torque_caption(r1.final), 170), fontsize=8)
    save_figure(fig, path, dpi=120)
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
        p = PAPER_TABLE1.get(name, PAPER_TABLE1["LWPR"] if name.startswith("LWPR") else
                             PAPER_TABLE1["RLWPR"])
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
    r_in, l_in = fin["RLWPR"]["n_in"], fin["LWPR"]["n_in"]
    nh = len(fin["RLWPR"].get("input_history", ()))
    seen = (f" (its local models also see the {nh} one-step input differences of its "
            f"input history: {r_in + nh} inputs, none of them q̈)") if nh else ""
    if rl > lw and nh:
        lines.append(
            f"The paper's central claim of E1 — RLWPR on (q, q̇) beats LWPR on (q, q̇, q̈) — "
            f"is **not** reproduced: our RLWPR on {r_in} inputs{seen} reaches a free-running "
            f"test nMSE of {rl:.4f}, {rl / lw:.1f}× LWPR's on {l_in} ({lw:.4f}). The output "
            "recurrence alone cannot differentiate q̇ into q̈ (`docs/rlwpr-e1.md`); the "
            "input history supplies part of it.")
    elif rl > lw:
        lines.append(
            f"The paper's central claim of E1 — RLWPR on (q, q̇) beats LWPR on (q, q̇, q̈) — "
            f"is **not** reproduced: our RLWPR's free-running test nMSE ({rl:.4f}) is "
            f"{rl / lw:.1f}× LWPR's ({lw:.4f}). The reason is structural: an output "
            "feedback of the model's own past torque is an all-pole filter of (q, q̇), with "
            "no zero at DC, so it cannot differentiate q̇ into q̈ (the exact linear "
            "least-squares fit of that form, `benchmarks/rlwpr_e1_linear_fit.py`, is no better "
            "than a static fit); the paper's 0.016 fits only a series-parallel evaluation. "
            "See `docs/rlwpr-e1.md` and the labelled Table I below.")
    else:
        lines.append(f"As in the paper, RLWPR on {r_in} inputs{seen} reaches a lower test "
                     f"nMSE ({rl:.4f}) than LWPR on {l_in} ({lw:.4f}).")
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
    lines += _table1_section(res)
    lines.append(f"![Fig. 3]({res['figures']['fig3']})")
    lines.append("")
    lines.append(f"![torques]({res['figures']['torque']})")
    lines.append("")
    lines.append(f"*Torque prediction on a test movement.* {torque_caption(fin)}")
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
             + (f"Off-line network: {'E1' if e3['network'] == 'E1' else 'E3'}'s RLWPR"
                if e3["network"] != "none" else "**No network run could be completed**")
             + (f" (E1's network failed: {res['e3_fallback']})" if res.get("e3_fallback")
                else "")
             + (f"; E3's own network failed too: {res['e3_failed']} — so only the runs "
                "without an RLWPR network are reported below, and the RLWPR rows are a miss "
                "of this version" if res.get("e3_failed") else "")
             + (f" (the runs without a network failed as well: {res['e3_dropped']}; RNE "
                "alone)" if res.get("e3_dropped") else "")
             + ". nMSE of joint tracking (q against q_d).",
             "",
             f"| run | nMSE rep {R} | paper rep 50 | ratio at rep 50 | nMSE mean last {k} | "
             "nMSE rep 1 | "
             f"effort [N m] | FF share |", "|---|---|---|---|---|---|---|---|"]
    s = e3["summary"]
    for run, d in s.items():
        # like with like: the paper's value is repetition 50's, so only a run that has a
        # repetition 50 is set beside it (and then at repetition 50)
        pv = d["paper_nmse_rep50"]
        if pv is None or not math.isfinite(pv):  # a run of ours (SSGPR_FEL)
            paper, ratio = "— (not in the paper)", "—"
        elif R >= 50:
            at50 = float(e3["nmse"][run][49])
            paper, ratio = f"{d['paper_nmse_rep50']}", _ratio(at50, d["paper_nmse_rep50"])
        else:
            paper, ratio = "— (rep 50 only)", "—"
        label = (f"{run} (q, q̇, q̈; not the paper's)" if run in ("SSGPR_FEL",
                                                                 "SEMIPARAMETRIC_FEL")
                 else run)
        lines.append(f"| {label} | {_f(d['nmse_final'], '.3e')} | {paper} | {ratio} | "
                     f"{_f(d[f'nmse_last{k}'], '.3e')} | {_f(d['nmse_first'], '.3e')} | "
                     f"{d[f'effort_last{k}']:.1f} | {d[f'ff_share_last{k}']:.2f} |")
    lines.append("")
    if R < 50:
        lines.append("The paper reports repetition 50 only (" + ", ".join(
            f"{r} {d['paper_nmse_rep50']}" for r, d in s.items()
            if d["paper_nmse_rep50"] is not None and math.isfinite(d["paper_nmse_rep50"]))
            + f"); a {R}-repetition run "
            "is not set beside it — run the full E3 (50 repetitions) for that comparison.")
        lines.append("")
    fin = {r: d["nmse_final"] for r, d in s.items()}
    if all(r in fin for r in ("RNE", "RLWPR_OFF", "RLWPR_FEL")):
        lines.append(e3_ordering_sentence(fin, R))
        k0 = max(1, min(10, R // 5))
        early = {r: float(np.mean(e3["nmse"][r][:k0])) for r in ("RNE", "RLWPR_OFF", "RLWPR_FEL")}
        if early["RLWPR_FEL"] > min(early["RNE"], early["RLWPR_OFF"]):
            lines.append(f"As in the paper, RLWPR_FEL is worse than another run over the first "
                         f"{k0} repetitions (mean {early['RLWPR_FEL']:.3e} against RNE "
                         f"{early['RNE']:.3e}, RLWPR_OFF {early['RLWPR_OFF']:.3e}).")
        else:
            lines.append(f"Unlike the paper (FEL worse for the first ~10 repetitions), "
                         f"RLWPR_FEL is already the best of the paper's three runs over the first "
                         f"{k0} repetitions "
                         f"(mean {early['RLWPR_FEL']:.3e} against RNE {early['RNE']:.3e}, "
                         f"RLWPR_OFF {early['RLWPR_OFF']:.3e}).")
        lines.append("Our absolute nMSE values are not comparable one-to-one with the paper's "
                     "(different controller gains, disturbance and movement, which the paper "
                     "does not specify); the ordering and the trend are what we compare.")
        if fin["RLWPR_OFF"] > fin["RNE"]:
            lines.append(f"RLWPR_OFF ({fin['RLWPR_OFF']:.3e}) tracks worse than RNE of the "
                         f"nominal model ({fin['RNE']:.3e}) here; in the paper the two are "
                         "close (0.1596 vs 0.1667).")
    if "SSGPR_FEL" in fin and "RLWPR_FEL" in fin:
        rel = "below" if fin["SSGPR_FEL"] < fin["RLWPR_FEL"] else "above"
        lines.append(f"SSGPR_FEL (an `rlwpr.SSGPR` on (q_d, q̇_d, q̈_d), trained off-line on "
                     f"E3's nominal data set, learning by the same FEL; it is given q̈, which "
                     f"the paper's RLWPR is not): rep {R} {fin['SSGPR_FEL']:.3e}, {rel} "
                     f"RLWPR_FEL's {fin['RLWPR_FEL']:.3e} (RNE {fin.get('RNE', math.nan):.3e}).")
    if "SEMIPARAMETRIC_FEL" in fin and "RLWPR_FEL" in fin:
        c = e3["config"]
        gain = c.get("semiparametric_gain")
        lines.append(e3_semiparametric_sentence(
            e3["nmse"]["SEMIPARAMETRIC_FEL"], e3["nmse"]["RLWPR_FEL"],
            c["fel_gain"] if gain is None else gain, c.get("semiparametric_forgetting"),
            c.get("semiparametric_gravity")))
    lines += ["", f"![Figs. 4-5]({res['figures']['fig45']})", ""]
    return lines


def e3_semiparametric_sentence(semi: Sequence[float], fel: Sequence[float],
                               gain: float | None = None, forgetting: float | None = None,
                               gravity: bool | None = None) -> str:
    """The sentence on the SEMIPARAMETRIC_FEL row against RLWPR_FEL, written from the two
    per-repetition nMSE series (and the row's FEL gain and forgetting, from the run's
    configuration): at how many repetitions from the 2nd it is below, and the ratio at
    the last one."""
    s, f = np.asarray(semi, dtype=float), np.asarray(fel, dtype=float)
    R = len(s)
    below = int(np.sum(s[1:] < f[1:]))
    worse = [i + 2 for i in np.flatnonzero(~(s[1:] < f[1:]))]
    ratio = s[-1] / f[-1] if f[-1] > 0 else math.inf
    grav = {True: ", gravity included", False: ", gravity-free", None: ""}[gravity]
    text = (f"SEMIPARAMETRIC_FEL (`rlwpr.SemiparametricDynamics` built from the nominal "
            f"PUMA 560{grav}, its rigid-body and friction parameters adapted by FEL"
            + (f" (gain {gain:g}, forgetting {forgetting:g} per update)"
               if gain is not None and forgetting is not None else "")
            + f"; no network, no residual learner; it is given q̈): rep 1 {s[0]:.3e} against "
            f"RLWPR_FEL's {f[0]:.3e}")
    if R >= 2:
        text += f"; below RLWPR_FEL at {below} of the {R - 1} repetitions from the 2nd"
    if worse:
        text += " (not at " + ", ".join(str(i) for i in worse[:8]) + \
            (", …" if len(worse) > 8 else "") + ")"
    return text + (f"; rep {R} {s[-1]:.3e}, {ratio:.2f} × RLWPR_FEL's {f[-1]:.3e}.")


def e3_ordering_sentence(fin: Mapping[str, float], R: int) -> str:
    """The sentence on which run tracks best after ``R`` repetitions, written from the
    final nMSE of every run (``fin``: run → nMSE): first among the paper's three runs
    (RNE, RLWPR_OFF, RLWPR_FEL), then, if a run of ours that is not in the paper
    (SSGPR_FEL) is lower still, that one — so "best" never names a run that another run
    in the same table beats."""
    paper_runs = ("RNE", "RLWPR_OFF", "RLWPR_FEL")
    order = sorted(paper_runs, key=lambda r: fin[r])
    if order[0] == "RLWPR_FEL":
        text = (f"As in the paper, RLWPR_FEL tracks best of the paper's three runs after {R} "
                f"repetitions ({fin['RLWPR_FEL']:.3e} against RLWPR_OFF "
                f"{fin['RLWPR_OFF']:.3e} and RNE {fin['RNE']:.3e})")
    else:
        text = (f"**Not as in the paper:** after {R} repetitions the best of the paper's three "
                f"runs is {order[0]} ({fin[order[0]]:.3e}); RLWPR_FEL reaches "
                f"{fin['RLWPR_FEL']:.3e}")
    ours = sorted((r for r in fin if r not in paper_runs and math.isfinite(fin[r])
                   and fin[r] < fin[order[0]]), key=lambda r: fin[r])
    if ours:
        text += (f"; of all runs {ours[0]} (ours, not in the paper) is lower still "
                 f"({fin[ours[0]]:.3e})")
    return text + "."


def _table1_section(res: Mapping[str, Any]) -> list[str]:
    """Table I with every row labelled free-running or series-parallel (issue 12)."""
    rows = res["e1"].get("table1") or []
    if not rows:
        return []
    lines = ["### Table I, every predictor labelled", "",
             "All on every test movement. *free-running*: what a controller gets (a network "
             "on the desired state, RLWPR fed its own past output). *series-parallel*: the "
             "true past torque τ_ff(n−1) is fed in — an echo of a measured torque, which "
             "plain persistence does better than any model; not a model of the torque. "
             "See `docs/rlwpr-e1.md`.", "",
             "| predictor | inputs | evaluation | test nMSE | RFs per output (mean) | "
             "beyond 2× training range |", "|---|---|---|---|---|---|"]
    for r in rows:
        rf = f"{r['rfs_mean']:.0f}" if r.get("rfs_mean") is not None else "—"
        out = str(r["outside_twice_range"]) if "outside_twice_range" in r else "—"
        lines.append(f"| {r['name']} | {r['inputs'] or '—'} | {r['evaluation']} | "
                     f"{_f(r['test_nmse'], '.4g')} | {rf} | {out} |")
    lines.append("")
    return lines


def _e4_section(res: Mapping[str, Any]) -> list[str]:
    """E4: actuator lag, the delivered torque learned free-running."""
    e4 = res.get("e4")
    if not e4:
        return []
    c, tg = e4["config"], e4["config"]["targets"]
    lines = ["## E4 — a task where output feedback belongs: actuator lag (not in the paper)", "",
             f"The PUMA 560 with a first-order lag of T = {1000 * c['time_constant']:.0f} ms "
             f"on every actuator (a = {c['lag_per_sample']:.3f} per 10 ms sample); the "
             f"delivered torque learned from (q, q̇, τ_cmd) on {c['n_train_movements']} "
             f"training movements, scored on {c['n_test_movements']} held-out movements "
             f"({c['epochs']} epochs). Learner settings: {c['params']} (RFWR, RLWPR with RLS "
             f"local models), LWPR {c.get('lwpr_params', '')}.", "",
             "| model | evaluation | test nMSE | RFs per output | train time [s] |",
             "|---|---|---|---|---|"]
    for r in e4["rows"]:
        lines.append(f"| {r['name']} | {r['evaluation']} | {_f(r['test_nmse'], '.3e')} | "
                     f"{r['rfs'] if r['rfs'] is not None else '—'} | {r['seconds']:.1f} |")
    lines.append("")
    g, q = tg["gain_over_feedforward"], tg["ratio_to_series_parallel"]
    lines.append(
        f"Targets: RLWPR free-running ≥ 5× better than the best feed-forward learner on the "
        f"same inputs — {g:.1f}× ({'met' if tg['met_gain'] else '**missed**'}); within 2× "
        f"of the best series-parallel learner — {q:.2f}× "
        f"({'met' if tg['met_ratio'] else '**missed**'}).")
    lines += ["", f"![E4]({res['figures']['e4']})", ""]
    return lines


def _e2_load(res: Mapping[str, Any]) -> list[str]:
    """How busy the machine was while E2 timed (the load average the run recorded)."""
    la = (res.get("load_average") or {}).get("E2") or []
    if len(la) != 2 or any(v is None for v in la):
        return []
    cpus = res["machine"].get("cpus")
    return [f"The machine's 1-minute load average was {la[0]:.2f} when E2 started and "
            f"{la[1]:.2f} when it ended ({cpus} CPUs; this run itself counts for about 1). "
            "Other jobs on the cores inflate every time in this table: the same networks "
            "timed alone (`rlwpr bench --rlwpr rlwpr.npz --lwpr lwpr.npz --data "
            "dataset.npz`) give this machine's figures.", ""]


def _e2_vs_peers(r2: Any, res: Mapping[str, Any]) -> list[str]:
    """Why the same LWPR's µs/update differs between Table II and the Peers table: two
    measurements of different things, both stated with their numbers."""
    lw = next((r for r in r2.rows if r.name.startswith("LWPR, 18 inputs")), None)
    peer = next((r for r in (res.get("peers") or {}).get("rows", [])
                 if r.get("key") == "lwpr" and "skipped" not in r), None)
    if lw is None or peer is None or lw.update_us is None or peer.get("us_update") is None:
        return []
    a, b = float(lw.update_us), float(peer["us_update"])
    return [f"The same LWPR network updates in {a:.0f} µs here and in {b:.0f} µs in the Peers "
            "table below: Table II is the *mean* over every update along the held-out test "
            "movements (the median of its rounds; new inputs: receptive fields are created "
            "and the network grows, and every slow outlier counts), the Peers table the "
            "*median* of 200 updates on training rows (inputs it has seen: no RF is "
            "created). The median is the typical step, the mean what a control loop pays "
            "on average while it is still learning.",
            ""]


def write_markdown(path: str, res: Mapping[str, Any], r2: Any) -> str:
    """Write ``report.md`` from the results dictionary and the E2 result."""
    from .e2 import table2_markdown

    sec = res["seconds"]
    m = res["machine"]
    lines = [f"# RLWPR paper reproduction ({res['mode']} run)", "",
             f"rlwpr {res['rlwpr_version']}, seed {res['seed']}, Python {m['python']} on "
             f"{m['platform']} ({m['cpus']} CPUs). Wall time {sec['total']:.0f} s "
             f"(numba compilation or cache load {sec.get('numba_warmup', 0.0):.0f} s, done "
             f"first and in no training time; data set {sec['dataset']:.0f} s, E1 "
             f"{sec['e1']:.0f} s, E2 {sec['e2']:.0f} s, E3 {sec['e3']:.0f} s"
             + (f", E4 {sec['e4']:.0f} s" if "e4" in sec else "")
             + "). Every number is in `results.json`; the configuration "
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
    lines += _e2_load(res)
    lines += _e2_vs_peers(r2, res)
    lines += _e3_section(res)
    lines += _e4_section(res)
    from .peers import markdown as _peers_markdown

    lines += _peers_markdown(res)
    lines += ["## Files", "",
              "* `results.json` — every number above, the curves and the configuration;",
              "* " + ", ".join(f"`{v}`" for v in res["figures"].values()) + " — figures;",
              "* " + ", ".join(f"`{v}`" for v in res["models"]) + " — the trained E1 models "
              "(`rlwpr.load`, `rlwpr evaluate`, `rlwpr rules`);",
              "* `dataset.npz` — the data set (`rlwpr.datasets.load_dataset`).", "",
              f"![arm]({res['figures']['arm']})", ""]
    write_text(path, "\n".join(lines))
    return path
