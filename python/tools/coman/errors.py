"""Errors that mean bad input, not a bug: `coman` (cli.main) prints each as one line
naming the file, field or option and exits with status 2; any other exception keeps its
traceback.

ConfigError (a YAML configuration or gains file) and ModelError (a URDF or model
specification) come from the C++ core; LogError (logs.py) is a bad daemon log; InputError
is everything else a user can get wrong: a value the command line's types cannot judge
alone (a combination of options, a limit of the robot) or a non-YAML input file (a
trajectory CSV, an experiment's runs.json).  All are ValueErrors."""
from __future__ import annotations

from ._core import ConfigError, ModelError


class InputError(ValueError):
    pass


def input_errors() -> tuple:
    """The exception classes that mean bad input (imported late: logs needs numpy)."""
    from .logs import LogError
    return (ConfigError, ModelError, LogError, InputError)
