"""LWPR against the reference LWPR C library (lwpr.md: its behaviour is normative).

The traces in tests/data/lwpr-c/ were recorded from the C library (Klanke,
Vijayakumar & Schaal, commit 4252d69, gcc -O3, one thread): the sample stream,
every parameter that was set, the RF counts after every update, what
``lwpr_update`` returned, and predictions on probe points at checkpoints. An
``LWPR`` built with the same parameters — and otherwise its defaults — must
replay them: equal RF counts at every update and outputs within 1e-6 of
norm_out (a faithful implementation differs by rounding only, ~1e-8).

* S1_cross_prune: 2-D cross, 8,000 updates, w_prune 0.4 (hundreds of prunes,
  many ties of trace(D)).
* S2_puma_project_D0.1: 18-D → 6 PUMA 560 inverse dynamics, 2,000 updates,
  init_D 0.1 (leave-one-out leverage h > 1 after ~200 updates; projections added).
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from rlwpr import LWPR

DATA = os.path.join(os.path.dirname(__file__), "data", "lwpr-c")
TOL = 1e-6  # |difference| / norm_out


def _load(name: str) -> dict:
    z = np.load(os.path.join(DATA, name + ".npz"), allow_pickle=False)
    return {k: z[k] for k in z.files}


def replay(name: str, **override) -> dict:
    """Feed the trace's stream to an LWPR with its parameters; compare as it goes."""
    z = _load(name)
    params = json.loads(str(z["params"]))
    X, Y, no = z["X"], z["Y"], z["norm_out"]
    m = LWPR(X.shape[1], Y.shape[1], **{**params, **override},
             norm_in=z["norm_in"], norm_out=no)
    checkpoints = {int(k) for k in z["checkpoints"]}
    counts = np.empty(z["counts"].shape, dtype=np.int64)
    y_upd = np.empty(Y.shape)
    probe_err = {}
    for t in range(len(X)):
        m.update(X[t], Y[t], out=y_upd[t])
        counts[t] = m.num_rfs
        if t + 1 in checkpoints:
            P = m.predict(z["probe"])
            probe_err[t + 1] = float(np.max(np.abs(P - z[f"pred_{t + 1}"]) / no))
    differ = np.flatnonzero((counts != z["counts"]).any(axis=1))
    return {"first_count_diff": int(differ[0]) + 1 if differ.size else None,
            "update_err": float(np.max(np.abs(y_upd - z["y_update"]) / no)),
            "probe_err": probe_err, "n_pruned": m.n_pruned, "model": m, "trace": z}


@pytest.mark.parametrize("name", ["S1_cross_prune", "S2_puma_project_D0.1"])
def test_replays_c_library_trace(name):
    r = replay(name)
    z = r["trace"]
    assert r["first_count_diff"] is None, (
        f"RF counts differ first at update {r['first_count_diff']}")
    assert r["update_err"] <= TOL, r["update_err"]
    assert set(r["probe_err"]) == {int(k) for k in z["checkpoints"]}
    assert max(r["probe_err"].values()) <= TOL, r["probe_err"]
    assert r["n_pruned"] == [int(v) for v in z["n_pruned"]]
    assert r["model"].num_rfs == [int(v) for v in z["counts"][-1]]


def test_traces_exercise_what_they_claim():
    """The traces really contain prunes, ties of trace(D) at prune time are part of
    S1 (the papers' rule then departs from the library), and S2 grows projections."""
    z1 = _load("S1_cross_prune")
    assert int(z1["n_pruned"][0]) > 100
    # the papers' reading of pruning is a different algorithm: the check must see it
    r = replay("S1_cross_prune", prune_rule="narrower")
    assert r["first_count_diff"] is not None
    s2 = replay("S2_puma_project_D0.1")["model"]
    n_reg = np.concatenate([s2.receptive_fields(j)["n_reg"] for j in range(s2.n_out)])
    assert n_reg.max() > 2  # projections were added (§5)
