"""benchmarks/rlwpr_guard.py: its per-output composition of the guard's rules is exact."""

from __future__ import annotations

import numpy as np

from rlwpr.data import import_log
from rlwpr.data.synthetic import synthetic_log, write_csv
from rlwpr.experiments.reproduce import load_config
from test_benchmark_args import _module


def test_rules_composed_per_output_equal_the_network_run_whole(tmp_path):
    """The benchmark composes a rule's test error output by output from two runs (every
    gate open, every gate closed). That is exact only if no output's prediction depends
    on another output's gates: a network with a mixed pattern, run whole, must give the
    composed errors; and the guard's verdict of fit is reproduced by set_gates."""
    mod = _module("rlwpr_guard")
    path = tmp_path / "log.csv"
    write_csv(path, synthetic_log(seconds=2.0, rate_hz=100.0, n_trajectories=4, seed=3))
    ds = import_log(str(path), test=0.3)
    _, tr, te = mod.partitions(ds, "time")[0]
    model, sets = mod.train(ds, tr, te, 1, load_config()["e1"])
    test = sets["test"]
    fit = mod._mse(model, test)  # as fit's guard left the gates
    mod.set_gates(model, np.array(model.recurrence_kept_))
    assert np.array_equal(mod._mse(model, test), fit)
    runs = {}
    for keep in (True, False):
        mod.set_gates(model, np.full(model.n_out, keep))
        runs[keep] = mod._mse(model, test)
    assert not np.array_equal(runs[True], runs[False])  # some recurrence is open at all
    mixed = np.arange(model.n_out) % 2 == 0
    mod.set_gates(model, mixed)
    np.testing.assert_allclose(mod._mse(model, test), np.where(mixed, runs[True], runs[False]),
                               rtol=1e-12)
