"""Every code block of README.md runs as written.

Python blocks are executed one by one, each in a fresh namespace (so each must be
self-contained), in a temporary folder that holds a copy of ``examples/``. In
bash blocks every ``rlwpr ...`` line runs through the CLI's entry point and must
exit 0. The only lines not run are listed in ``NOT_RUN`` with the reason; a line
that is neither run nor listed fails the test, so a new snippet cannot slip by.
"""

from __future__ import annotations

import re
import shlex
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


def _blocks(text: str) -> list[tuple[str, str]]:
    return re.findall(r"^```(\w+)\n(.*?)^```", text, flags=re.S | re.M)


def _command(line: str) -> str:
    """A bash line without its trailing comment."""
    return re.sub(r"\s+#.*$", "", line).strip()


def test_readme_code_blocks_run(tmp_path, monkeypatch, capsys):
    import matplotlib

    matplotlib.use("Agg")
    from rlwpr.cli import main

    blocks = _blocks((ROOT / "README.md").read_text(encoding="utf-8"))
    assert {lang for lang, _ in blocks} <= {"python", "bash"}
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    ran_python, ran_cli, skipped = 0, 0, set()
    for lang, code in blocks:
        if lang == "python":
            exec(compile(code, "README.md", "exec"), {"__name__": "__readme__"})
            ran_python += 1
            continue
        for raw in code.splitlines():
            line = _command(raw)
            if not line:
                continue
            if line in NOT_RUN:
                skipped.add(line)
                continue
            argv = shlex.split(line)
            assert argv[0] == "rlwpr", f"README bash line neither run nor listed: {line!r}"
            assert main(argv[1:]) == 0, line
            ran_cli += 1
    capsys.readouterr()
    assert skipped == set(NOT_RUN)
    assert ran_python >= 5 and ran_cli >= 6
    assert (tmp_path / "cross.npz").is_file() and (tmp_path / "lwpr.npz").is_file()
