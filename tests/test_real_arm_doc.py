"""Every code block of docs/real-arm.md runs as written (as tests/test_readme.py does for
the README): python blocks in order, each in a fresh namespace, in a temporary folder;
in bash blocks every ``rlwpr ...`` line through the CLI entry point, exit 0. Lines
that are not run are listed in ``NOT_RUN`` with the reason."""

from __future__ import annotations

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
    "rlwpr import ../shared/realdata/kuka_lwr/kuka_lwr_log.csv --out kuka.npz --test 0.2":
        "the KUKA log is not shipped (no licence); test_import.py imports it when present",
    "rlwpr train kuka.npz --model lwpr --out kuka_lwpr.npz":
        "needs the KUKA data set above; ~6 min",
    "rlwpr train kuka.npz --model ssgpr --out kuka_ssgpr.npz":
        "needs the KUKA data set above",
    "rlwpr evaluate kuka_lwpr.npz kuka.npz --json":
        "needs the KUKA model above",
    "rlwpr import my_arm.csv --out my_arm.npz --test 0.3":
        "the reader's own log (the same command runs below on the example log)",
}


def test_real_arm_doc_blocks_run(tmp_path, monkeypatch, capsys):
    import matplotlib

    matplotlib.use("Agg")
    from doc_blocks import blocks, run_blocks

    text = DOC.read_text(encoding="utf-8")
    assert {lang for lang, _ in blocks(text)} <= {"python", "bash", "text"}
    monkeypatch.chdir(tmp_path)
    ran_python, ran_cli, skipped = run_blocks(text, "real-arm.md", NOT_RUN, ("text",))
    capsys.readouterr()
    assert skipped == set(NOT_RUN)
    assert ran_python >= 2 and ran_cli >= 3
    assert (tmp_path / "arm.npz").is_file() and (tmp_path / "arm_lwpr.npz").is_file()
