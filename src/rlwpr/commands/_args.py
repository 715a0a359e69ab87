"""Argument checks shared by the subcommands: ranges, output paths, input files.

Every check runs before a command does any work (argparse ``type=`` functions
run while the command line is parsed; the path checks at the top of each
``run``), so a bad argument costs nothing and never leaves partial output.
Errors are ``argparse.ArgumentTypeError`` (argparse prints the usage and exits
2) or :class:`UsageError` (the command prints one line and exits 2).

The upper bounds keep one argument from asking for unbounded memory or time;
they are far above anything the experiments use and say so in ``--help``.
"""

from __future__ import annotations

import argparse
import os
import stat
import sys
import zipfile
from collections.abc import Callable

from .._files import destination

#: Largest random seed accepted (numpy's SeedSequence takes any non-negative
#: integer; 2³²−1 keeps seeds portable to other tools).
MAX_SEED = 2**32 - 1
#: Largest data set (100 Hz samples): about 10 h of simulated movement; the
#: simulation needs ~5 min and ~1 GB per 10⁶ samples.
MAX_SAMPLES = 10_000_000
#: Largest number of training presentations (days of training at the
#: learners' speed on the paper's data).
MAX_PRESENTATIONS = 100_000_000


class UsageError(ValueError):
    """A command-line argument that is out of range or names an unusable path."""


def interrupted(message: str) -> int:
    """Report Ctrl-C in one line on stderr (after ending a terminal progress bar's line);
    returns the exit code 130 (128 + SIGINT)."""
    sys.stderr.write(("\n" if sys.stderr.isatty() else "") + message + "\n")
    sys.stderr.flush()
    return 130


def plain_help(doc: str | None) -> str:
    """A module docstring as ``--help`` text: reST literals (double back-quotes) become
    single quotes, ``:mod:`x``` roles their name."""
    import re

    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", doc or "")
    return text.replace("``", "'")


def int_range(lo: int, hi: int, what: str = "") -> Callable[[str], int]:
    """An argparse ``type=``: an integer in [lo, hi] (decimal, ``1e6`` or ``10**6`` refused
    with a clear message)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not an integer (write it out, e.g. 1000000)") from None
        if not lo <= v <= hi:
            extra = f" ({what})" if what else ""
            raise argparse.ArgumentTypeError(f"{v} is out of range: must be in [{lo}, {hi}]"
                                             f"{extra}")
        return v

    parse.__name__ = "integer"  # argparse names the type in its messages
    return parse


seed_type = int_range(0, MAX_SEED, "a random seed")


def output_file(path: str, option: str = "--out", suffix: str | None = None,
                what: str = "") -> str:
    """Check that ``path`` can be written as a file, before any work: not a folder, its
    folder exists and is writable, and (``suffix``, e.g. ".npz") its name ends as the
    format written (a name promising another format, ``p.csv``, is refused rather than
    silently filled with .npz data). Returns the path."""
    if not path:
        raise UsageError(f"{option}: empty path")
    if os.path.isdir(path):
        raise UsageError(f"{option} {path}: is a folder; give a file name")
    if os.path.exists(path) and not os.path.isfile(path):
        raise UsageError(f"{option} {path}: exists and is not a regular file")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise UsageError(f"{option} {path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK) or (os.path.exists(path) and not os.access(path, os.W_OK)):
        raise UsageError(f"{option} {path}: not writable")
    try:  # what the save will check (a symlink followed; FIFOs, devices, read-only refused)
        dest = destination(path)
    except OSError as exc:
        raise UsageError(f"{option}: {exc.strerror or exc}") from None
    try:
        name_max = os.pathconf(os.path.dirname(os.path.abspath(dest)), "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    if len(os.path.basename(dest).encode("utf-8", "surrogateescape")) > name_max:
        raise UsageError(f"{option}: file name is longer than the {name_max} bytes the file "
                         f"system allows ({len(os.path.basename(dest))} characters)")
    if suffix is not None and not path.lower().endswith(suffix):
        raise UsageError(f"{option} {path}: {what or 'the file'} is written in {suffix} "
                         f"format; give a name ending in {suffix}")
    return path


def output_folder(path: str, option: str = "--out") -> tuple[str, bool]:
    """Check that ``path`` can be used as an output folder: an existing writable folder, or a
    new one whose parent exists (a missing parent is refused rather than created silently).
    Returns (path, whether it already exists)."""
    if not path:
        raise UsageError(f"{option}: empty path")
    if os.path.exists(path):
        if not os.path.isdir(path):
            raise UsageError(f"{option} {path}: exists and is not a folder")
        if not os.access(path, os.W_OK):
            raise UsageError(f"{option} {path}: folder is not writable")
        return path, True
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise UsageError(f"{option} {path}: parent folder {parent} does not exist; "
                         "create it first")
    if not os.access(parent, os.W_OK):
        raise UsageError(f"{option} {path}: cannot create it, {parent} is not writable")
    return path, False


def _kind(names: set[str]) -> str | None:
    if {"header.npy", "F.npy", "G.npy", "S.npy", "lay.npy"} <= names:
        return "model"
    if {"header.npy", "urdf.npy", "R.npy", "b.npy"} <= names:  # SemiparametricDynamics
        return "model"
    if {"header.npy", "Om.npy", "Rp.npy", "W.npy"} <= names:  # SSGPR.save
        return "model"
    if "header.npy" in names and {"q.npy", "movement.npy"} & names:
        return "dataset"
    return None


_WHAT = {"model": "a model file (from model.save, 'rlwpr train', SSGPR.save, or the LWPR C "
                  "library's lwpr_write_binary / lwpr_write_xml)",
         "dataset": "an rlwpr data set file (from 'rlwpr dataset')"}


def input_file(path: str, expected: str) -> str:
    """Check an input file before loading it: it exists, is a regular file and is a file of
    the ``expected`` kind ("model": everything :func:`rlwpr.load` reads — rlwpr networks,
    SSGPR, and the LWPR C library's binary, XML or gzip'd files, recognised by content;
    "dataset"); the message names what it is instead. Returns the path. (Loading still
    validates the content in full.)"""
    from ..lwpr_c import sniff

    if not os.path.exists(path):
        raise UsageError(f"{path}: no such file")
    if os.path.isdir(path):
        raise UsageError(f"{path}: is a folder, expected {_WHAT[expected]}")
    if not stat.S_ISREG(os.stat(path).st_mode):
        raise UsageError(f"{path}: not a regular file, expected {_WHAT[expected]}")
    try:
        with open(path, "rb") as fh:
            head = fh.read(64)
    except OSError as exc:
        raise UsageError(f"{path}: cannot be read ({exc.strerror})") from None
    c_file = sniff(head) in ("lwpr-binary", "lwpr-xml", "gzip")
    if c_file:
        if expected == "model":
            return path
        raise UsageError(f"{path}: looks like a model file of the LWPR C library; expected "
                         f"{_WHAT[expected]}")
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
    except (zipfile.BadZipFile, OSError, ValueError):
        what = ("neither an .npz archive nor an LWPR C-library file" if expected == "model"
                else "not an .npz archive")
        raise UsageError(f"{path}: not {_WHAT[expected]} ({what})") from None
    kind = _kind(names)
    if kind != expected:
        got = f"is {_WHAT[kind]}" if kind else "is an .npz archive but not an rlwpr file"
        raise UsageError(f"{path}: {got}; expected {_WHAT[expected]}")
    return path
