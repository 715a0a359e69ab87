"""``rlwpr import`` and :func:`rlwpr.data.import_log`: CSV, npz and ROS 1/2 bags into equal
data sets; cleaning (stale rows, jitter, gaps), the estimators, the split; bad input."""

from __future__ import annotations

import os

import numpy as np
import pytest

from rlwpr.cli import main
from rlwpr.data import ImportReport, estimator, import_log, load_dataset

HERE = os.path.dirname(os.path.abspath(__file__))


def _kuka() -> str | None:
    env = os.environ.get("RLWPR_KUKA_LWR")
    roots = [env] if env else [os.path.join(HERE, *up, "shared", "realdata", "kuka_lwr")
                               for up in ((os.pardir, os.pardir), (os.pardir,) * 3)]
    for r in roots:
        p = os.path.join(r, "kuka_lwr_log.csv")
        if os.path.exists(p):
            return p
    return None


KUKA = _kuka()
needs_kuka = pytest.mark.skipif(KUKA is None, reason="KUKA LWR log (shared/realdata/kuka_lwr, "
                                "or $RLWPR_KUKA_LWR) not present")


def _csv(path, header, rows):
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(repr(float(v)) if not isinstance(v, str) else v for v in r) + "\n")
    return str(path)


def _arm_rows(n=400, n_j=3, rate=100.0, seed=0):
    """A smooth n_j-joint movement: t, q, qd, tau (tau a made-up smooth function)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    w = rng.uniform(0.5, 2.0, n_j)
    q = np.sin(w * t[:, None])
    qd = w * np.cos(w * t[:, None])
    tau = 3 * np.sin(q) + 0.5 * qd
    return t, q, qd, tau


def _header(n_j, traj=False):
    return (["traj"] if traj else []) + ["t"] + [f"{p}{j + 1}" for p in ("q", "qd", "tau")
                                                for j in range(n_j)]


def _write_arm(path, n=400, n_j=3, **kw):
    t, q, qd, tau = _arm_rows(n, n_j, **kw)
    return _csv(path, _header(n_j), np.column_stack([t, q, qd, tau]))


# ------------------------------------------------------------------- formats agree


def _kuka_columns(rows=None):
    table = np.loadtxt(KUKA, delimiter=",", skiprows=1)
    if rows is not None:
        table = table[rows]
    return {"traj": table[:, 0], "t": table[:, 1], "q": table[:, 2:9], "qd": table[:, 9:16],
            "tau": table[:, 16:23]}


def _write_bag(path, cols, ros2: bool, topic="/joint_states", extra_topic=False):
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    JS = store.types["sensor_msgs/msg/JointState"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    names = [f"j{k + 1}" for k in range(cols["q"].shape[1])]
    if ros2:
        from rosbags.rosbag2 import Writer
        writer = Writer(path, version=9)
    else:
        from rosbags.rosbag1 import Writer
        writer = Writer(path)
    with writer as w:
        conn = w.add_connection(topic, JS.__msgtype__, typestore=store)
        if extra_topic:
            Str = store.types["std_msgs/msg/String"]
            c2 = w.add_connection("/chatter", Str.__msgtype__, typestore=store)
            w.write(c2, 1, (store.serialize_cdr if ros2 else store.serialize_ros1)(
                Str(data="x"), Str.__msgtype__))
        for i, t in enumerate(cols["t"]):
            ns = round(t * 1e9) + 1_700_000_000 * 10**9  # an absolute epoch time, as ROS has
            stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
            header = (Header(stamp=stamp, frame_id="") if ros2 else
                      Header(seq=i, stamp=stamp, frame_id=""))
            msg = JS(header=header,
                     name=names, position=cols["q"][i], velocity=cols["qd"][i],
                     effort=cols["tau"][i])
            ser = store.serialize_cdr(msg, JS.__msgtype__) if ros2 else store.serialize_ros1(
                msg, JS.__msgtype__)
            w.write(conn, ns, ser)
    return str(path)


def _assert_same(a, b):
    """Same fields to 1e-12 relative (+1e-12 absolute): a bag's stamps are integer
    nanoseconds, a CSV's decimal seconds, which moves q̈ = Δq̇/Δt by ~1e-13 relative."""
    assert list(a.data) == list(b.data)
    for k in a.data:
        if a[k].dtype.kind == "f":
            np.testing.assert_allclose(a[k], b[k], rtol=1e-12, atol=1e-12, err_msg=k)
        else:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    sa, sb = dict(a.generation["split"]), dict(b.generation["split"])
    assert sa.pop("t_split_s", 0) == pytest.approx(sb.pop("t_split_s", 0), rel=1e-12)
    assert sa == sb


@needs_kuka
def test_kuka_csv_and_npz_import_equal(tmp_path):
    cols = _kuka_columns()
    npz = tmp_path / "kuka.npz"
    np.savez(npz, **cols)
    a = import_log(KUKA, test=0.2)
    b = import_log(npz, test=0.2)
    _assert_same(a, b)
    assert a.n_joints == 7 and len(a.movements) == 10
    assert a.generation["split"]["test_trajectories"] == [8, 9]
    assert a.generation["stale_rows_dropped"] > 0  # the log's repeated rows at rest


@needs_kuka
def test_kuka_trajectory_as_csv_npz_ros1_ros2_equal(tmp_path):
    """One KUKA trajectory written as a CSV, an npz, a ROS 1 and a ROS 2 bag (absolute
    epoch stamps in the bags) imports into equal data sets, same time split."""
    pytest.importorskip("rosbags")
    cols = _kuka_columns(slice(0, 1200))
    assert np.all(cols["traj"] == 0)
    one = {k: v for k, v in cols.items() if k != "traj"}
    csv = _csv(tmp_path / "k.csv", _header(7), np.column_stack([one["t"], one["q"], one["qd"],
                                                                 one["tau"]]))
    np.savez(tmp_path / "k.npz", **one)
    bag1 = _write_bag(tmp_path / "k.bag", one, ros2=False)
    bag2 = _write_bag(tmp_path / "k2", one, ros2=True)
    sets = [import_log(p, test=0.3) for p in (csv, tmp_path / "k.npz", bag1, bag2)]
    for other in sets[1:]:
        _assert_same(sets[0], other)
    assert sets[0].generation["split"]["method"] == "last fraction of the time"
    # the ROS 2 bag also opens by its .db3 / .mcap file
    inner = next(f for f in os.listdir(bag2) if f.endswith((".db3", ".mcap")))
    _assert_same(sets[0], import_log(os.path.join(bag2, inner), test=0.3))


# ------------------------------------------------------------------- cleaning, split


def test_synthetic_arm_cleaning_counts_and_estimators(tmp_path):
    pytest.importorskip("pinocchio")
    from rlwpr.data.synthetic import synthetic_log, write_csv

    log = synthetic_log(4.0, 1000.0, seed=3, stale=0.02, jitter=0.2)
    path = tmp_path / "arm.csv"
    write_csv(path, log, trajectory=False)
    rep = ImportReport()
    ds = import_log(path, test=0.3, report=rep)
    n_stale = int(np.sum(np.all(log["q"][1:] == log["q"][:-1], axis=1)))
    assert n_stale > 40
    assert rep.stats["stale_rows_dropped"] == n_stale
    assert len(ds) == len(log["t"]) - n_stale
    assert ds.generation["jitter"]["max"] > 0.05
    assert abs(ds.generation["sample_rate_hz"] - 1000) < 5
    assert ds.fields["qdd"].source == "estimated" and "butter-causal" in ds.fields["qdd"].method
    assert ds.fields["qd"].source == "measured"
    # time split: the last 30 % is test, and its own movement
    assert ds.is_test[-1] and not ds.is_test[0]
    assert abs(ds.is_test.mean() - 0.3) < 0.01
    assert ds.movement[ds.is_test].min() > ds.movement[~ds.is_test].max()
    # every estimator is near the true q̈ (kept rows), the zero-phase ones closest
    keep = np.r_[True, ~np.all(log["q"][1:] == log["q"][:-1], axis=1)]
    true = log["qdd_true"][keep]

    def err(spec):
        d = import_log(path, estimator=spec)
        return float(np.mean(np.mean((d.qdd - true) ** 2, 0) / np.var(true, 0)))

    assert err("butter-causal") < 0.1
    assert err("savgol") < err("butter-causal")
    assert err("butter-zero-phase") < err("butter-causal")
    assert err("difference") > 1  # unfiltered: noise dominates at 1 kHz


def test_causal_estimator_uses_no_future_sample():
    t = np.arange(500) * 1e-3
    x = np.sin(3 * t)[:, None] + 0.01 * np.random.default_rng(0).standard_normal((500, 1))
    y = x.copy()
    y[300:] += 5.0  # change the future
    for spec, causal in (("butter-causal", True), ("butter-zero-phase", False),
                         ("savgol", False)):
        e = estimator(spec)
        same = np.allclose(e.derivative(t, x)[:300], e.derivative(t, y)[:300], atol=1e-12)
        assert same == causal == e.causal, spec


def test_estimator_recovers_a_known_derivative():
    t = np.arange(2000) * 1e-3
    x = np.sin(2 * np.pi * 0.5 * t)
    true = 2 * np.pi * 0.5 * np.cos(2 * np.pi * 0.5 * t)
    for spec in ("butter-zero-phase", "savgol", "difference"):
        d = estimator(spec).derivative(t, x)
        assert np.max(np.abs(d - true)[100:-100]) < 2e-3 * np.max(np.abs(true)), spec
    # the causal one lags by about its group delay (≈ 0.2/20 Hz = 10 ms), nothing worse
    d = estimator("butter-causal").derivative(t, x)
    lag = np.argmax(np.correlate(d[200:], true[200:1800], "valid"))
    assert 5 <= lag <= 15


def test_gap_splits_a_trajectory_and_several_trajectories_split_whole(tmp_path):
    t, q, qd, tau = _arm_rows(600, 2)
    keep = np.r_[0:250, 260:600]  # 10 missing samples: a gap
    p = _csv(tmp_path / "gap.csv", _header(2), np.column_stack([t, q, qd, tau])[keep])
    rep = ImportReport()
    ds = import_log(p, report=rep)
    assert rep.stats["gaps_split"] == 1 and len(ds.movements) == 2
    rows = np.column_stack([np.repeat([5, 7, 9], 200), np.tile(t[:200], 3), q[:600], qd[:600],
                            tau[:600]])
    p = _csv(tmp_path / "three.csv", _header(2, traj=True), rows)
    ds = import_log(p, test=0.3)
    assert ds.generation["split"]["test_trajectories"] == [9]
    assert ds.is_test.sum() == 200


def test_flags_name_other_columns(tmp_path, capsys):
    t, q, qd, tau = _arm_rows(300, 2)
    header = ["stamp", "pos_1", "pos_2", "vel_a", "vel_b", "trq1", "trq2"]
    p = _csv(tmp_path / "odd.csv", header, np.column_stack([t, q, qd, tau]))
    out = tmp_path / "d.npz"
    rc = main(["import", p, "--out", str(out), "--time", "stamp", "--q", "pos_",
               "--qd", "vel_a,vel_b", "--tau", "trq"])
    printed = capsys.readouterr().out
    assert rc == 0 and out.exists()
    assert "q <- pos_1..pos_2 (--q)" in printed and "time <- stamp" in printed
    ds = load_dataset(out)
    np.testing.assert_array_equal(ds.q, q)
    assert ds.defaults["target"] == "tau"


def test_only_q_logged_estimates_qd_too(tmp_path):
    t, q, _, tau = _arm_rows(500, 2)
    header = ["t", "q1", "q2", "tau1", "tau2"]
    ds = import_log(_csv(tmp_path / "q.csv", header, np.column_stack([t, q, tau])),
                    estimator="savgol")
    assert ds.fields["qd"].source == "estimated" and ds.fields["qdd"].source == "estimated"


# ------------------------------------------------------------------- bad input (CLI)


def _run_bad(tmp_path, capsys, args, match):
    out = tmp_path / "out.npz"
    rc = main(["import", *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert match in err, err
    assert not out.exists()
    assert not [f for f in os.listdir(tmp_path) if f.endswith(".tmp")]


def test_bad_csv_inputs_exit_2_and_write_nothing(tmp_path, capsys):
    t, q, qd, tau = _arm_rows(300, 3)
    no_tau = _csv(tmp_path / "notau.csv", ["t", "q1", "q2", "q3", "qd1", "qd2", "qd3"],
                  np.column_stack([t, q, qd]))
    _run_bad(tmp_path, capsys, [no_tau], "no joint torques")
    mism = _csv(tmp_path / "mism.csv", _header(3)[:-1], np.column_stack([t, q, qd, tau[:, :2]]))
    _run_bad(tmp_path, capsys, [mism], "different numbers of joints (q: 3 (q1..q3), qd: 3 "
             "(qd1..qd3), tau: 2 (tau1..tau2)): a column is missing")
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    _run_bad(tmp_path, capsys, [str(empty)], "empty file, or no header row")
    # a header alone: one line (numpy's "input contained no data" warning kept out)
    header = _csv(tmp_path / "header.csv", _header(3), np.empty((0, 10)))
    _run_bad(tmp_path, capsys, [header], "no data rows after the header")
    every = _csv(tmp_path / "allnan.csv", _header(3), np.full((20, 10), np.nan))
    _run_bad(tmp_path, capsys, [every], "20 row(s) with NaN or inf (lines 2, 3, 4, 5, 6 and "
             "15 more; columns q1, q2, q3, qd1, qd2, qd3, t, tau1 and 2 more)")
    rows = np.column_stack([t, q, qd, tau])
    rows[[10, 20, 30], 4] = np.nan
    nan = _csv(tmp_path / "nan.csv", _header(3), rows)
    _run_bad(tmp_path, capsys, [nan], "3 row(s) with NaN or inf (lines 12, 22, 32")
    rows = np.column_stack([t, q, qd, tau])
    rows[100, 0] = rows[50, 0]
    uns = _csv(tmp_path / "unsorted.csv", _header(3), rows)
    _run_bad(tmp_path, capsys, [uns], "time is not sorted")
    short = _csv(tmp_path / "short.csv", _header(3), np.column_stack([t, q, qd, tau])[:4])
    _run_bad(tmp_path, capsys, [short], "shorter than the butter-causal estimator's window")
    ragged = tmp_path / "ragged.csv"
    _write_arm(ragged, 50)
    with open(ragged, "a") as f:
        f.write("1.0,2.0\n")
    _run_bad(tmp_path, capsys, [str(ragged)], "line 52 has 2 values")
    _run_bad(tmp_path, capsys, [_write_arm(tmp_path / "a.csv"), "--q", "nope"],
             "--q nope: no column")
    _run_bad(tmp_path, capsys, [_write_arm(tmp_path / "a.csv"), "--estimator", "magic"],
             "unknown estimator 'magic'")
    _run_bad(tmp_path, capsys, [str(tmp_path / "absent.csv")], "no such file")
    (tmp_path / "x.json").write_text("{}")
    _run_bad(tmp_path, capsys, [str(tmp_path / "x.json")], "unknown log type")


def test_bad_npz_inputs_exit_2_and_write_nothing(tmp_path, capsys):
    t, q, qd, tau = _arm_rows(300, 2)
    q[[5, 6, 7], 1] = np.nan
    np.savez(tmp_path / "nan.npz", t=t, q=q, qd=qd, tau=tau)
    _run_bad(tmp_path, capsys, [str(tmp_path / "nan.npz")],
             "3 row(s) with NaN or inf (rows (from 0) 5, 6, 7; columns q)")
    np.savez(tmp_path / "one.npz", t=t, q=q[:, :1], qd=qd, tau=tau)
    _run_bad(tmp_path, capsys, [str(tmp_path / "one.npz")], "different numbers of joints "
             "(q: 1, qd: 2, tau: 2): a column is missing")
    (tmp_path / "empty.npz").write_bytes(b"")
    _run_bad(tmp_path, capsys, [str(tmp_path / "empty.npz")], "not an .npz (zip) archive")


def test_bag_without_the_topic_lists_topics(tmp_path, capsys):
    pytest.importorskip("rosbags")
    t, q, qd, tau = _arm_rows(100, 2)
    bag = _write_bag(tmp_path / "b.bag", {"t": t, "q": q, "qd": qd, "tau": tau}, ros2=False,
                     extra_topic=True)
    _run_bad(tmp_path, capsys, [bag, "--topic", "/arm/state"],
             "no sensor_msgs/JointState topic '/arm/state' (topics: /chatter, /joint_states)")
    _run_bad(tmp_path, capsys, [bag, "--joints", "j1,j9"], "joint(s) j9 not in the message")


def test_units_that_look_wrong_warn(tmp_path, capsys):
    t, q, qd, tau = _arm_rows(300, 2)
    p = _csv(tmp_path / "deg.csv", _header(2), np.column_stack([t, np.degrees(q) * 10, qd, tau]))
    rc = main(["import", p, "--out", str(tmp_path / "d.npz")])
    err = capsys.readouterr().err
    assert rc == 0
    assert "degrees" in err and "derivative of q is" in err


def test_ctrl_c_writes_nothing(tmp_path, capsys, monkeypatch):
    import rlwpr.data as data

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(data, "save_dataset", interrupted)
    out = tmp_path / "out.npz"
    rc = main(["import", _write_arm(tmp_path / "a.csv"), "--out", str(out)])
    assert rc == 130 and not out.exists()
    assert "no data set written" in capsys.readouterr().err


def test_online_derivative_equals_the_batch_causal_estimator():
    from rlwpr.data.derivatives import OnlineDerivative

    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.9e-3, 1.1e-3, 800))
    x = np.column_stack([np.sin(2 * t), np.cos(5 * t)]) + 1e-3 * rng.standard_normal((800, 2))
    batch = estimator("butter-causal").derivative(t, x)
    fs = 1.0 / float(np.median(np.diff(t)))
    on = OnlineDerivative(2, rate_hz=fs, cutoff_hz=20.0)
    steps = np.array([on.step(x[i], t[i] - t[i - 1] if i else 1.0).copy() for i in range(800)])
    np.testing.assert_allclose(steps, batch, rtol=1e-9, atol=1e-9)
