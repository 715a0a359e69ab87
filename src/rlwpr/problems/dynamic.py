"""A dynamic system whose output depends on its own past (issue: recurrence earns its keep).

``y(n) = f(x(n)) + a·y(n−1)`` with the smooth nonlinear ``f(x) = sin(2x) + x²/2``
and ``a = 0.8``, driven by smooth random inputs (sums of three sines with
random frequencies in 0.2-1 Hz and phases, sampled at 50 Hz), each trajectory
starting from rest (``y(−1) = 0``).
"""

from __future__ import annotations

import numpy as np


def f_static(x: np.ndarray) -> np.ndarray:
    """The static nonlinearity f."""
    return np.sin(2.0 * x) + 0.5 * x ** 2


def make_sequences(n_seq: int, length: int = 300, a: float = 0.8, seed: int = 0,
                   dt: float = 0.02) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n_seq`` trajectories (X (length, 1), Y (length, 1)) of the system above."""
    rng = np.random.default_rng(seed)
    t = np.arange(length) * dt
    out = []
    for _ in range(n_seq):
        freq = rng.uniform(0.2, 1.0, 3)
        phase = rng.uniform(0.0, 2.0 * np.pi, 3)
        x = np.sin(2.0 * np.pi * freq[:, None] * t[None, :] + phase[:, None]).sum(0) / 2.0
        out.append((x[:, None], ar_filter(f_static(x), a)[:, None]))
    return out


def ar_filter(fx: np.ndarray, a: float) -> np.ndarray:
    """y(n) = fx(n) + a·y(n−1) from rest (y(−1) = 0), fx of shape (N,)."""
    y = np.empty(len(fx))
    prev = 0.0
    for n in range(len(fx)):
        prev = fx[n] + a * prev
        y[n] = prev
    return y


def with_true_past(seqs: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Stack sequences into (X, Y) with inputs [x(n), y(n−1)] (the oracle's view)."""
    X, Y = [], []
    for x, y in seqs:
        prev = np.vstack([[0.0], y[:-1]])
        X.append(np.hstack([x, prev]))
        Y.append(y)
    return np.concatenate(X), np.concatenate(Y)


def nmse(pred: np.ndarray, target: np.ndarray) -> float:
    """Mean squared error divided by the target's variance, averaged over outputs."""
    pred = np.asarray(pred).reshape(target.shape)
    return float(np.mean(np.mean((pred - target) ** 2, axis=0) / np.var(target, axis=0)))


# ---------------------------------------------------------------------------------
# Two-input autoregressive systems y(n) = f(x(n)) + a·y(n−1): the streamed-defaults
# benchmark of the recurrence (docs/algorithm/rlwpr.md §6). "ar2" is the system the
# recurrent rule is measured on; "ar2_heldout" (another f, another pole) only checks it
# and was never used to choose anything.


def f_ar2(x: np.ndarray) -> np.ndarray:
    """f of the "ar2" system: sin(2·x1)·cos(x2) + 0.5·x2 (x: (N, 2))."""
    return np.sin(2.0 * x[:, 0]) * np.cos(x[:, 1]) + 0.5 * x[:, 1]


def f_ar2_heldout(x: np.ndarray) -> np.ndarray:
    """f of the "ar2_heldout" system: tanh(2·x1 − x2) + 0.3·x1² (x: (N, 2))."""
    return np.tanh(2.0 * x[:, 0] - x[:, 1]) + 0.3 * x[:, 0] ** 2


#: name → (f, pole a)
AR_SYSTEMS = {"ar2": (f_ar2, 0.7), "ar2_heldout": (f_ar2_heldout, 0.85)}


def smooth_inputs(rng: np.random.Generator, length: int, n_in: int, dt: float = 0.02
                  ) -> np.ndarray:
    """Smooth random input paths (length, n_in): per input a sum of three sines with
    random frequencies in 0.1-0.8 Hz, phases and amplitudes (range about ±1.5)."""
    t = np.arange(length) * dt
    freq = rng.uniform(0.1, 0.8, (n_in, 3))
    phase = rng.uniform(0.0, 2.0 * np.pi, (n_in, 3))
    amp = rng.uniform(0.3, 0.7, (n_in, 3))
    arg = 2.0 * np.pi * freq[:, :, None] * t[None, None, :] + phase[:, :, None]
    return (amp[:, :, None] * np.sin(arg)).sum(1).T.copy()


def ar_sequences(system: str, n_seq: int, length: int = 400, seed: int = 0,
                 dt: float = 0.02) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n_seq`` trajectories (X (length, 2), Y (length, 1)) of the named system of
    :data:`AR_SYSTEMS`, y(n) = f(x(n)) + a·y(n−1), each from rest (y(−1) = 0)."""
    f, a = AR_SYSTEMS[system]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_seq):
        x = smooth_inputs(rng, length, 2, dt)
        out.append((x, ar_filter(f(x), a)[:, None]))
    return out


def stream(model, seqs, passes: int = 1):
    """Learn the way an on-line learner does: ``update()`` sample by sample along every
    trajectory of ``seqs``, ``reset()`` before each; ``passes`` times. Returns the model."""
    for _ in range(passes):
        for X, Y in seqs:
            model.reset()
            for i in range(len(X)):
                model.update(X[i], Y[i])
    return model
