"""Run the code blocks of a Markdown page as written (shared by the doc-page tests).

Python blocks run in order, each in a fresh namespace; in bash blocks every
``rlwpr ...`` line runs through the CLI entry point and must exit 0. Lines listed in
``not_run`` are skipped (the caller checks they all appeared); any other line fails.
"""

from __future__ import annotations

import re
import shlex


def blocks(text: str) -> list[tuple[str, str]]:
    """(language, code) of every fenced block."""
    return re.findall(r"^```(\w+)\n(.*?)^```", text, flags=re.S | re.M)


def run_blocks(text: str, name: str, not_run: dict[str, str], skip_langs: tuple[str, ...] = (),
               module: str = "__doc__") -> tuple[int, int, set[str]]:
    """Run the page's blocks; returns (python blocks run, CLI lines run, lines skipped)."""
    from rlwpr.cli import main

    ran_python, ran_cli, skipped = 0, 0, set()
    for lang, code in blocks(text):
        if lang in skip_langs:
            continue
        if lang == "python":
            exec(compile(code, name, "exec"), {"__name__": module})
            ran_python += 1
            continue
        for raw in code.splitlines():
            line = re.sub(r"\s+#.*$", "", raw).strip()
            if not line:
                continue
            if line in not_run:
                skipped.add(line)
                continue
            argv = shlex.split(line)
            assert argv[0] == "rlwpr", f"{name} bash line neither run nor listed: {line!r}"
            assert main(argv[1:]) == 0, line
            ran_cli += 1
    return ran_python, ran_cli, skipped
