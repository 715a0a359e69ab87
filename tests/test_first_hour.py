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


# --------------------------------------------------------------------------- SSGPR preset
def test_linear_scale_is_the_model_on_scaled_inputs():
    """linear_scale = s on raw X is the same model as no scale on X / s (with the
    length-scales in raw units): the linear part no longer depends on the inputs' units."""
    rng = np.random.default_rng(0)
    s = np.array([0.01, 1.0, 100.0])
    U = rng.uniform(-1, 1, (400, 3))
    Y = np.column_stack([np.sin(2 * U[:, 0]) + U[:, 1], U[:, 2] - U[:, 0] ** 2])
    X = U * s
    a = SSGPR(3, 2, n_features=20, length_scales=0.8 * s, noise_var=1e-3, linear=True,
              linear_scale=s.tolist(), seed=1).fit(X, Y)
    b = SSGPR(3, 2, n_features=20, length_scales=0.8, noise_var=1e-3, linear=True,
              seed=1).fit(U, Y)
    Xt = rng.uniform(-1.5, 1.5, (50, 3))
    assert np.allclose(a.predict(Xt * s), b.predict(Xt), rtol=1e-8, atol=1e-10)
    raw = SSGPR(3, 2, n_features=20, length_scales=0.8 * s, noise_var=1e-3, linear=True,
                seed=1).fit(X, Y)  # without the scale the linear prior depends on units
    assert not np.allclose(raw.predict(Xt * s), b.predict(Xt), rtol=1e-3)
    for bad in ({"linear_scale": [1.0, 2.0]}, {"linear_scale": [1.0, -1.0, 1.0]},
                {"linear_scale": [1.0, 1.0, 1.0], "linear": False},
                {"linear_scale": [1.0, 1.0, 1.0], "linear": True, "forgetting": 0.99}):
        with pytest.raises(ValueError, match="linear_scale"):
            SSGPR(3, 2, **{"linear": True, **bad})


def test_from_data_is_the_good_configuration_in_any_units(tmp_path):
    """SSGPR.from_data: orthogonal + linear features, hold-out selection, inputs in any
    units (the same fit on X and on X·s), and it saves and loads."""
    pytest.importorskip("scipy")
    rng = np.random.default_rng(2)
    s = np.array([0.01, 1.0, 100.0])
    U = np.cumsum(rng.normal(0, 0.05, (1500, 3)), axis=0)
    Y = np.sin(2 * U[:, :1]) + 0.5 * U[:, 1:2] * U[:, 2:3] + 0.3 * U[:, :1]
    kw = {"n_features": 40, "n_subsample": 200, "n_select": 1200}
    a = SSGPR.from_data(U[:1200], Y[:1200], **kw)
    b = SSGPR.from_data(U[:1200] * s, Y[:1200], **kw)
    assert a.params["linear"] and a.params["orthogonal"] and a.n_data == 1200
    assert "scale" in a.hyperparameter_fit["groups"][0]  # the hold-out selection ran
    pa, pb = a.predict(U[1200:]), b.predict(U[1200:] * s)
    # the same model; the exact GP's L-BFGS stops at the same optimum to ~1e-3 in either unit
    assert np.allclose(pa, pb, rtol=1e-2, atol=1e-3)
    # which configuration is better is measured on E1, KUKA and a synthetic set
    # (benchmarks/ssgpr_defaults.py, docs/ssgpr.md), not asserted on a toy here
    assert float(((pa - Y[1200:]) ** 2).mean() / Y[1200:].var()) < 0.2
    a.save(tmp_path / "gp.npz")
    from rlwpr import load

    assert np.array_equal(load(tmp_path / "gp.npz").predict(U[1200:]), pa)
    with pytest.raises(ValueError, match="rows of X"):
        SSGPR.from_data(U[:100], Y[:50])


# --------------------------------------------------------------------------- prediction
def test_cutoff_zero_far_away_rf_predicts_where_exp_is_normal():
    """cutoff=0: an RF whose activation exp(−q/2) is a normal double takes part (the C
    library's sum), even at q = 1410 (w ≈ 1e-306); past the normal range (q ≈ 1417) it
    counts as inactive: prediction 0, confidence inf."""
    m = LWPR(1, 1, init_D=25.0, update_D=False)
    rng = np.random.default_rng(0)
    for x in rng.uniform(-0.1, 0.1, 300):
        m.update([x], [2 * x + 1])
    assert m.num_rfs == [1]
    rf = m.receptive_fields(0)
    c, b0 = float(rf["centre"][0, 0]), float(rf["beta0"][0])
    for q in (1000.0, 1400.0, 1410.0, 1416.0):
        x = c + np.sqrt(q / 25.0)
        y, conf = m.predict([x], cutoff=0.0, return_conf=True)
        assert abs(y[0] - (2 * x + 1)) < 0.05 * abs(2 * x + 1), q
        assert np.isfinite(conf[0]), q
    y, conf = m.predict([c + np.sqrt(1500.0 / 25.0)], cutoff=0.0, return_conf=True)
    assert y[0] == 0.0 and conf[0] == np.inf
    assert np.isfinite(b0)


# --------------------------------------------------------------------------- the report
def test_every_figure_of_the_run_is_named_in_the_readme():
    from rlwpr.experiments import e4, report

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name in [*report.FIGURES.values(), e4.FIGURE]:
        assert f"`{name}`" in readme, name
    assert "desired against\nmeasured joint trajectories" not in readme


@pytest.mark.parametrize("fin, best, ours", [
    ({"RNE": 1e-3, "RLWPR_OFF": 2e-3, "RLWPR_FEL": 5e-4, "SSGPR_FEL": 1e-4}, "RLWPR_FEL",
     "SSGPR_FEL"),
    ({"RNE": 1e-3, "RLWPR_OFF": 2e-3, "RLWPR_FEL": 5e-4, "SSGPR_FEL": 9e-4}, "RLWPR_FEL", None),
    ({"RNE": 1e-4, "RLWPR_OFF": 2e-3, "RLWPR_FEL": 5e-4, "SSGPR_FEL": 1e-5}, "RNE",
     "SSGPR_FEL"),
    ({"RNE": 1e-3, "RLWPR_OFF": 2e-4, "RLWPR_FEL": 5e-4}, "RLWPR_OFF", None),
])
def test_e3_sentence_follows_the_numbers(fin, best, ours):
    from rlwpr.experiments.report import e3_ordering_sentence

    text = e3_ordering_sentence(fin, 12)
    if best == "RLWPR_FEL":
        assert text.startswith("As in the paper, RLWPR_FEL tracks best of the paper's three")
    else:
        assert text.startswith("**Not as in the paper:**") and f"runs is {best}" in text
    if ours:
        assert f"of all runs {ours} (ours, not in the paper) is lower still" in text
    else:
        assert "lower still" not in text


def _final(names, kept):
    inputs = {"LWPR": "q_d,qd_d,qdd_d", "LWPR (q, q̇)": "q_d,qd_d",
              "LWPR (q, q̇, Δq̇_d/Δt)": "q_d,qd_d,dqd_d"}
    return {n: {"inputs": inputs.get(n, "q_d,qd_d"), "n_in": 18 if n == "LWPR" else 12,
                "test_nmse": 0.5, **({"recurrence_kept": kept[n]} if n in kept else {})}
            for n in names}


def test_torque_caption_names_only_lines_in_the_figure():
    from rlwpr.experiments.report import _COLOUR_NAMES, torque_caption, torque_lines

    quick = _final(["LWPR", "RLWPR", "RLWPR (global recurrence)"],
                   {"RLWPR": [False] * 6, "RLWPR (global recurrence)": [True] * 3 + [False] * 3})
    text = torque_caption(quick)
    colours = {n: _COLOUR_NAMES[c] for n, _, c, _ in torque_lines(quick)}
    assert colours == {"LWPR": "blue", "RLWPR": "red", "RLWPR (global recurrence)": "green"}
    assert "LWPR on (q, q̇) (green)" not in text and "not drawn" in text
    assert "RLWPR (global recurrence) (green, dashed) keeps its recurrence on 3 of 6" in text
    assert "closed all of RLWPR's gates" in text
    full = _final(["LWPR", "RLWPR", "LWPR (q, q̇)", "LWPR (q, q̇, Δq̇_d/Δt)",
                   "RLWPR (global recurrence)"], {"RLWPR": [False] * 6,
                                                  "RLWPR (global recurrence)": [False] * 6})
    text = torque_caption(full)
    assert "LWPR on (q, q̇) (green)" in text and "given Δq̇/Δt (purple)" in text
    assert "had its recurrence closed as well" in text
    kept = torque_caption(_final(["LWPR", "RLWPR"], {"RLWPR": [True, False] * 3}))
    assert "kept RLWPR's recurrence on 3 of 6 outputs" in kept and "closed all" not in kept
    # an RLWPR with input history: its feed-forward part sees Δq̇, so the caption must not
    # say it misses the q̈-driven part (what the quick run of this version draws)
    hist = _final(["LWPR", "RLWPR"], {"RLWPR": [False] * 6})
    hist["RLWPR"]["input_history"] = [6, 7, 8, 9, 10, 11]
    text = torque_caption(hist)
    assert "an LWPR on (q, q̇, Δq̇)" in text and "misses the q̈-driven part" not in text
    assert "closed all of RLWPR's output feedback" in text
    hist["RLWPR"]["recurrence_kept"] = [True, False] * 3
    assert "kept RLWPR's output feedback on 3 of 6 outputs" in torque_caption(hist)


def test_missing_robotics_toolbox_is_one_clean_sentence():
    from rlwpr.experiments.e2 import E2Result, E2Row, table2_markdown
    from rlwpr.experiments.peers import markdown, missing_text

    why = missing_text("roboticstoolbox")
    assert "roboticstoolbox-python is not installed" in why and "pip install" in why
    r2 = E2Result([E2Row("RNE (Pinocchio rnea)", 1.3, 1.3),
                   E2Row("RNE (Robotics Toolbox)", float("nan"), None,
                         note=f"not measured: {why}")])
    t = table2_markdown(r2)
    assert "nan" not in t and "| RNE (Robotics Toolbox) |" not in t
    assert f"Not measured in this run: RNE (Robotics Toolbox) — {why}." in t
    row = {"key": "lwpr", "name": "rlwpr LWPR", "online": "yes", "test_nmse": 0.2,
           "train_s": 1.0, "us_predict": 50.0, "batch_predict": False, "us_update": 60.0,
           "note": ""}
    res = {"peers": {"rows": [row], "other_toolbox": {
        "n_samples": 1000, "seed": 1000, "missing": "roboticstoolbox",
        "source": "skipped: No module named 'roboticstoolbox'"}}}
    text = "\n".join(markdown(res))
    assert "torques from skipped" not in text and "No module named" not in text
    assert "other-toolbox nMSE" not in text and "| — |" not in text
    assert f"is not run: {why}." in text


def test_e2_and_peers_update_times_are_explained():
    from rlwpr.experiments.e2 import E2Result, E2Row
    from rlwpr.experiments.report import _e2_vs_peers

    r2 = E2Result([E2Row("LWPR, 18 inputs (full scan)", 80.0, 281.0, [10] * 6)])
    res = {"peers": {"rows": [{"key": "lwpr", "us_update": 60.0}]}}
    text = " ".join(_e2_vs_peers(r2, res))
    assert "281 µs here and in 60 µs in the Peers" in text and "*mean*" in text
    assert _e2_vs_peers(r2, {}) == []


def _capture_figure(monkeypatch):
    """Draw the figure being saved (Agg) and keep it for the test."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.figure

    seen = {}

    def capture(fig, *a, **k):
        fig.canvas.draw()
        seen["fig"], seen["r"] = fig, fig.canvas.get_renderer()

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", capture)
    return seen


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_e4_figure_legends_cover_nothing_and_explain_every_colour(monkeypatch, tmp_path):
    pytest.importorskip("matplotlib")
    from rlwpr.experiments import e4

    t = np.linspace(0, 1, 100)
    ex = {"t": t.tolist(), "tau": np.sin(t).tolist(), "tau_cmd": np.sin(t + 0.1).tolist(),
          "joint": 1, e4.RFWR_FF: (np.sin(t) + 0.1).tolist(),
          e4.RLWPR_LOCAL: (np.sin(t) - 0.05).tolist(), e4.RFWR_SP: np.sin(t).tolist()}
    rows = [{"name": e4.CMD, "evaluation": "free-running", "test_nmse": 2e-2},
            {"name": e4.RFWR_FF, "evaluation": "free-running", "test_nmse": 1e-2},
            {"name": e4.RFWR_SP, "evaluation": "series-parallel", "test_nmse": 1e-5},
            {"name": e4.RLWPR_LOCAL, "evaluation": "free-running", "test_nmse": 2e-3}]
    seen = _capture_figure(monkeypatch)
    e4.plot_e4(e4.E4Result(rows, ex, {"time_constant": 0.03}), str(tmp_path / "e4.png"))
    fig, r = seen["fig"], seen["r"]
    legends = fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    assert len(legends) == 2
    for leg in legends:
        for ax in fig.axes:
            assert not _overlap(leg.get_window_extent(r), ax.get_window_extent(r))
    bars = fig.axes[2]
    assert all(lab.get_fontsize() >= 8 for lab in bars.get_yticklabels())
    bar_colours = {tuple(p.get_facecolor()) for p in bars.patches}
    legend_colours = {tuple(h.get_facecolor()) for leg in fig.legends
                      for h in leg.legend_handles if hasattr(h, "get_facecolor")}
    assert bar_colours <= legend_colours and len(bar_colours) == 4


def test_arm_figure_axis_labels_do_not_collide(monkeypatch, tmp_path, data_file):
    pytest.importorskip("matplotlib")
    from rlwpr.datasets import load_dataset
    from rlwpr.experiments import report

    seen = _capture_figure(monkeypatch)
    report.plot_arm(load_dataset(data_file), str(tmp_path / "arm.png"))
    fig, r = seen["fig"], seen["r"]
    left = [ax for ax in fig.axes if ax.get_ylabel().startswith("$q_") and
            "- q" in ax.get_ylabel()]
    right = [ax for ax in fig.axes if "rad]" in ax.get_ylabel() and ax not in left]
    assert len(left) == 6 and len(right) == 6
    for row in (0, 1):
        for k in range(2):  # panel k's right axis against panel k+1's left axis
            a = right[3 * row + k].yaxis
            b = left[3 * row + k + 1].yaxis
            ra = a.get_tightbbox(r)
            lb = b.get_tightbbox(r)
            assert ra.x1 < lb.x0, (row, k)
