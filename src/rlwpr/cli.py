"""The ``rlwpr`` command line: one entry point, one module per subcommand.

Each subcommand listed in ``COMMANDS`` has a module under ``rlwpr.commands`` (of the
same name, or ``_MODULE[name]``) that defines
``register(subparsers)``, which adds its sub-parser and sets ``func`` to the
callable that runs it. Subcommands import their optional dependencies when they
run, so ``rlwpr --help`` works without the robot stack; :func:`main` turns a
missing third-party module into one message saying which extra to install, and
Ctrl-C into one line and exit code 130 (the commands that write files say
what, if anything, they left behind).

Arguments are checked before any work (``rlwpr.commands._args``): out-of-range
numbers and unusable paths exit 2 with one line naming the argument.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS: list[str] = [
    "reproduce",
    "dataset",
    "import",
    "train",
    "evaluate",
    "rules",
    "bench",
    "demo",
    "sweep",
]
#: Subcommands whose module name differs (``import`` is a Python keyword).
_MODULE = {"import": "import_"}


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors as one line on stderr (exit 2), as docs/cli.md
    promises: "rlwpr COMMAND: error: what was wrong (rlwpr COMMAND --help: the options)".
    Sub-parsers are of the same class (argparse's default ``parser_class``)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} ({self.prog} --help: the options)\n")


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every available subcommand."""
    parser = _Parser(
        prog="rlwpr",
        description="LWPR / RFWR / RLWPR learners and the simulated PUMA 560 experiments.",
        epilog="Documentation: README.md and docs/ in the source tree (docs/cli.md for the "
               "commands, docs/fuzzy.md for the rules).",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"rlwpr {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"rlwpr.commands.{_MODULE.get(name, name)}")
        except ModuleNotFoundError as exc:  # a missing module of ours is a bug: re-raise
            if exc.name and exc.name.startswith("rlwpr"):
                raise
            p = sub.add_parser(name, help=f"(unavailable: {exc.name} is not installed)")
            p.set_defaults(func=_missing(exc.name or "?"))
            continue
        mod.register(sub)
    return parser


def _missing_message(command: str, pkg: str) -> str:
    return (f"rlwpr {command} needs '{pkg}', which is not installed; "
            "install the extras with: pip install 'rlwpr[all]'")


def _missing(pkg: str):
    def run(args: argparse.Namespace) -> int:
        print(_missing_message(args.command, pkg), file=sys.stderr)
        return 2

    return run


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    import signal

    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler and getattr(
            signal.getsignal(signal.SIGINT), "__name__", "") == "_interrupted_at_start":
        signal.signal(signal.SIGINT, signal.default_int_handler)  # see rlwpr/__init__.py
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 0
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        # the commands that write files catch it themselves and say what they left
        from .commands._args import interrupted

        return interrupted("rlwpr: interrupted")
    except ModuleNotFoundError as exc:
        # subcommands import their optional dependencies (Pinocchio, matplotlib, ...)
        # when they run; a missing one is reported here, once for every command
        if not exc.name or exc.name.split(".")[0] == "rlwpr":
            raise
        print(_missing_message(args.command, exc.name), file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
