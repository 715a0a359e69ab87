"""A picture of a rule base: memberships per input and the rule consequents.

matplotlib is imported inside :func:`plot_rules` only (Agg backend), so the
learner and the rest of :mod:`rlwpr.fuzzy` work without it.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from .._files import save_figure
from .linguistic import constrained
from .rules import RuleBase


def plot_rules(rb: RuleBase, path: str | os.PathLike[str],
               ranges: Sequence[tuple[float, float]] | None = None,
               title: str | None = None, dpi: int = 110) -> str:
    """Save a PNG: one panel of membership functions per input (each rule's
    Gaussian, line width by data support), and one of the consequents —
    for one input the local lines over ±2σ of each rule with the TSK output,
    for two or more the rule centres on the first two inputs, coloured by
    the local output at the centre, with arrows along the local slope.
    The x-axes span ``ranges`` (default: the rule base's data range,
    ``rb.extra["input_range"]``, padded by 10 %; else the rules' centres ± 3σ),
    so a rule that has grown wide along an input shows as a flat line near 1
    instead of stretching the axis. Returns the path. Raises
    ModuleNotFoundError if matplotlib is missing.
    """
    if rb.n_rules == 0:
        raise ValueError("the rule base has no rules to plot")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = rb.n_in
    names = rb.input_names or tuple(f"x{i + 1}" for i in range(n))
    units = rb.input_units or ("",) * n
    if ranges is None and rb.extra.get("input_range"):
        ranges = rb.extra["input_range"]  # the data range (span of all the RF centres)
    if ranges is None:
        lo = (rb.centre - 3 * rb.sigma).min(axis=0)
        hi = (rb.centre + 3 * rb.sigma).max(axis=0)
        rr = list(zip(lo, hi, strict=True))
    else:
        rr = [tuple(float(v) for v in r) for r in ranges]
        if len(rr) != n:
            raise ValueError(f"ranges must have {n} pairs")
        rr = [(a - 0.1 * (b - a), b + 0.1 * (b - a)) if b > a else (a - 1.0, b + 1.0)
              for a, b in rr]
    support = np.asarray(rb.n_data, dtype=float)
    lw = 0.6 + 2.0 * support / support.max() if support.max() > 0 else np.ones(rb.n_rules)
    ncols = min(n, 3) + 1
    nrows = int(np.ceil((n + 1) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.4 * nrows), squeeze=False,
                             constrained_layout=True)
    flat = axes.ravel()
    cmap = plt.get_cmap("tab20")

    cons = constrained(rb, [(a + (b - a) / 12, b - (b - a) / 12) for a, b in rr])
    for i in range(n):
        ax = flat[i]
        x = np.linspace(rr[i][0], rr[i][1], 400)
        for k in range(rb.n_rules):
            ax.plot(x, np.exp(-0.5 * ((x - rb.centre[k, i]) / rb.sigma[k, i]) ** 2),
                    color=cmap(k % 20), lw=lw[k], ls="-" if cons[k, i] else ":")
        ax.set_xlabel(f"{names[i]}{' [' + units[i] + ']' if units[i] else ''}")
        ax.set_ylabel("membership")
        ax.set_xlim(*rr[i])
        ax.set_ylim(0, 1.05)
        ax.set_title(f"{names[i]}: constrains {int(cons[:, i].sum())} of {rb.n_rules} rules",
                     fontsize=10)
    if rb.n_rules <= 20:
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], color=cmap(k % 20), lw=lw[k], label=f"R{k + 1}")
                   for k in range(rb.n_rules)]
        fig.legend(handles=handles, loc="outside lower center", ncols=min(rb.n_rules, 10),
                   fontsize=8,
                   title="rules by data support (dotted: does not constrain this input)",
                   title_fontsize=8)
    ax = flat[n]
    out_label = f"{rb.output_name}{' [' + rb.output_unit + ']' if rb.output_unit else ''}"
    if n == 1:
        a0 = rb.intercept_raw if rb.is_recurrent else rb.intercept
        for k in range(rb.n_rules):
            xs = np.linspace(rb.centre[k, 0] - 2 * rb.sigma[k, 0],
                             rb.centre[k, 0] + 2 * rb.sigma[k, 0], 20)
            ax.plot(xs, a0[k] + rb.slope[k, 0] * xs, color=cmap(k % 20), lw=lw[k])
        if not rb.is_recurrent:
            x = np.linspace(rr[0][0], rr[0][1], 400)
            ax.plot(x, rb.predict(x[:, None]), "k--", lw=1.2, label="TSK output")
            ax.legend(loc="best", fontsize=8)
        ax.set_xlabel(names[0])
        ax.set_ylabel(out_label)
        ax.set_title("rule consequents (±2σ)")
    else:
        a0 = rb.intercept_raw if rb.is_recurrent else rb.intercept
        yc = a0 + np.einsum("ki,ki->k", rb.slope, rb.centre)
        # the two inputs the most rules constrain (ties: input order)
        i0, i1 = sorted(np.argsort(-cons.sum(axis=0), kind="stable")[:2])
        # arrows along the local slope over one σ, at most a quarter of the range
        step = [np.minimum(rb.sigma[:, i], (rr[i][1] - rr[i][0]) / 4) for i in (i0, i1)]
        sc = ax.scatter(rb.centre[:, i0], rb.centre[:, i1], c=yc, s=10 + 40 * lw,
                        cmap="viridis")
        ax.quiver(rb.centre[:, i0], rb.centre[:, i1], rb.slope[:, i0] * step[0],
                  rb.slope[:, i1] * step[1], angles="xy", width=0.004, alpha=0.7)
        fig.colorbar(sc, ax=ax, label=f"{out_label} at centre")
        ax.set_xlim(*rr[i0])
        ax.set_ylim(*rr[i1])
        ax.set_xlabel(f"{names[i0]}{' [' + units[i0] + ']' if units[i0] else ''}")
        ax.set_ylabel(f"{names[i1]}{' [' + units[i1] + ']' if units[i1] else ''}")
        ax.set_title("rule centres, local slope (arrows)", fontsize=10)
    for extra in flat[n + 1:]:
        extra.set_visible(False)
    if title:
        fig.suptitle(title)
    out = os.fspath(path)
    save_figure(fig, out, dpi=dpi)
    plt.close(fig)
    return out
