"""What a new user hit in the first hour (second round), each through the CLI's entry point
``rlwpr.cli.main`` or the public API, as the user met it."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from rlwpr import LWPR, RLWPR, SSGPR
from rlwpr.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _one_line(err: str) -> str:
    lines = [s for s in err.splitlines() if s.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture(scope="module")
def data_file(tmp_path_factory):
    pytest.importorskip("pinocchio")
    from rlwpr.datasets import make_dataset, save_dataset

    path = tmp_path_factory.mktemp("first_hour") / "puma.npz"
    save_dataset(path, make_dataset(1500, seed=0, n_test=300))
    return path


@pytest.fixture(scope="module")
def models(data_file, tmp_path_factory):
    """An SSGPR (SSGPR.save), an LWPR (model.save) and the LWPR as C-library files."""
    from rlwpr.datasets import load_dataset

    tr = load_dataset(data_file).train
    X, Y = tr.inputs(), tr.targets()
    d = tmp_path_factory.mktemp("models")
    gp = SSGPR(18, 6, n_features=20, length_scales=X.std(axis=0) * 3 + 1e-3, seed=0)
    gp.fit(X, Y)
    gp.save(d / "own_ssgpr.npz")
    lw = LWPR(18, 6, init_D=0.5, w_gen=0.2).fit(X, Y, epochs=1, seed=0)
    lw.save(d / "lwpr.npz")
    lw.save(d / "lwpr.bin", format="lwpr-binary")
    lw.save(d / "lwpr.xml", format="lwpr-xml")
    return d


def test_evaluate_reads_every_file_load_reads(models, data_file, capsys):
    """SSGPR.save files and the C library's files are model files for evaluate/rules."""
    for name in ("own_ssgpr.npz", "lwpr.npz", "lwpr.bin", "lwpr.xml"):
        assert main(["evaluate", str(models / name), str(data_file)]) == 0, name
        out = capsys.readouterr().out
        assert "test  nMSE" in out, (name, out)
    for name in ("lwpr.bin", "lwpr.xml"):
        assert main(["rules", str(models / name), "--top", "2"]) == 0, name
        assert "R1 (RF" in capsys.readouterr().out


def test_rules_of_an_ssgpr_says_it_has_none(models, capsys):
    assert main(["rules", str(models / "own_ssgpr.npz")]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "SSGPR" in line and "no fuzzy rules" in line and "not an rlwpr file" not in line


def test_a_data_set_or_junk_is_still_not_a_model(data_file, tmp_path, capsys):
    assert main(["rules", str(data_file)]) == 2
    assert "is an rlwpr data set file" in _one_line(capsys.readouterr().err)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"hello, not a model")
    assert main(["evaluate", str(junk), str(data_file)]) == 2
    assert "neither an .npz archive nor an LWPR C-library file" in _one_line(
        capsys.readouterr().err)


def test_rlwpr_fit_with_x_y_says_it_takes_trajectories():
    X, y = np.random.default_rng(0).random((50, 2)), np.zeros(50)
    net = RLWPR(2, 1)
    for args in ((X, y), ([(X, y[:, None])], y)):
        with pytest.raises(ValueError, match=r"list of trajectories.*fit\(\[\(X, Y\)\]\)"):
            net.fit(*args)
    assert net.n_data == 0


def test_dataset_minimum_samples_without_test(tmp_path, capsys):
    """--samples 100 is the documented minimum: it works, with no word of a --test never
    given; the progress counts 1 kHz steps and says so."""
    from rlwpr.datasets import load_dataset

    pytest.importorskip("pinocchio")
    out = tmp_path / "p.npz"
    assert main(["dataset", "--out", str(out), "--samples", "100"]) == 0
    err = capsys.readouterr().err
    assert "--test" not in err.replace("--test N for one", "")
    assert "1000 steps of the 1 kHz control loop" in err and "no test split" in err
    ds = load_dataset(out)
    assert len(ds.train) == 100 and len(ds.test) == 0
    assert main(["dataset", "--out", str(out), "--samples", "150", "--test", "50"]) == 2
    assert _one_line(capsys.readouterr().err).startswith("rlwpr dataset: error: --test 50")


@pytest.mark.parametrize("argv", [["dataset", "--out", "{d}/p.csv", "--samples", "100"],
                                  ["train", "{data}", "--out", "{d}/m.txt"]])
def test_out_must_be_named_npz(argv, data_file, tmp_path, capsys):
    argv = [a.format(d=tmp_path, data=data_file) for a in argv]
    assert main(argv) == 2
    line = _one_line(capsys.readouterr().err)
    assert "give a name ending in .npz" in line
    assert os.listdir(tmp_path) == []


def test_one_label_is_refused(models, capsys):
    assert main(["rules", str(models / "lwpr.npz"), "--labels", "LOW"]) == 2
    assert "at least two labels" in _one_line(capsys.readouterr().err)
    assert main(["rules", str(models / "lwpr.npz"), "--labels", "LOW,HIGH", "--top", "1"]) == 0


@pytest.mark.parametrize("argv", [["dataset", "--samples", "5", "--out", "x.npz"],
                                  ["frobnicate"], ["train"], ["rules", "--top", "0", "m.npz"]])
def test_argparse_errors_are_one_line(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    line = _one_line(capsys.readouterr().err)
    assert line.startswith("rlwpr") and ": error: " in line and "usage:" not in line


def test_help_texts(capsys):
    for argv in (["--help"], ["reproduce", "--help"], ["rules", "--help"], ["demo", "--help"]):
        with pytest.raises(SystemExit):
            main(argv)
        out = capsys.readouterr().out
        assert "``" not in out and ":mod:" not in out, argv
        if argv[0] in ("--help", "reproduce"):
            assert "E4" in out and "peers" in out, argv
    cli_md = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    from rlwpr.cli import COMMANDS

    rows = re.findall(r"^\| `(\w+)", cli_md, flags=re.M)
    assert sorted(rows) == sorted(COMMANDS)
    assert "E1-E3 and" not in cli_md.replace("E1-E3, E4", "")


def test_sweep_paths_are_joined(tmp_path, data_file, capsys, monkeypatch):
    pytest.importorskip("distributed")
    import rlwpr.sweep as sw

    grid = tmp_path / "grid.json"
    grid.write_text('{"learner": "lwpr", "params": {"init_D": [0.5]}, "seeds": [0]}')
    monkeypatch.setattr(sw, "run_sweep", lambda *a, **k: sw.SweepResult([], 0, 0, []))
    assert main(["sweep", str(data_file), "--grid", str(grid), "--out",
                 str(tmp_path / "sweep") + "/", "--no-plot"]) == 0
    out = capsys.readouterr().out
    assert "results.csv" in out and "//" not in out


def test_ctrl_c_of_dataset_says_whether_a_file_was_there(tmp_path, capsys, monkeypatch):
    pytest.importorskip("pinocchio")
    import rlwpr.datasets

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(rlwpr.datasets, "make_dataset", interrupted)
    out = tmp_path / "big.npz"
    assert main(["dataset", "--out", str(out), "--samples", "1000", "--quiet"]) == 130
    err = capsys.readouterr().err
    assert "big.npz not created" in err and "unchanged" not in err and not out.exists()
    out.write_bytes(b"old")
    assert main(["dataset", "--out", str(out), "--samples", "1000", "--quiet"]) == 130
    assert "big.npz unchanged" in capsys.readouterr().err and out.read_bytes() == b"old"


def test_example_urdf_is_installed_with_the_package():
    pytest.importorskip("pinocchio")
    import rlwpr
    from rlwpr.robots import example_urdf, from_urdf

    path = Path(example_urdf("planar2"))
    assert path.is_file() and path.is_relative_to(Path(rlwpr.__file__).parent)
    assert '"robots/data/*.urdf"' in (ROOT / "pyproject.toml").read_text()  # package data
    assert len(from_urdf(path).poses["qz"]) == 2
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert 'from_urdf("examples/' not in readme
    with pytest.raises(ValueError, match="available: planar2"):
        example_urdf("puma")
