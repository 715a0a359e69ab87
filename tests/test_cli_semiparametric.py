"""``rlwpr train --model semiparametric --urdf FILE`` on an imported log, then ``evaluate``
and ``rules`` on its file; bad arguments: one line on stderr, exit 2, nothing written."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from rlwpr.cli import main
from rlwpr.robots import from_urdf

PLANAR = Path(__file__).resolve().parents[1] / "examples" / "planar2.urdf"


def _log(tmp_path: Path) -> Path:
    """A 100 Hz CSV log of the planar arm with a 20 % heavier truth, 4 trajectories."""
    robot = from_urdf(PLANAR)
    t = np.arange(400) * 0.01
    rows = []
    for k in range(4):
        q = np.stack([np.sin(0.7 * (k + 1) * t + k), 0.8 * np.cos(1.3 * t + 0.5 * k)], axis=1)
        qd = np.gradient(q, 0.01, axis=0)
        qdd = np.gradient(qd, 0.01, axis=0)
        tau = 1.2 * robot.inverse_dynamics(q, qd, qdd, viscous=False)
        for i in range(len(t)):
            rows.append([k, t[i], *q[i], *qd[i], *qdd[i], *tau[i]])
    p = tmp_path / "arm.csv"
    head = "traj,t,q1,q2,qd1,qd2,qdd1,qdd2,tau1,tau2"
    np.savetxt(p, np.array(rows), delimiter=",", header=head, comments="", fmt="%.10g")
    return p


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
