"""Every code block of README.md runs as written.

Python blocks are executed one by one, each in a fresh namespace (so each must be
self-contained), in a temporary folder that holds a copy of ``examples/``. In
bash blocks every ``rlwpr ...`` line runs through the CLI's entry point and must
exit 0. The only lines not run are listed in ``NOT_RUN`` with the reason; a line
that is neither run nor listed fails the test, so a new snippet cannot slip by.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("sklearn")

ROOT = Path(__file__).resolve().parents[1]

#: README lines that are not executed here, and why.
NOT_RUN = {
    'pip install ".[all]" && rlwpr reproduce --quick':
        "installs the package; the quick reproduction itself runs in test_reproduce.py",
    'pip install ".[all,test]" && python -m pytest -q':
        "installs the package and runs this very test suite",
}


def test_readme_code_blocks_run(tmp_path, monkeypatch, capsys):
    import matplotlib

    matplotlib.use("Agg")
    from doc_blocks import blocks, run_blocks

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert {lang for lang, _ in blocks(text)} <= {"python", "bash"}
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    ran_python, ran_cli, skipped = run_blocks(text, "README.md", NOT_RUN, module="__readme__")
    capsys.readouterr()
    assert skipped == set(NOT_RUN)
    assert ran_python >= 5 and ran_cli >= 6
    assert (tmp_path / "cross.npz").is_file() and (tmp_path / "lwpr.npz").is_file()
