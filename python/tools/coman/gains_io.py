"""Reading and writing the gains file through the C++ loader (one validation)."""
from __future__ import annotations

from . import _core, data_path


def default_gains_path():
    return data_path("config", "gains.yaml")


def default_weights_path():
    return data_path("config", "lqr.yaml")


def load(path=None) -> dict:
    return _core.load_gains(str(path or default_gains_path()))


def save(gains: dict, path, header: str = "") -> None:
    _core.save_gains(gains, str(path), header, True)
