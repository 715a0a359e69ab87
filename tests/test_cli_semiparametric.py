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
])
def test_bad_arguments(tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str],
                       match: str) -> None:
    data = tmp_path / "d.npz"
    assert main(["import", str(_log(tmp_path)), "--out", str(data), "--quiet"]) == 0
    capsys.readouterr()
    out = tmp_path / "m.npz"
    assert main(["train", str(data), "--model", "semiparametric", "--out", str(out),
                 *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rlwpr train: error:")


    assert re.search(match, err[0]), err[0]
    assert not out.exists()
