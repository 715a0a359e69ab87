"""LWPR's compiled kernels against a plain reference written from lwpr.md (tests/lwpr_reference.py).

The C library's traces (test_reference_c.py) cover the default path: diagonal
metric, no meta-learning, Gaussian kernel. These streams cover what they do
not — full distance metric, meta-learning of the learning rates, the bisquare
kernel with heavy pruning, a single input (one projection) — against an
implementation organised differently (one object per RF, matrix expressions),
update by update. Fast forgetting (init_lambda 0.99) makes the metric update,
the leverage h > 1 and rate halvings happen within a few hundred updates.
"""

from __future__ import annotations

import numpy as np
import pytest

import lwpr_reference as ref
from rlwpr import LWPR

FAST = {"init_lambda": 0.99, "final_lambda": 0.999, "tau_lambda": 0.99}
CASES = {  # n, updates, parameters, what the stream must exercise
    "full metric, meta": (3, 150, {"diag_only": False, "meta": True, "init_D": 1.0,
                                   "init_alpha": 20.0, "w_gen": 0.3, **FAST},
                          {"h>1", "meta", "rotated", "halving"}),
    "bisquare, meta, pruning": (2, 400, {"kernel": "bisquare", "meta": True, "init_D": 3.0,
                                         "init_alpha": 20.0, "w_gen": 0.3, "w_prune": 0.5,
                                         **FAST}, {"meta", "pruning"}),
    "one input, pruning": (1, 400, {"init_D": 10.0, "w_gen": 0.2, "w_prune": 0.5, **FAST},
                           {"pruning"}),
}


def _stream(n, N, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (N, n))
    y = np.sin(2 * X[:, 0]) + 0.5 * np.cos(3 * X[:, -1])
    if n > 1:
        y = y + X[:, 0] * X[:, 1]
    return X, y + 0.05 * rng.standard_normal(N)


@pytest.mark.parametrize("case", list(CASES))
def test_kernels_match_plain_reference(case):
    n, N, p, claims = CASES[case]
    X, y = _stream(n, N)
    ref.STATS.update(h_max=0.0, metric_steps=0, halvings=0)
    m = LWPR(n, 1, **p)
    r = ref.SubModel(n, **p)
    for t in range(N):
        got = m.update(X[t], y[t])[0]
        want = r.update(X[t], y[t])
        assert m.num_rfs[0] == len(r.rfs), f"RF counts differ at update {t + 1}"
        assert abs(got - want) < 1e-9, (t + 1, got, want)
    P = np.random.default_rng(1).uniform(-1, 1, (50, n))
    np.testing.assert_allclose(m.predict(P)[:, 0], [r.predict(x) for x in P], atol=1e-9)
    rfs = m.receptive_fields(0)
    np.testing.assert_allclose(rfs["M"], np.array([rf.M for rf in r.rfs]), rtol=1e-8,
                               atol=1e-12)
    np.testing.assert_allclose(rfs["alpha"], np.array([rf.alpha for rf in r.rfs]),
                               rtol=1e-8)
    assert m.n_pruned[0] == r.n_pruned
    # the stream exercised what it is for
    assert ref.STATS["metric_steps"] > 100
    if "h>1" in claims:
        assert ref.STATS["h_max"] > 1.0  # 1 − h < 0 occurred (no clamp)
    if "halving" in claims:
        assert ref.STATS["halvings"] > 0  # the too-large-step rule fired
    if "meta" in claims:
        a = rfs["alpha"][:, np.triu(np.ones((n, n), dtype=bool))]
        assert np.ptp(a) > 1.0  # rates were adapted
    if "rotated" in claims:
        assert np.abs(np.triu(rfs["M"], 1)).max() > 1e-3
    if "pruning" in claims:
        assert r.n_pruned > 3
