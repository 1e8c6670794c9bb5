"""Reading and writing the gains file through the C++ loader (one validation)."""
from __future__ import annotations

from . import _core, repo_root


def default_gains_path():
    return repo_root() / "config" / "gains.yaml"


def default_weights_path():
    return repo_root() / "config" / "lqr.yaml"


def load(path=None) -> dict:
    return _core.load_gains(str(path or default_gains_path()))


def save(gains: dict, path, header: str = "") -> None:
    _core.save_gains(gains, str(path), header, True)
