"""Experiment E3 (adaptation by feedback error learning), reduced setting."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from rlwpr.experiments.e3 import (
    EXTRA_RUNS,
    PAPER_NMSE,
    RUNS,
    disturbances,
    e3_table,
    full_config,
    movement,
    nmse,
    paper_settings,
    plot_e3,
    quick_config,
    run_e3,
    train_offline_network,
)


@pytest.fixture(scope="module")
def quick():
    cfg = quick_config()
    net = train_offline_network(None, cfg)
    return cfg, net, run_e3(cfg, network=net)


def test_quick_e3_fel_beats_rne_and_offline(quick):
    cfg, net, res = quick
    R = cfg.repetitions
    for r in RUNS:
        assert res.nmse[r].shape == (R,) and res.nmse_joint[r].shape == (R, 6)
        assert np.all(np.isfinite(res.nmse[r])) and np.all(res.nmse[r] > 0)
        assert np.all((res.ff_share[r] > 0) & (res.ff_share[r] < 1))
    last = res.last_mean(4)
    # the requirement: FEL clearly below both others over the last repetitions
    assert last["RLWPR_FEL"] < 0.5 * min(last["RNE"], last["RLWPR_OFF"])
    # FEL improves with practice; RNE and OFF follow the disturbance (no trend)
    fel = res.nmse["RLWPR_FEL"]
    assert fel[-4:].mean() < 0.6 * fel[:2].mean()
    # the learned feed-forward supplies a larger share of the torque
    assert res.ff_share["RLWPR_FEL"][-1] > res.ff_share["RNE"][-1]
    # the off-line network is the plug-in: passed in, returned unchanged
    assert train_offline_network(net) is net
    assert res.info["fel_updates"] > 0
    # a ridge prior on the slopes of RFs created by FEL (rlwpr.control.fel); the
    # off-line network keeps its own init_S2
    assert res.info["fel_init_S2"] == cfg.fel_init_S2 == 1.0
    assert net.params["init_S2"] == 1e-10


def test_e3_reporting(quick, tmp_path):
    cfg, _net, res = quick
    table = e3_table(res, k=4)
    assert "RLWPR_FEL" in table and f"{PAPER_NMSE['RNE']:.4f}" in table
    assert len(table.splitlines()) > cfg.repetitions + 3
    path = plot_e3(res, str(tmp_path / "e3.png"))
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    s = res.summary(4)
    assert s["RNE"]["paper_nmse_rep50"] == 0.1667


def test_quick_e3_semiparametric_row_beats_rlwpr_fel(quick):
    """SEMIPARAMETRIC_FEL (the nominal model's parameters, gravity included, adapted by
    FEL): below RLWPR_FEL at every repetition from the 2nd, ≤ 1/3 of it at the last, and
    far below the nominal RNE at every one (issue 23's E3 targets, on the quick run)."""
    from rlwpr.experiments.e3 import GravityFree
    from rlwpr.experiments.report import e3_semiparametric_sentence

    cfg, _net, res = quick
    semi = run_e3(cfg, runs=("SEMIPARAMETRIC_FEL",)).nmse["SEMIPARAMETRIC_FEL"]
    fel, rne = res.nmse["RLWPR_FEL"], res.nmse["RNE"]
    assert np.all(semi[1:] < fel[1:]), (semi, fel)
    assert semi[-1] <= fel[-1] / 3 and np.all(semi < 0.3 * rne)
    text = e3_semiparametric_sentence(semi, fel)
    R = cfg.repetitions
    assert f"below RLWPR_FEL at {R - 1} of the {R - 1} repetitions from the 2nd;" in text
    assert f"{semi[-1] / fel[-1]:.2f} × RLWPR_FEL's {fel[-1]:.3e}" in text
    # the wrapper: the whole-torque model minus the nominal gravity, learning y + ĝ(q)
    from rlwpr.robots import puma560
    from rlwpr.semiparametric import SemiparametricDynamics

    r = puma560()
    x = np.r_[r.qn, np.full(6, 0.2), np.full(6, -0.1)]
    m = SemiparametricDynamics(r, residual=None)
    g = GravityFree(m, r)
    np.testing.assert_allclose(g.predict(x), m.predict(x) - r.gravity(r.qn), atol=1e-9)


def test_e3_semiparametric_sentence_is_computed_from_the_series():
    from rlwpr.experiments.report import e3_semiparametric_sentence

    text = e3_semiparametric_sentence([1.0, 1.0, 3.0, 1.0], [2.0, 2.0, 2.0, 4.0], 1.0, 0.98,
                                      True)
    assert "PUMA 560, gravity included, its" in text
    assert "adapted by FEL (gain 1, forgetting 0.98 per update);" in text
    assert "rep 1 1.000e+00 against RLWPR_FEL's 2.000e+00" in text
    assert "below RLWPR_FEL at 2 of the 3 repetitions from the 2nd (not at 3)" in text
    assert text.endswith("rep 4 1.000e+00, 0.25 × RLWPR_FEL's 4.000e+00.")


def test_e3_is_reproducible(quick):
    cfg, net, res = quick
    small = cfg.replace(repetitions=2)
    a = run_e3(small, network=net, runs=("RNE", "RLWPR_FEL"))
    b = run_e3(small, network=net, runs=("RNE", "RLWPR_FEL"))
    for r in a.runs:
        np.testing.assert_array_equal(a.nmse[r], b.nmse[r])
    # same seed -> same disturbances for every run, and a shorter run is a prefix of a longer
    np.testing.assert_array_equal(a.nmse["RNE"], res.nmse["RNE"][:2])
    np.testing.assert_array_equal(a.nmse["RLWPR_FEL"], res.nmse["RLWPR_FEL"][:2])
    m1, f1 = disturbances(cfg)
    m2, f2 = disturbances(small)
    np.testing.assert_array_equal(m1[:2], m2)
    np.testing.assert_array_equal(f1[:2], f2)
    assert np.all((m1 >= 0.5) & (m1 <= 2.5)) and np.all((f1 >= 1.25) & (f1 <= 1.75))
    # the network passed in is not modified by the runs
    before = (list(net.num_rfs), net.n_data)
    run_e3(small.replace(repetitions=1), network=net, runs=("RLWPR_FEL",))
    assert (list(net.num_rfs), net.n_data) == before


def test_movement_and_nmse():
    cfg = quick_config()
    traj = movement(cfg)
    assert traj.t_end == pytest.approx(cfg.move_duration + cfg.hold)
    q, qd, _ = traj(np.array([0.0, traj.t_end]))
    np.testing.assert_allclose(q[0], cfg.q_start)
    np.testing.assert_allclose(q[1], cfg.q_end)
    np.testing.assert_allclose(qd, 0.0, atol=1e-12)
    q_d = np.linspace(0, 1, 100)[:, None] * np.ones((1, 2))
    m, per = nmse(q_d + 0.1, q_d)
    np.testing.assert_allclose(per, 0.01 / q_d[:, 0].var())
    assert m == pytest.approx(per.mean())


def test_e3_sizes_come_from_paper_json():
    from rlwpr.experiments.reproduce import default_config

    cfg = default_config()
    full, quick = cfg["e3"]["settings"], {**cfg["e3"]["settings"],
                                          **cfg["quick"]["e3"]["settings"]}
    for c, want in ((full_config(), full), (quick_config(), quick)):
        for k in ("repetitions", "move_duration", "hold", "train_samples", "train_epochs"):
            assert getattr(c, k) == want[k], k
    assert quick_config().repetitions < full_config().repetitions
    assert quick_config(repetitions=3).repetitions == 3  # changes win
    assert paper_settings(True)["repetitions"] == quick["repetitions"]


def test_e3_result_to_dict(quick):
    import json

    cfg, _net, res = quick
    d = json.loads(json.dumps(res.to_dict(), allow_nan=True))
    assert d["config"]["repetitions"] == cfg.repetitions
    assert d["config"]["q_start"] == list(cfg.q_start)
    for key in ("nmse", "effort", "ff_share", "max_error"):
        assert set(d[key]) == set(RUNS)
        for r in RUNS:
            np.testing.assert_array_equal(d[key][r], getattr(res, key)[r])
    np.testing.assert_array_equal(d["nmse_joint"]["RNE"], res.nmse_joint["RNE"])
    np.testing.assert_array_equal(d["payload_mass"], res.payload_mass)
    assert d["summary"]["RLWPR_FEL"]["nmse_final"] == res.final()["RLWPR_FEL"]
    assert d["paper"] == PAPER_NMSE and d["info"]["fel_updates"] == res.info["fel_updates"]


def test_ssgpr_fel_row_runs():
    """The SSGPR feed-forward learning by FEL (issue 13's row of E3), one repetition,
    with an SSGPR given (hyper-parameters set by hand: the fit is slow for a unit test)."""
    from rlwpr import SSGPR
    from rlwpr.datasets import make_dataset

    assert EXTRA_RUNS == ("SSGPR_FEL", "SEMIPARAMETRIC_FEL")
    cfg = quick_config(repetitions=1, hold=0.1)
    ds = make_dataset(n_samples=800, seed=1, n_test=0)
    X, Y = ds.inputs("q_d,qd_d,qdd_d"), ds.targets()
    gp = SSGPR(18, 6, n_features=40, length_scales=X.std(axis=0) * 3.0,
               signal_var=1.0, noise_var=0.01, seed=0)
    gp.partial_fit(X, Y)
    before = gp.predict(X[:5])
    res = run_e3(cfg, runs=("RNE", "SSGPR_FEL"), ssgpr=gp)
    assert res.runs == ("RNE", "SSGPR_FEL") and "train" not in res.seconds
    assert np.all(np.isfinite(res.nmse["SSGPR_FEL"])) and res.info["ssgpr_fel_updates"] > 0
    assert np.all(res.ff_share["SSGPR_FEL"] > 0)
    np.testing.assert_array_equal(gp.predict(X[:5]), before)  # the run learns on a copy
