"""The command line through its entry point (``rlwpr.cli.main``): every argument checked
before any work, clear one-line errors instead of tracebacks, Ctrl-C, --version, help."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import rlwpr
from conftest import needs_sigint
from rlwpr.cli import COMMANDS, build_parser, main

ROOT = Path(__file__).resolve().parents[1]


def _main(argv: list[str]) -> int:
    """The exit code of ``rlwpr ARGV`` (argparse's own errors exit through SystemExit)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def _no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make every expensive step fail loudly: a check that runs after them is too late."""
    import rlwpr.datasets
    import rlwpr.experiments.e1
    import rlwpr.experiments.reproduce

    def boom(*a, **k):
        raise AssertionError("work started before the arguments were checked")

    monkeypatch.setattr(rlwpr.datasets, "make_dataset", boom)
    monkeypatch.setattr(rlwpr.experiments.e1, "train_with_curve", boom)
    monkeypatch.setattr(rlwpr.experiments.reproduce, "reproduce", boom)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A small data set, a model, a text file named .npz and a foreign .npz."""
    pytest.importorskip("pinocchio")
    from rlwpr import LWPR
    from rlwpr.datasets import make_dataset, save_dataset

    d = tmp_path_factory.mktemp("cliargs")
    save_dataset(d / "puma.npz", make_dataset(600, seed=0, n_test=100))
    m = LWPR(2, 1)
    m.update([0.1, 0.2], [0.3])
    m.save(d / "model.npz")
    (d / "text.npz").write_text("hello, I am not an archive\n")
    np.savez(d / "foreign.npz", a=np.arange(3))
    return d


BAD_ARGS = [
    (["train", "{data}", "--out", "{tmp}/m.npz", "--presentations", "0"], "presentations"),
    (["train", "{data}", "--out", "{tmp}/m.npz", "--presentations", "-5"], "presentations"),
    (["train", "{data}", "--out", "{tmp}/m.npz", "--presentations", "1000000000000000000"],
     "presentations"),
    (["train", "{data}", "--out", "{tmp}/m.npz", "--seed", "-3"], "seed"),
    (["train", "{data}", "--out", "{tmp}/missing/dir/m.npz"], "does not exist"),
    (["train", "{data}", "--out", "."], "is a folder"),
    (["train", "{data}", "--out", "{tmp}/m.npz", "--param", "diag_only=1"], "diag_only"),
    (["train", "{data}", "--out", "{tmp}/m.npz", "--param", "no_such=1"], "no_such"),
    (["train", "{model}", "--out", "{tmp}/m.npz"], "is a model file"),
    (["train", "{tmp}/missing.npz", "--out", "{tmp}/m.npz"], "no such file"),
    (["dataset", "--out", "{tmp}/d.npz", "--samples", "-10"], "--samples"),
    (["dataset", "--out", "{tmp}/d.npz", "--samples", "1000000000000"], "--samples"),
    (["dataset", "--out", "{tmp}/d.npz", "--samples", "10**12"], "not an integer"),
    (["dataset", "--out", "{tmp}/d.npz", "--samples", "1000", "--test", "1000"], "--test"),
    (["dataset", "--out", "{tmp}/missing/d.npz"], "does not exist"),
    (["dataset", "--out", "{tmp}/d.npz", "--seed", "-1"], "seed"),
    (["bench", "--samples", "0"], "--samples"),
    (["bench", "--rounds", "0"], "--rounds"),
    (["bench", "--rounds", "-1"], "--rounds"),
    (["bench", "--presentations", "0"], "--presentations"),
    (["bench", "--lwpr", "{tmp}/missing.npz"], "no such file"),
    (["bench", "--rlwpr", "{model}"], "the bench needs an RLWPR"),
    (["bench", "--data", "{model}"], "expected an rlwpr data set"),
    (["evaluate", "{text}", "{data}"], "not a model file"),
    (["evaluate", "{foreign}", "{data}"], "not an rlwpr file"),
    (["evaluate", "{data}", "{data}"],
     "is an rlwpr data set file (from 'rlwpr dataset'); expected a model file"),
    (["evaluate", "{model}", "{model}"], "; expected an rlwpr data set"),
    (["evaluate", "{tmp}/missing.npz", "{data}"], "no such file"),
    (["rules", "{model}", "--fis", "."], "is a folder"),
    (["rules", "{model}", "--plot", "{tmp}/missing/p.png"], "does not exist"),
    (["rules", "{model}", "--top", "0"], "--top"),
    (["rules", "{model}", "--output", "3"], "the model has 1 output"),
    (["rules", "{text}"], "not a model file"),
    (["rules", "{tmp}/missing.npz"], "no such file"),
    (["reproduce", "--seed", "-1"], "seed"),
    (["reproduce", "--out", "{model}"], "not a folder"),
    (["reproduce", "--out", "{tmp}/nonexist/dir"], "does not exist"),
    (["reproduce", "--config", "{tmp}/missing.json"], "missing.json: no such file"),
    (["train", "{data}", "--out", "{tmp}/m.npz", "--config", "{tmp}/missing.json"],
     "missing.json: no such file"),
    (["train", "{data}", "--out", "{tmp}/m.npz", "--inputs", "q_d,bogus"], "bogus"),
    (["train", "{data}", "--out", "{tmp}/m.npz", "--param", "init_D=-1"], "init_D"),
    (["demo", "--samples", "0"], "--samples"),
    (["demo", "--seed", "-2"], "seed"),
    (["demo", "--out", "{tmp}/nonexist/dir"], "does not exist"),
]


@pytest.mark.parametrize(("argv", "needle"), BAD_ARGS, ids=[" ".join(a[:3]) for a, _ in BAD_ARGS])
def test_bad_arguments_are_one_clear_error_before_any_work(argv, needle, files, tmp_path,
                                                           monkeypatch, capsys):
    _no_work(monkeypatch)
    subs = {"data": files / "puma.npz", "model": files / "model.npz", "text": files / "text.npz",
            "foreign": files / "foreign.npz", "tmp": tmp_path}
    argv = [a.format(**subs) for a in argv]
    assert _main(argv) == 2
    cap = capsys.readouterr()
    err = cap.err
    assert needle in err, err
    assert "Traceback" not in err and "allow_pickle" not in err
    assert "1 kHz steps [" not in err and "training LWPR" not in err  # no progress bar drawn
    assert "training RLWPR" not in err
    assert not (tmp_path / "m.npz").exists() and not (tmp_path / "d.npz").exists()
    assert not (tmp_path / "nonexist").exists()


def test_bad_config_value_is_found_before_any_work(tmp_path, monkeypatch, capsys):
    """A bad learner parameter in --config (found after minutes of work before) is an error
    at once, for reproduce and train."""
    _no_work(monkeypatch)
    bad = tmp_path / "bad.json"
    for over, needle in (({"e1": {"rlwpr": {"params": {"gain_max": 5.0}}}}, "gain_max"),
                         ({"e1": {"lwpr": {"params": {"diag_only": 1}}}}, "diag_only"),
                         ({"e1": {"ablation": {"variants": {"x": {"order": 0}}}}}, "order"),
                         ({"e1": {"ablation": {"presentations": -1}}},
                          "e1.ablation.presentations"),
                         ({"e1": {"lwpr": {"inputs": "q_d,nope"}}}, "nope"),
                         ({"e3": {"settings": {"fel_gain": "high"}}}, "fel_gain"),
                         ({"quick": {"e3": {"settings": {"repetitions": "many"}}}},
                          "repetitions")):
        bad.write_text(json.dumps(over))
        assert _main(["reproduce", "--quick", "--config", str(bad), "--out",
                      str(tmp_path / "r")]) == 2
        err = capsys.readouterr().err
        assert needle in err and "Traceback" not in err, err
        assert not (tmp_path / "r").exists()


def test_version_and_help(capsys):
    assert _main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"rlwpr {rlwpr.__version__}"
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    texts = [parser.format_help()] + [sub.choices[c].format_help() for c in COMMANDS]
    demo_help = sub.choices["demo"].format_help()
    assert re.search(r"--seed S\s+random seed", demo_help)
    for text in texts:
        # every file a help text cites is shipped in the repository
        for ref in re.findall(r"[\w./-]+\.md\b", text):
            assert (ROOT / ref).is_file() or ref in ("report.md",), ref


def test_ctrl_c_in_train_exits_130_and_writes_nothing(files, tmp_path, monkeypatch, capsys):
    import rlwpr.experiments.e1

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(rlwpr.experiments.e1, "train_with_curve", interrupted)
    out = tmp_path / "m.npz"
    assert _main(["train", str(files / "puma.npz"), "--out", str(out), "--quiet",
                  "--presentations", "100"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"rlwpr train: interrupted; no model written ({out} not created)"]
    assert not out.exists()


def test_ctrl_c_in_reproduce_says_what_it_left(tmp_path, monkeypatch, capsys):
    import rlwpr.experiments.reproduce as rep

    def partial(out, *a, **k):
        os.makedirs(out, exist_ok=True)
        Path(out, "dataset.npz").write_bytes(b"x")
        raise KeyboardInterrupt

    monkeypatch.setattr(rep, "reproduce", partial)
    out = tmp_path / "r1"
    assert _main(["reproduce", "--quick", "--out", str(out), "--quiet"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "interrupted; left a partial report" in err[0]
    assert "dataset.npz" in err[0] and "incomplete" in err[0]

    def nothing(out, *a, **k):
        os.makedirs(out, exist_ok=True)
        raise KeyboardInterrupt

    monkeypatch.setattr(rep, "reproduce", nothing)
    out = tmp_path / "r2"
    assert _main(["reproduce", "--quick", "--out", str(out), "--quiet"]) == 130
    err = capsys.readouterr().err.strip()
    assert "nothing left" in err and "removed" in err and not out.exists()


def test_real_sigint_during_train(files, tmp_path):
    """A real Ctrl-C (SIGINT) to a training process: exit 130, one line, no traceback."""
    needs_sigint()
    out = tmp_path / "m.npz"
    # the package under test (installed or the source tree), so that its compiled-kernel
    # cache is the one the rest of the suite fills: a PYTHONPATH of the clone's src/
    # would compile every kernel again beside an installed package (~90 s cold)
    env = {**os.environ, "PYTHONPATH": str(Path(rlwpr.__file__).parents[1])}
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from rlwpr.cli import main; sys.exit(main())",
         "train", str(files / "puma.npz"), "--out", str(out), "--model", "lwpr",
         "--presentations", "100000000"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    lines: list[str] = []
    started = threading.Event()

    def read() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            lines.append(line)
            if "training" in line:
                started.set()

    t = threading.Thread(target=read, daemon=True)
    t.start()
    try:
        assert started.wait(120), "training never started"
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(60) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
    t.join(10)
    err = "".join(lines)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert err.strip().splitlines()[-1] == f"rlwpr train: interrupted; no model written " \
                                            f"({out} not created)"
    assert not out.exists()


@pytest.fixture(scope="module")
def six_joint_model(tmp_path_factory):
    """A 6-input, 6-output LWPR (the shape of a q_d-only model of ``rlwpr train``) whose 15
    rules constrain inputs 1-2 only: along inputs 3-6 they are 10⁶ wide, as RFs become
    along inputs the target does not depend on."""
    from rlwpr import from_rules
    from rlwpr.fuzzy import RuleBase

    rng = np.random.default_rng(1)
    K = 15
    centre = rng.uniform(-1, 1, (K, 6))
    sigma = np.column_stack([np.full((K, 2), 0.3), np.full((K, 4), 1e6)])
    rbs = [RuleBase(centre, sigma, rng.normal(size=(K, 6)), rng.normal(size=K))
           for _ in range(6)]
    m = from_rules(rbs)
    path = tmp_path_factory.mktemp("rules") / "m6.npz"
    m.save(path)
    return path, m


def test_rules_default_is_a_readable_summary(six_joint_model, capsys):
    path, m = six_joint_model
    assert _main(["rules", str(path)]) == 0
    out = capsys.readouterr().out
    rules = [s for s in out.splitlines() if s.startswith("R")]
    assert len(rules) == min(10, m.rules().n_rules) and m.rules().n_rules > 10
    assert "q_d1" in out and "tau_ff1" in out and "x1" not in out  # named inputs
    assert "(--names to rename)" in out
    full = m.rules()
    wide = full.top(10).sigma > 1e3  # memberships that accept the whole range
    assert wide.any()
    # only the dimensions a rule constrains: no huge widths, fewer memberships than inputs
    assert not re.search(r"±\d(\.\d+)?e\+\d\d", out)
    assert all(s.count(" is near ") < 6 for s in rules)
    assert all("smaller input term" in s for s in rules)  # at most 4 consequent terms
    assert len(out) < 200 * len(rules) + 1000
    # the full dump is behind --all: every membership and term of every rule
    assert _main(["rules", str(path), "--all"]) == 0
    out_all = capsys.readouterr().out
    all_rules = [s for s in out_all.splitlines() if s.startswith("R")]
    assert len(all_rules) == full.n_rules
    assert all(s.count(" is near ") == 6 for s in all_rules)


def test_rules_labels_and_plot(six_joint_model, tmp_path, monkeypatch, capsys):
    pytest.importorskip("matplotlib")
    import matplotlib.figure

    path, m = six_joint_model
    assert _main(["rules", str(path), "--labels", "LOW,MID,HIGH", "--top", "5"]) == 0
    out = capsys.readouterr().out
    rules = [s for s in out.splitlines() if s.startswith("R")]
    assert len(rules) == 5
    sims = [float(v) for v in re.findall(r"is (?:LOW|MID|HIGH) \((\d\.\d\d)\)", out)]
    assert sims and min(sims) > 0.0  # no "LOW (0.00)" for a membership wider than the range
    assert _main(["rules", str(path), "--labels", "LOW,MID,HIGH", "--top", "5", "--all"]) == 0
    assert " is any (±" in capsys.readouterr().out
    # --plot draws the --top rules over the data range (not ±1e102)
    seen = {}

    def capture(fig, fname, *a, **k):
        seen["xlims"] = [ax.get_xlim() for ax in fig.axes if ax.get_ylabel() == "membership"]
        seen["lines"] = [len(ax.lines) for ax in fig.axes if ax.get_ylabel() == "membership"]

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", capture)
    assert _main(["rules", str(path), "--top", "3", "--plot", str(tmp_path / "r.png")]) == 0
    assert "(3 rules)" in capsys.readouterr().out
    rng = m.rules().extra["input_range"]
    assert len(seen["xlims"]) == 6 and all(n == 3 for n in seen["lines"])
    for (lo, hi), (a, b) in zip(seen["xlims"], rng, strict=True):
        assert lo >= a - 0.11 * (b - a) - 1e-9 and hi <= b + 0.11 * (b - a) + 1e-9
