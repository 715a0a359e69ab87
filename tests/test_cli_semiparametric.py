"""``rlwpr train --model semiparametric --urdf FILE`` on an imported log, then ``evaluate``
and ``rules`` on its file; bad arguments: one line on stderr, exit 2, nothing written."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

pytest.importorskip("pinocchio")

from planar_log import PLANAR, planar_log
from rlwpr.cli import main


def _log(tmp_path: Path) -> Path:
    return planar_log(tmp_path)


def test_train_evaluate_rules(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = tmp_path / "d.npz"
    assert main(["import", str(_log(tmp_path)), "--out", str(data), "--test", "0.25",
                 "--quiet"]) == 0
    model = tmp_path / "m.npz"
    assert main(["train", str(data), "--model", "semiparametric", "--urdf", str(PLANAR),
                 "--joints", "shoulder,elbow", "--presentations", "1200", "--out",
                 str(model)]) == 0
    out = capsys.readouterr().out
    assert "SemiparametricDynamics" in out and "test nMSE" in out
    assert main(["evaluate", str(model), str(data), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res) == {"train", "test"} and res["test"]["nmse"] < 1e-2
    assert main(["rules", str(model), "--output", "1"]) == 0
    assert "IF" in capsys.readouterr().out.upper()


@pytest.mark.parametrize("extra, match", [
    ([], "needs --urdf"),
    (["--urdf", "/no/such.urdf"], "no such file"),
    (["--urdf", str(PLANAR), "--joints", "shoulder,wrist"], r"no joint\(s\) \['wrist'\]"),
    (["--urdf", str(PLANAR), "--joints", "shoulder"], "1 joints .* the data set 2"),
    (["--urdf", str(PLANAR), "--param", "forgetting=2"], "forgetting"),
    (["--urdf", "PUMA"], r"the URDF model has 6 joints \(joint1, .*\), the data set 2"),
    (["--urdf", "BROKEN"], r"could not parse URDF .*: not well-formed XML \(XML_ERROR_\w+ at "
                           r"line \d+"),
    (["--urdf", "NOLIMITS"], r"could not parse URDF .*: Joint \[j\] is of type REVOLUTE but "
                             r"it does not specify limits$"),
    (["--urdf", str(PLANAR), "--residual", "magic"], r"argument --residual: invalid choice: "
                                                     r"'magic'"),
    (["--urdf", str(PLANAR), "--param", "nosuch=1"], r"unknown SemiparametricDynamics "
                                                      r"parameter\(s\): nosuch \(known: lock, "),
    (["--urdf", str(PLANAR), "--param", "residual=ssgpr"], "--param residual: give it as "
                                                            "--residual"),
    (["--urdf", str(PLANAR), "--param", 'residual_params={"w_gen": 5}'],
     r"residual_params for the lwpr residual: w_gen must be <= 1.0, got 5.0"),
    (["--urdf", str(PLANAR), "--residual", "ssgpr", "--param", 'residual_params={"bogus": 1}'],
     r"residual_params for the ssgpr residual: unknown parameter\(s\) for SSGPR: bogus"),
    (["--urdf", str(PLANAR), "--residual", "none", "--param", 'residual_params={"a": 1}'],
     r"residual_params apply to a residual learner built by name"),
    (["--urdf", str(PLANAR), "--param", "residual_params=3"],
     r"residual_params must be None or a mapping"),
])
def test_bad_arguments(tmp_path: Path, capfd: pytest.CaptureFixture[str], extra: list[str],
                       match: str) -> None:
    """(capfd: what native code writes to the process's stderr counts too: the URDF
    parser's own messages must not add lines.)"""
    from rlwpr.robots import puma560, to_urdf

    data = tmp_path / "d.npz"
    assert main(["import", str(_log(tmp_path)), "--out", str(data), "--quiet"]) == 0
    urdfs = {"PUMA": to_urdf(puma560()), "BROKEN": PLANAR.read_text()[:700],
             "NOLIMITS": '<robot name="r"><link name="a"/><joint name="j" type="revolute">'
                         '<parent link="a"/><child link="b"/></joint><link name="b"/></robot>'}
    for k, text in urdfs.items():
        if k in extra:
            (tmp_path / f"{k}.urdf").write_text(text)
            extra = [str(tmp_path / f"{k}.urdf") if e == k else e for e in extra]
    capfd.readouterr()
    out = tmp_path / "m.npz"
    try:
        rc = main(["train", str(data), "--model", "semiparametric", "--out", str(out), *extra])
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    assert rc == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rlwpr train: error:")


    assert re.search(match, err[0]), err[0]
    assert not out.exists()


def test_a_fresh_model_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A model saved before learning: evaluate runs (the prior's physics), rules says in
    one line that there are none yet."""
    from rlwpr.semiparametric import SemiparametricDynamics

    data, model = tmp_path / "d.npz", tmp_path / "m.npz"
    assert main(["import", str(_log(tmp_path)), "--out", str(data), "--quiet"]) == 0
    SemiparametricDynamics(PLANAR, residual="lwpr").save(model)
    capsys.readouterr()
    assert main(["evaluate", str(model), str(data), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["train"]["nmse"] > 0
    assert main(["rules", str(model)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["rlwpr rules: error: the residual learner (lwpr) is built by the first "
                   "update: this model has learned nothing yet, so it has no rules"]


def test_bench_refuses_files_that_are_no_semiparametric_model(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``bench --semiparametric FILE``: an empty file, text, another learner's model file,
    a folder, a missing file: one line on stderr, exit 2, nothing on stdout."""
    import rlwpr

    data = tmp_path / "d.npz"
    assert main(["import", str(_log(tmp_path)), "--out", str(data), "--quiet"]) == 0
    (tmp_path / "empty.npz").write_bytes(b"")
    (tmp_path / "text.npz").write_text("hello\n")
    rlwpr.LWPR(6, 2).save(tmp_path / "lwpr.npz")
    cases = {"empty.npz": "not a model file", "text.npz": "not a model file",
             "lwpr.npz": "an LWPR with 2 outputs; the bench needs a SemiparametricDynamics",
             "missing.npz": "no such file", ".": "is a folder"}
    capsys.readouterr()
    for name, match in cases.items():
        rc = main(["bench", "--semiparametric", str(tmp_path / name), "--data", str(data)])
        got = capsys.readouterr()
        err = got.err.strip().splitlines()
        assert rc == 2 and got.out == "" and len(err) == 1, (name, got)
        assert err[0].startswith("rlwpr bench: error:") and match in err[0], err[0]
