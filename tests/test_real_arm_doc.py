"""Every code block of docs/real-arm.md runs as written (as tests/test_readme.py does for
the README): python blocks in order, each in a fresh namespace, in a temporary folder;
in bash blocks every ``rlwpr ...`` line through the CLI entry point, exit 0. Lines
that are not run are listed in ``NOT_RUN`` with the reason."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("scipy")

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "real-arm.md"

#: Lines of docs/real-arm.md not executed here, and why.
NOT_RUN = {
    "python benchmarks/real_arm.py":
        "needs the KUKA log (not shipped) and ~1.5 h; its pieces are tested in "
        "test_import.py and test_import_commands.py",
    "python benchmarks/real_arm.py --epochs 1 --learners lwpr":
        "needs the KUKA log (not shipped) and ~30 min",
    "python benchmarks/qdd_estimators.py":
        "the estimator measurement, ~15 min; its estimators are tested in test_import.py",
    "rlwpr import my_arm.csv --out my_arm.npz --test 0.3":
        "the reader's own log (the same command runs below on the example log)",
}


def _blocks(text: str) -> list[tuple[str, str]]:
    return re.findall(r"^```(\w+)\n(.*?)^```", text, flags=re.S | re.M)


def test_real_arm_doc_blocks_run(tmp_path, monkeypatch, capsys):
    import matplotlib

    matplotlib.use("Agg")
    from rlwpr.cli import main

    blocks = _blocks(DOC.read_text(encoding="utf-8"))
    assert {lang for lang, _ in blocks} <= {"python", "bash", "text"}
    monkeypatch.chdir(tmp_path)
    ran_python, ran_cli, skipped = 0, 0, set()
    for lang, code in blocks:
        if lang == "text":
            continue
        if lang == "python":
            exec(compile(code, "real-arm.md", "exec"), {"__name__": "__doc__"})
            ran_python += 1
            continue
        for raw in code.splitlines():
            line = re.sub(r"\s+#.*$", "", raw).strip()
            if not line:
                continue
            if line in NOT_RUN:
                skipped.add(line)
                continue
            argv = shlex.split(line)
            assert argv[0] == "rlwpr", f"real-arm.md bash line neither run nor listed: {line!r}"
            assert main(argv[1:]) == 0, line
            ran_cli += 1
    capsys.readouterr()
    assert skipped == set(NOT_RUN)
    assert ran_python >= 2 and ran_cli >= 3
    assert (tmp_path / "arm.npz").is_file() and (tmp_path / "arm_lwpr.npz").is_file()
