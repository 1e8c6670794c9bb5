"""argparse ``type=`` validators shared by every ``coman`` subcommand.

Each checks one kind of value while the command line is parsed, before any work starts,
and raises ``argparse.ArgumentTypeError`` with what was expected; argparse puts the
option's name in front ("argument --config: DIR: is a folder, expected a file") and the
parser of cli.py prints it as one line with exit status 2.  Paths are returned as given
(str): the tools print them back as the user wrote them."""
from __future__ import annotations

import argparse
import math
import os
from pathlib import Path


def _fail(msg: str):
    raise argparse.ArgumentTypeError(msg)


# ------------------------------------------------------------------ paths

def existing_file(s: str) -> str:
    """A regular file that exists and can be read (configurations, gains, trajectories)."""
    p = Path(s)
    if p.is_dir():
        _fail(f"{s}: is a folder, expected a file")
    if not p.exists():
        _fail(f"{s}: no such file")
    if not p.is_file():
        _fail(f"{s}: not a regular file")
    if not os.access(p, os.R_OK):
        _fail(f"{s}: not readable")
    return s


def existing_dir(s: str) -> str:
    """A folder that exists (an experiment folder to read)."""
    p = Path(s)
    if not p.exists():
        _fail(f"{s}: no such folder")
    if not p.is_dir():
        _fail(f"{s}: is a file, expected a folder")
    return s


def output_file(s: str) -> str:
    """A file to write in a folder that already exists: a missing folder is a typo more
    often than a wish, so nothing is created."""
    p = Path(s)
    if not s or p.is_dir():
        _fail(f"{s or repr(s)}: is a folder, expected a file name")
    parent = p.parent
    if not parent.exists():
        _fail(f"{s}: folder {parent} does not exist (create it first)")
    if not parent.is_dir():
        _fail(f"{s}: {parent} is not a folder")
    if not os.access(parent, os.W_OK):
        _fail(f"{s}: folder {parent} is not writable")
    return s


def output_dir(s: str) -> str:
    """A folder to write results into, created (with its parents) if missing: it must not be
    an existing file, nor lie under one."""
    p = Path(s)
    if not s:
        _fail("'': expected a folder name")
    if p.exists() and not p.is_dir():
        _fail(f"{s}: is a file, expected a folder")
    ancestor = p
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        _fail(f"{s}: {ancestor} is a file, cannot create a folder in it")
    if not os.access(ancestor, os.W_OK):
        _fail(f"{s}: folder {ancestor} is not writable")
    return s


# ------------------------------------------------------------------ numbers

def finite_float(s: str) -> float:
    try:
        x = float(s)
    except ValueError:
        _fail(f"expected a number, got {s!r}")
    if not math.isfinite(x):
        _fail(f"expected a finite number, got {s!r}")
    return x


def positive_float(s: str) -> float:
    x = finite_float(s)
    if not x > 0:
        _fail(f"expected a number > 0, got {s!r}")
    return x


def nonnegative_float(s: str) -> float:
    x = finite_float(s)
    if not x >= 0:
        _fail(f"expected a number >= 0, got {s!r}")
    return x


def _integer(s: str) -> int:
    try:
        return int(s)
    except ValueError:
        _fail(f"expected an integer, got {s!r}")


def positive_int(s: str) -> int:
    n = _integer(s)
    if n < 1:
        _fail(f"expected an integer >= 1, got {s!r}")
    return n


def nonnegative_int(s: str) -> int:
    n = _integer(s)
    if n < 0:
        _fail(f"expected an integer >= 0, got {s!r}")
    return n


# ------------------------------------------------------------------ lists

def comma_choices(choices, noun: str):
    """A validator of a comma-separated list of ``choices`` ("A,B"); returns the text as
    given (the tools split it themselves)."""
    def check(s: str) -> str:
        for item in s.split(","):
            if item not in choices:
                _fail(f"unknown {noun} {item!r} (expected a comma list of {', '.join(choices)})")
        return s
    check.__name__ = f"{noun}_list"
    return check
