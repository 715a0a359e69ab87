"""E3's RLWPR_FEL with and without the ridge prior on RFs created on-line (A/B).

Runs only RLWPR_FEL of the full E3 configuration (``rlwpr.experiments.e3``)
from the same off-line network twice: with the library's ``init_S2 = 1e-10``
for the RFs FEL creates (``fel_init_S2=None``, as in 0.2.0) and with E3's
ridge prior ``fel_init_S2 = 1.0``. Prints, per setting, the joint-tracking
nMSE of each repetition or the torque-limit failure (when and which joint).

Measured (0.2.0 full run's networks, seed 0): with E3's own trainer the
setting without the prior fails 0.58 s into repetition 1 (joint 2, τ_FF
−339 N m), with it repetition 1 reaches 5.3e-4; with E1's network
(``--network report/rlwpr.npz --repetitions 50``) it fails at the first tick
of repetition 48 (joint 1, −155 N m), with the prior all 50 complete (7.0e-5 at
repetition 50). Explanation: ``docs/algorithm/puma560-and-experiments.md`` §4.

Usage: ``python benchmarks/e3_fel_new_rfs.py [--network FILE] [--repetitions R]``
(E3's own trainer by default, 1 repetition: about a minute).
"""

from __future__ import annotations

import argparse

from rlwpr import load
from rlwpr.experiments.e3 import full_config, run_e3, train_offline_network
from rlwpr.sim import SimulationError


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--network", help="an off-line RLWPR (12 -> 6) .npz, e.g. a report's "
                                     "rlwpr.npz (default: E3's own trainer)")
    p.add_argument("--repetitions", type=int, default=1)
    a = p.parse_args()
    cfg = full_config(repetitions=a.repetitions)
    net = load(a.network) if a.network else train_offline_network(None, cfg)
    for s2 in (None, 1.0):
        label = f"fel_init_S2={s2}"
        try:
            res = run_e3(cfg.replace(fel_init_S2=s2), network=net, runs=("RLWPR_FEL",))
        except SimulationError as exc:
            print(f"{label}: FAILED: {exc}".splitlines()[0])
            continue
        v = res.nmse["RLWPR_FEL"]
        print(f"{label}: completed {len(v)} repetitions; nMSE rep 1 {v[0]:.3e}, "
              f"rep {len(v)} {v[-1]:.3e}; RFs {res.info['network_rfs']} -> "
              f"{res.info['fel_network_rfs']}")


if __name__ == "__main__":
    main()
