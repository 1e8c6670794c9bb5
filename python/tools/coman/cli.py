"""The ``coman`` command: one subcommand per tool."""
from __future__ import annotations

import argparse
import sys

from . import ConfigError, ModelError


def _subcommands():
    # name -> module with add_arguments(parser) and run(args) -> int
    from . import (analyze, bandwidth, check, experiment, gains_push, model_summary, monitor,
                   report, spy, trajectory, tune)
    return {"model": model_summary, "tune": tune, "check": check, "bandwidth": bandwidth,
            "trajectory": trajectory, "experiment": experiment, "analyze": analyze,
            "report": report, "spy": spy, "gains": gains_push, "monitor": monitor}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="coman",
        description="COMAN compliant-humanoid control stack (Spyrakos-Papastavridis et al., JMR 2018)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name, mod in _subcommands().items():
        sp = sub.add_parser(name, help=mod.HELP, description=mod.__doc__)
        mod.add_arguments(sp)
        sp.set_defaults(_run=mod.run)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except (ConfigError, ModelError, ValueError, FileNotFoundError) as e:
        print(f"coman {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
