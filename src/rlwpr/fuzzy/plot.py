"""A picture of a rule base: memberships per input and the rule consequents.

matplotlib is imported inside :func:`plot_rules` only (Agg backend), so the
learner and the rest of :mod:`rlwpr.fuzzy` work without it.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from .._files import save_figure
from .rules import RuleBase


def plot_rules(rb: RuleBase, path: str | os.PathLike[str],
               ranges: Sequence[tuple[float, float]] | None = None,
               title: str | None = None, dpi: int = 110) -> str:
    """Save a PNG: one panel of membership functions per input (each rule's
    Gaussian, line width by data support), and one of the consequents —
    for one input the local lines over ±2σ of each rule with the TSK output,
    for two or more the rule centres on the first two inputs, coloured by
    the local output at the centre, with arrows along the local slope.
    Returns the path. Raises ModuleNotFoundError if matplotlib is missing.
    """
    if rb.n_rules == 0:
        raise ValueError("the rule base has no rules to plot")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = rb.n_in
    names = rb.input_names or tuple(f"x{i + 1}" for i in range(n))
    units = rb.input_units or ("",) * n
    if ranges is None:
        lo = (rb.centre - 3 * rb.sigma).min(axis=0)
        hi = (rb.centre + 3 * rb.sigma).max(axis=0)
        rr = list(zip(lo, hi, strict=True))
    else:
        rr = [tuple(r) for r in ranges]
        if len(rr) != n:
            raise ValueError(f"ranges must have {n} pairs")
    support = np.asarray(rb.n_data, dtype=float)
    lw = 0.6 + 2.0 * support / support.max() if support.max() > 0 else np.ones(rb.n_rules)
    ncols = min(n, 3) + 1
    nrows = int(np.ceil((n + 1) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.4 * nrows), squeeze=False)
    flat = axes.ravel()
    cmap = plt.get_cmap("tab20")
    for i in range(n):
        ax = flat[i]
        x = np.linspace(rr[i][0], rr[i][1], 400)
        for k in range(rb.n_rules):
            ax.plot(x, np.exp(-0.5 * ((x - rb.centre[k, i]) / rb.sigma[k, i]) ** 2),
                    color=cmap(k % 20), lw=lw[k])
        ax.set_xlabel(f"{names[i]}{' [' + units[i] + ']' if units[i] else ''}")
        ax.set_ylabel("membership")
        ax.set_ylim(0, 1.05)
        ax.set_title(f"memberships of {names[i]} ({rb.n_rules} rules)")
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
        sc = ax.scatter(rb.centre[:, 0], rb.centre[:, 1], c=yc, s=10 + 40 * lw, cmap="viridis")
        ax.quiver(rb.centre[:, 0], rb.centre[:, 1], rb.slope[:, 0] * rb.sigma[:, 0],
                  rb.slope[:, 1] * rb.sigma[:, 1], angles="xy", width=0.004, alpha=0.7)
        fig.colorbar(sc, ax=ax, label=f"{out_label} at centre")
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        ax.set_title("rule centres, local slope ×σ")
    for extra in flat[n + 1:]:
        extra.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = os.fspath(path)
    save_figure(fig, out, dpi=dpi)
    plt.close(fig)
    return out
