"""Finding and starting coman_daemon from the tools and tests."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path


def daemon_binary() -> Path:
    """The coman_daemon installed with this package (scripts/setup builds it)."""
    here = Path(__file__).resolve().parent / "bin" / "coman_daemon"
    if here.is_file() and os.access(here, os.X_OK):
        return here
    found = shutil.which("coman_daemon")
    if found:
        return Path(found)
    raise FileNotFoundError("coman_daemon is not installed with the coman package "
                            "(run scripts/setup) and not on PATH")


def start(args, **popen_kwargs) -> subprocess.Popen:
    return subprocess.Popen([str(daemon_binary()), *map(str, args)], **popen_kwargs)
