"""``rlwpr demo``: the standard LWPR demonstration on the 2-D "cross" function.

Trains an LWPR on 20,000 noisy samples (init_D = 50·I, init_alpha = 250,
w_gen = 0.2, as in the reference library's demo), prints the number of
receptive fields and the test MSE on the noise-free 41×41 grid, and writes a
PNG of the learned surface with the receptive fields (needs matplotlib).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from .._files import save_figure
from ._args import (
    MAX_SAMPLES,
    MAX_SEED,
    UsageError,
    int_range,
    output_folder,
    plain_help,
    seed_type,
)


def cross(X: np.ndarray) -> np.ndarray:
    """The cross function on [-1, 1]²: max of two ridges and a bump."""
    return np.maximum.reduce([
        np.exp(-10.0 * X[:, 0] ** 2),
        np.exp(-50.0 * X[:, 1] ** 2),
        1.25 * np.exp(-5.0 * (X[:, 0] ** 2 + X[:, 1] ** 2)),
    ])


def cross_data(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n samples uniform on [-1, 1]² with uniform noise in [-0.05, 0.05]."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, (n, 2))
    return X, cross(X) + rng.uniform(-0.05, 0.05, n)


def grid(k: int = 41) -> np.ndarray:
    """The k×k test grid over [-1, 1]², row-major (x1 slow, x2 fast)."""
    g = np.linspace(-1.0, 1.0, k)
    return np.array([[a, b] for a in g for b in g])


def run(args: argparse.Namespace) -> int:
    """Train, print the result and (unless ``--no-plot``) write ``OUT/cross.png``."""
    import sys

    from rlwpr import LWPR

    if not args.no_plot:
        try:
            output_folder(args.out)
        except UsageError as exc:
            print(f"rlwpr demo: error: {exc}", file=sys.stderr)
            return 2
    X, y = cross_data(args.samples, args.seed)
    model = LWPR(2, 1, init_D=50.0, init_alpha=250.0, w_gen=0.2)
    from ..experiments.warmup import warm_up

    compile_s = warm_up()
    t0 = time.perf_counter()
    for i in range(X.shape[0]):
        model.update(X[i], y[i:i + 1])
    dt = time.perf_counter() - t0
    G = grid()
    pred = model.predict(G)[:, 0]
    mse = float(np.mean((pred - cross(G)) ** 2))
    print(f"LWPR on the 2-D cross: {args.samples} samples, {model.num_rfs[0]} receptive fields, "
          f"test MSE on the 41x41 grid {mse:.5f} "
          f"({1e6 * dt / args.samples:.1f} us per update incl. Python; numba compilation or "
          f"cache load before that: {compile_s:.1f} s)")
    if args.no_plot:
        return 0
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ModuleNotFoundError:
        print("matplotlib is not installed: no plot (pip install 'rlwpr[plot]')")
        return 0
    out = Path(args.out)
    out.mkdir(exist_ok=True)
    fig = plt.figure(figsize=(11, 4.8))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    k = 41
    ax.plot_surface(G[:, 0].reshape(k, k), G[:, 1].reshape(k, k), pred.reshape(k, k),
                    cmap="viridis", linewidth=0)
    ax.set(xlabel="$x_1$", ylabel="$x_2$", zlabel="$\\hat y$", xticks=[-1, -0.5, 0, 0.5, 1],
           yticks=[-1, -0.5, 0, 0.5, 1])
    ax.set_title(f"learned surface $\\hat y(x_1, x_2)$ (MSE {mse:.4f} on the grid)")
    ax2 = fig.add_subplot(1, 2, 2)
    rfs = model.receptive_fields(0)
    t = np.linspace(0, 2 * np.pi, 60)
    for c, D in zip(rfs["centre"], rfs["D"], strict=True):
        # the w = 0.7 contour: (x-c)ᵀD(x-c) = -2 ln 0.7
        r = np.sqrt(-2 * np.log(0.7) / np.diag(D))
        ax2.plot(c[0] + r[0] * np.cos(t), c[1] + r[1] * np.sin(t), lw=0.8)
    ax2.plot(rfs["centre"][:, 0], rfs["centre"][:, 1], "k.", ms=3)
    ax2.set_xlim(-1, 1)
    ax2.set_ylim(-1, 1)
    ax2.set_aspect("equal")
    ax2.set(xlabel="$x_1$", ylabel="$x_2$")
    ax2.set_title(f"{model.num_rfs[0]} receptive fields (w = 0.7 contours, dots: centres)")
    fig.tight_layout()
    path = out / "cross.png"
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="train LWPR on the 2-D cross function and plot it",
                       description=plain_help(__doc__),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--samples", type=int_range(1, MAX_SAMPLES), default=20000, metavar="N",
                   help=f"training samples, 1 to {MAX_SAMPLES} (default 20000)")
    p.add_argument("--seed", type=seed_type, default=0, metavar="S",
                   help=f"random seed of the training samples and their noise, 0 to "
                        f"{MAX_SEED} (default 0)")
    p.add_argument("--out", default="demo_out", metavar="DIR",
                   help="folder for cross.png, created if missing (its parent must exist; "
                        "default demo_out)")
    p.add_argument("--no-plot", action="store_true", help="skip the plot")
    p.set_defaults(func=run)
