"""The ``coman`` command: one subcommand per tool.

Bad input is refused the same way by every subcommand: one line on stderr naming the
file, field or option and what was expected, exit status 2, no traceback.  Paths and
numbers are checked while the command line is parsed (the ``type=`` validators of
cli_types.py), before any work starts; what only the work can find (a file's content, a
robot limit) raises one of errors.input_errors(), turned into that line here.  Any other
exception is a bug and keeps its traceback."""
from __future__ import annotations

import argparse
import os
import select
import signal
import sys

from .errors import input_errors


def _subcommands():
    # name -> module with add_arguments(parser) and run(args) -> int
    from . import (analyze, bandwidth, calibrate, campaign, check, experiment, gains_push, model_summary,
                   monitor, replay, report, sim_robot, spy, trajectory, tune)
    return {"model": model_summary, "tune": tune, "check": check, "bandwidth": bandwidth,
            "trajectory": trajectory, "experiment": experiment, "campaign": campaign, "analyze": analyze,
            "report": report, "replay": replay, "spy": spy, "gains": gains_push, "monitor": monitor,
            "sim-robot": sim_robot, "calibrate": calibrate}


class OneLineParser(argparse.ArgumentParser):
    """argparse's errors as one line (argparse prints the usage first): "coman model: error:
    argument --km1: expected a number > 0, got '-5' (see coman model --help)".  Sub-parsers
    are made of the same class."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="coman",
        description="COMAN compliant-humanoid control stack (Spyrakos-Papastavridis et al., JMR 2018)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name, mod in _subcommands().items():
        sp = sub.add_parser(name, help=mod.HELP, description=mod.__doc__)
        mod.add_arguments(sp)
        sp.set_defaults(_run=mod.run)
    return p


def one_line(e: BaseException) -> str:
    """The message of an error on one line (PyYAML's, for one, span several)."""
    if isinstance(e, OSError) and e.filename is not None and e.strerror:
        return f"{e.filename}: {e.strerror}"
    return "; ".join(s for s in (ln.strip() for ln in str(e).splitlines()) if s) or type(e).__name__


def _stdout_is_closed() -> bool:
    """True when stdout is a pipe whose reader has gone (`coman model --json | head`), as
    opposed to a broken pipe of our own (a subprocess, a socket), which is a bug."""
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(ev & select.POLLERR for _, ev in poller.poll(0))
    except (OSError, ValueError, AttributeError):
        return False


def _main(argv) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except BrokenPipeError:
        raise
    except input_errors() + (OSError,) as e:
        print(f"coman {args.command}: error: {one_line(e)}", file=sys.stderr)
        return 2


def main(argv=None) -> int:
    try:
        return _main(argv)
    except BrokenPipeError:
        if not _stdout_is_closed():
            raise
        # The reader stopped reading, as `head` does: end quietly with the status a shell
        # shows for SIGPIPE; stdout goes to /dev/null so the interpreter's last flush of
        # what is still buffered does not complain.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE


if __name__ == "__main__":
    sys.exit(main())
