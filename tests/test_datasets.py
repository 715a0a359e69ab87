"""Data sets: generation (seeded, split by movements, documented fields) and the file format."""

from __future__ import annotations

import argparse
import json
import zipfile

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from rlwpr.datasets import (
    FIELDS,
    Dataset,
    load_dataset,
    make_dataset,
    plan_movement_lengths,
    save_dataset,
)
from rlwpr.robots import puma560
from rlwpr.sim import shrunk_limits

N, N_TEST = 2000, 500


@pytest.fixture(scope="module")
def ds():
    return make_dataset(n_samples=N, seed=3, n_test=N_TEST)


def test_reproducible_with_seed(ds):
    again = make_dataset(n_samples=N, seed=3, n_test=N_TEST)
    for k in FIELDS:
        np.testing.assert_array_equal(ds[k], again[k], err_msg=k)
    other = make_dataset(n_samples=N, seed=4, n_test=N_TEST)
    assert not np.array_equal(ds.q_d, other.q_d)


def test_sizes_and_split_by_whole_movements(ds):
    assert len(ds) == N and len(ds.train) == N - N_TEST and len(ds.test) == N_TEST
    assert set(ds.train.movements).isdisjoint(ds.test.movements)
    assert len(ds.test.movements) >= 2 and len(ds.train.movements) >= 5
    # movements are contiguous runs of samples, each 1-3 s at 100 Hz, one split label each
    mv = ds.movement
    assert np.all(np.diff(mv) >= 0) and np.array_equal(np.unique(mv), np.arange(mv[-1] + 1))
    lengths = np.bincount(mv)
    assert lengths.min() >= 100 and lengths.max() <= 300
    for m in np.unique(mv):
        assert len(np.unique(ds.is_test[mv == m])) == 1
    np.testing.assert_allclose(np.diff(ds.t), 0.01, atol=1e-12)
    assert ds.generation["n_test"] == N_TEST and ds.generation["seed"] == 3


def test_fields_are_what_the_docs_say(ds):
    robot = puma560()
    # targets inside the joint limits shrunk by 10 %
    lim = shrunk_limits(robot.qlim, 0.1)
    assert np.all(ds.q_d >= lim[0] - 1e-12) and np.all(ds.q_d <= lim[1] + 1e-12)
    # tau_ff: eq. 3 (gravity-free RNE incl. armature and viscous) on the desired state
    np.testing.assert_allclose(ds.tau_ff, robot.feedforward(ds.q_d, ds.qd_d, ds.qdd_d),
                               atol=1e-9)
    np.testing.assert_allclose(ds.g, robot.gravity(ds.q), atol=1e-12)
    # applied torque = tau_FF (nominal = plant here) + K_P e + K_D ė + g(q)  (eq. 1-2)
    kp, kd = np.array(ds.generation["kp"]), np.array(ds.generation["kd"])
    fb = kp * (ds.q_d - ds.q) + kd * (ds.qd_d - ds.qd)
    np.testing.assert_allclose(ds.tau, ds.tau_ff + fb + ds.g, atol=1e-9)
    # measured acceleration is the plant's under the applied torque
    np.testing.assert_allclose(ds.qdd, robot.forward_dynamics(ds.q, ds.qd, ds.tau), atol=1e-8)
    # closed-loop tracking with the exact feed-forward is tight but not trivial
    err = np.abs(ds.q - ds.q_d).max()
    assert 1e-7 < err < 2e-3


def test_accessors(ds):
    assert ds.inputs().shape == (N, 18)
    np.testing.assert_array_equal(ds.inputs("q_d, qd_d")[:, 6:], ds.qd_d)
    np.testing.assert_array_equal(ds.targets(), ds.tau_ff)
    assert ds.test.inputs(["q", "qd", "qdd"]).shape == (N_TEST, 18)
    assert ds.train.generation["subset"] == "train"
    with pytest.raises(ValueError, match="unknown joint-space field 'qq'"):
        ds.inputs("q_d,qq")
    with pytest.raises(ValueError):
        ds.inputs("t")
    with pytest.raises(ValueError):
        ds.q_d[0, 0] = 1.0  # read-only


def test_plan_movement_lengths():
    rng = np.random.default_rng(0)
    for total in (100, 101, 299, 301, 5000, 45000):
        k = plan_movement_lengths(rng, total)
        assert k.sum() == total and k.min() >= 100 and k.max() <= 300
    with pytest.raises(ValueError, match="at least 100"):
        plan_movement_lengths(rng, 99)
    with pytest.raises(ValueError, match="n_test"):
        make_dataset(n_samples=1000, n_test=1000)


# ---------------------------------------------------------------- file format


def test_round_trip_is_exact(ds, tmp_path):
    path = tmp_path / "d.npz"
    save_dataset(path, ds)
    back = load_dataset(path)
    for k in FIELDS:
        assert back[k].dtype == ds[k].dtype
        np.testing.assert_array_equal(back[k], ds[k], err_msg=k)
    assert dict(back.generation) == dict(ds.generation)
    with np.load(path, allow_pickle=False) as z:
        header = json.loads(str(z["header"]))
    assert header["format"] == "rlwpr-dataset" and header["version"] == 2
    assert header["fields"]["tau_ff"]["units"] == "N m"
    assert header["fields"]["tau_ff"]["source"] == "simulated"
    assert header["defaults"] == {"inputs": "q_d,qd_d,qdd_d", "target": "tau_ff"}
    assert header["n_samples"] == N


def test_version_1_files_still_load(ds, tmp_path):
    """A PUMA set written by rlwpr 0.2 (format version 1: no source, no defaults) loads
    with the same arrays, the PUMA defaults and the fields' provenance filled in."""
    header = ds.header()
    old = {"format": "rlwpr-dataset", "version": 1, "n_samples": N, "n_joints": 6,
           "fields": {k: {kk: v[kk] for kk in ("description", "units", "shape", "dtype")}
                      for k, v in header["fields"].items()},
           "generation": dict(ds.generation), "rlwpr_version": "0.2.0"}
    path = tmp_path / "v1.npz"
    _write_npz(path, old, {k: np.asarray(v) for k, v in ds.data.items()})
    back = load_dataset(path)
    for k in FIELDS:
        np.testing.assert_array_equal(back[k], ds[k], err_msg=k)
    assert dict(back.defaults) == {"inputs": "q_d,qd_d,qdd_d", "target": "tau_ff"}
    assert back.fields["qd"].source == "simulated"


def _write_npz(path, header, arrays):
    np.savez(path, header=np.array(json.dumps(header)), **arrays)


def test_corrupt_or_foreign_files_raise_value_error(ds, tmp_path):
    good = tmp_path / "good.npz"
    save_dataset(good, ds)
    raw = good.read_bytes()

    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"this is not a data set" * 10)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(raw[: len(raw) // 2])
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.arange(3))
    header = ds.header()
    arrays = {k: np.asarray(v) for k, v in ds.data.items()}
    wrong_version = tmp_path / "v3.npz"
    _write_npz(wrong_version, {**header, "version": 3}, arrays)
    wrong_format = tmp_path / "fmt.npz"
    _write_npz(wrong_format, {**header, "format": "other"}, arrays)
    missing = tmp_path / "missing_field.npz"
    _write_npz(missing, header, {k: v for k, v in arrays.items() if k != "tau"})
    bad_rows = tmp_path / "rows.npz"
    _write_npz(bad_rows, {**header, "n_samples": N + 1}, arrays)
    nan = tmp_path / "nan.npz"
    arr_nan = dict(arrays, q=np.where(arrays["q"] > 0, np.nan, arrays["q"]))
    _write_npz(nan, header, arr_nan)
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, header=np.array([{"format": "rlwpr-dataset"}], dtype=object), **arrays)
    not_json = tmp_path / "notjson.npz"
    np.savez(not_json, header=np.array("{not json"), **arrays)
    damaged = tmp_path / "damaged.npz"
    b = bytearray(raw)
    with zipfile.ZipFile(good) as zf:
        info = zf.getinfo("q.npy")
    start = info.header_offset + 30 + len(info.filename) + 200
    b[start : start + 64] = bytes(64)
    damaged.write_bytes(bytes(b))

    cases = {
        junk: r"not an \.npz \(zip\) archive",
        truncated: "corrupt|not a valid",
        foreign: "no 'header'",
        wrong_version: "version 3 is not supported",
        wrong_format: "format is 'other'",
        missing: r"missing \['tau'\]",
        bad_rows: "n_samples",
        nan: "NaN",
        pickled: "not a valid|corrupt",
        not_json: "not valid JSON",
        damaged: "corrupt|not a valid",
        tmp_path / "absent.npz": "no such file",
    }
    for path, match in cases.items():
        with pytest.raises(ValueError, match=match):
            load_dataset(path)


def test_dataset_rejects_inconsistent_arrays(ds):
    arrays = {k: np.asarray(v) for k, v in ds.data.items()}
    with pytest.raises(ValueError, match="dtype"):
        Dataset(dict(arrays, movement=arrays["movement"].astype(float)))
    with pytest.raises(ValueError, match="shape"):
        Dataset(dict(arrays, q=arrays["q"][:-1]))


# ------------------------------------------------------------------------ CLI


def test_cli_dataset_command(tmp_path, capsys):
    from rlwpr.commands import dataset as cmd

    parser = argparse.ArgumentParser(prog="rlwpr")
    cmd.register(parser.add_subparsers())
    out = tmp_path / "cli.npz"
    args = parser.parse_args(
        ["dataset", "--out", str(out), "--samples", "300", "--test", "100", "--seed", "5",
         "--quiet"]
    )
    assert args.func(args) == 0
    got = load_dataset(out)
    assert len(got) == 300 and len(got.test) == 100 and got.generation["seed"] == 5
    assert capsys.readouterr().out == ""
    with pytest.raises(SystemExit) as exc:  # refused while parsing, before any simulation
        parser.parse_args(["dataset", "--out", str(out), "--samples", "50", "--quiet"])
    assert exc.value.code == 2
    assert "[100, 10000000] (at least one movement)" in capsys.readouterr().err
