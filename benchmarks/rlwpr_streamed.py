"""RLWPR streamed with ``update()`` and its defaults, against LWPR (prints markdown).

    python benchmarks/rlwpr_streamed.py [--quick] [--fixed-metric] [ar2] [ar2_heldout]

The two-input autoregressive systems of :mod:`rlwpr.problems.dynamic`:
``ar2`` (y(n) = sin(2x1)·cos(x2) + 0.5·x2 + 0.7·y(n−1)) and the held-out
``ar2_heldout`` (tanh(2x1 − x2) + 0.3·x1² + 0.85·y(n−1), used only to check,
never to choose a default). 60 training trajectories of 400 samples (test: 20),
3 passes, ``init_D=10``, ``w_gen=0.2``, everything else default. RLWPR rows:
``update()`` along each trajectory with ``reset()`` between them (the on-line
situation, no ``fit``), unless the row says ``fit``; test nMSE free-running
(the network's own past output fed back) and series-parallel (the true past
output fed in). LWPR: ``fit`` on shuffled samples (its best presentation) with
the same norms as the RLWPR row it stands beside (``norm_in``/``norm_out``
None in a stream mean 1 unless the network estimates them, see the rows).

"Scalings": norm_in / norm_out None (streamed: estimated from the first
``norm_warmup`` samples, about the data's standard deviation σ), σ, 10× and 0.1× of
it; ``init_D`` is given in normalised units, so it is scaled with (norm_in / σ)²
(``init_D = 10·(norm_in/σ)²``, 10 where norm_in is None) to keep the receptive
fields the same in data units: what is compared is the recurrence, not LWPR's own
dependence on the width of its receptive fields. (Until release 0.3 the scaling was
``10·norm_in²``, right when None meant norms of 1; with the streamed warm-up it gave
the None rows receptive fields 1/σ² ≈ 2.7× narrower in D than the σ rows.)

``--fixed-metric``: every network (LWPR and RLWPR) with ``update_D=False``, so the
receptive fields keep ``init_D`` (scaled as above) and LWPR's metric learning — whose
cost weighs the normalised error against a fixed ``penalty``, the one part of the
feed-forward network that depends on the norms — is out of the comparison: what is
left to vary with the scaling is the recurrent rule.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from rlwpr import LWPR, RLWPR
from rlwpr.problems.dynamic import ar_sequences, nmse, stream


def evaluate(model: RLWPR, test) -> tuple[float, float]:
    """(free-running, series-parallel) test nMSE."""
    Y = np.concatenate([s[1] for s in test])
    P = np.concatenate([model.predict_sequence(s[0]) for s in test])
    S = np.concatenate([model.predict_sequence(s[0], history=s[1]) for s in test])
    return nmse(P, Y), nmse(S, Y)


def scalings(X: np.ndarray, Y: np.ndarray) -> list[tuple[str, dict]]:
    sx, sy = X.std(0), Y.std(0)
    return [("None (streamed: 1)", {}),
            ("std", dict(norm_in=list(sx), norm_out=list(sy))),
            ("10 × std", dict(norm_in=list(10 * sx), norm_out=list(10 * sy))),
            ("0.1 × std", dict(norm_in=list(0.1 * sx), norm_out=list(0.1 * sy))),
            ("norm_out = std only", dict(norm_out=list(sy))),
            ("norm_out = 10 × std only", dict(norm_out=list(10 * sy)))]


def _d(kw: dict, sx: np.ndarray, D: float = 10.0) -> float:
    """init_D for the norms ``kw``: D in inputs normalised by their std ``sx``."""
    ni = kw.get("norm_in")
    return D if ni is None else D * float(np.mean(np.square(np.asarray(ni) / sx)))


def table(system: str, n_train: int = 60, n_test: int = 20, passes: int = 3,
          **common: object) -> None:
    train = ar_sequences(system, n_train, seed=1)
    test = ar_sequences(system, n_test, seed=2)
    X = np.concatenate([s[0] for s in train])
    Y = np.concatenate([s[1] for s in train])
    Xte = np.concatenate([s[0] for s in test])
    Yte = np.concatenate([s[1] for s in test])
    extra = f", {common}" if common else ""
    print(f"\n### {system}{extra}: test nMSE (train std x {np.round(X.std(0), 2)}, y "
          f"{np.round(Y.std(0), 2)})\n")
    print("| norms | LWPR | RLWPR streamed, free-running | series-parallel | ratio LWPR / RLWPR "
          "| RFs | s |")
    print("|---|---|---|---|---|---|---|")
    for name, kw in scalings(X, Y):
        D = _d(kw, X.std(0))
        lw = LWPR(2, 1, init_D=D, w_gen=0.2, **kw, **common).fit(X, Y, epochs=passes)
        e_lw = nmse(lw.predict(Xte), Yte)
        t = time.perf_counter()
        r = stream(RLWPR(2, 1, init_D=D, w_gen=0.2, **kw, **common), train, passes)
        fr, sp = evaluate(r, test)
        print(f"| {name} | {e_lw:.2e} | {fr:.2e} | {sp:.2e} | {e_lw / fr:.1f} | "
              f"{r.num_rfs[0]} | {time.perf_counter() - t:.1f} |", flush=True)
    for name, kw in (("gate_margin=None", dict(gate_margin=None)),
                     ("recurrence=global", dict(recurrence="global"))):
        r = stream(RLWPR(2, 1, init_D=10.0, w_gen=0.2, **kw, **common), train, passes)
        fr, sp = evaluate(r, test)
        print(f"| streamed, {name} | — | {fr:.2e} | {sp:.2e} | — | {r.num_rfs[0]} | — |")
    for pres in ("sequences", "samples"):
        t = time.perf_counter()
        r = RLWPR(2, 1, init_D=10.0, w_gen=0.2, **common).fit(train, epochs=passes,
                                                              presentation=pres)
        fr, sp = evaluate(r, test)
        print(f"| fit(presentation={pres!r}), norms estimated | — | {fr:.2e} | {sp:.2e} | — | "
              f"{r.num_rfs[0]} | {time.perf_counter() - t:.1f} |", flush=True)


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    names = [a for a in sys.argv[1:] if not a.startswith("--")] or ["ar2", "ar2_heldout"]
    common = {"update_D": False} if "--fixed-metric" in sys.argv else {}
    for s in names:
        table(s, *((20, 8, 2) if quick else (60, 20, 3)), **common)
