"""Typed views of what the bindings take and return as dicts and strings.

``Gains`` (one phase's block for one controller) and ``ControllerOutput`` (what
``Controller.compute`` returns) are dataclasses with numpy attributes; each is also a
read-only mapping with the dict's keys, so code written for the dicts keeps working
(``out["volts"]``, ``dict(gains)``), and ``from_dict`` / ``to_dict`` convert both ways.  The
sensor frame is the C++ ``SensorFrame`` itself (``coman.loop.SensorFrame``, numpy attributes,
``SensorFrame.from_dict`` / ``to_dict``).

``Phase`` and ``Mode`` are enums that are strings: every function taking ``"DS"`` or
``"hold"`` takes ``Phase.DS`` or ``Mode.HOLD`` as well, and ``Phase("DS")`` reads the string.
The controllers are not an enum: they are the C++ registry's (``registered_controllers()``),
an open set a new controller joins in one place (docs/controllers.md).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from enum import Enum

import numpy as np

from . import _core

__all__ = ["Phase", "Mode", "Gains", "ControllerOutput", "SensorFrame", "registered_controllers",
           "GAIN_NAMES", "PHASES"]

SensorFrame = _core.loop.SensorFrame
GAIN_NAMES = ("K_m1", "K_m2", "K_j1", "K_j2")


class Phase(str, Enum):
    """The support phases (Fig. 6): a str, so ``Phase.DS == "DS"``."""
    DS = "DS"
    LSS = "LSS"
    RSS = "RSS"

    def __str__(self) -> str:
        return self.value


PHASES = tuple(p.value for p in Phase)


class Mode(str, Enum):
    """The daemon's modes (docs/daemon.md, "Modes"); the first four are the ones a run may
    start in or an operator may ask for."""
    IDLE = "idle"
    HOLD = "hold"
    BALANCE = "balance"
    WALK = "walk"
    SAFE = "safe"
    ESTOP = "estop"
    DAMP = "damp"

    def __str__(self) -> str:
        return self.value


def registered_controllers() -> tuple[str, ...]:
    """The names of the controllers registered in C++ (controller_registry.hpp), in
    registration order: the paper's A, B and C first."""
    return tuple(c["name"] for c in _core.controllers())


def _vec6(name: str, v) -> np.ndarray:
    a = np.array(v, dtype=float).reshape(-1)
    if a.shape != (6,):
        raise ValueError(f"{name}: expected 6 values (drive order LA LK LH RH RK RA), got shape {np.shape(v)}")
    return a


class _DictView(Mapping):
    """The dataclass's fields as the mapping the bindings' dict had (keys in field order)."""

    def __getitem__(self, key):
        if key not in self._keys():
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self):
        return iter(self._keys())

    def __len__(self):
        return len(self._keys())

    @classmethod
    def _keys(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self._keys()}

    @classmethod
    def from_dict(cls, d: Mapping):
        unknown = set(d) - set(cls._keys())
        if unknown:
            raise KeyError(f"{cls.__name__}: unknown field(s) {', '.join(sorted(map(str, unknown)))} "
                           f"(expected {', '.join(cls._keys())})")
        return cls(**d)


def _zeros() -> np.ndarray:
    return np.zeros(6)


@dataclass(eq=False)
class Gains(_DictView):
    """One block of gains (V/rad, V s/rad per drive); a controller reads the ones it uses
    (``_core.controllers()[i]["gains"]``), the others are 0.  A dict with any of the four
    keys (what ``load_gains`` gives per phase and controller) converts by ``from_dict``."""
    K_m1: np.ndarray = field(default_factory=_zeros)
    K_m2: np.ndarray = field(default_factory=_zeros)
    K_j1: np.ndarray = field(default_factory=_zeros)
    K_j2: np.ndarray = field(default_factory=_zeros)

    def __post_init__(self):
        for k in GAIN_NAMES:
            a = _vec6(k, getattr(self, k))
            if not np.all(np.isfinite(a)):
                raise ValueError(f"gains: {k} must be finite")
            setattr(self, k, a)


@dataclass(eq=False)
class ControllerOutput(_DictView):
    """What a controller's ``compute`` returns: the volts after saturation, before it, which
    drives saturated (bit per drive), the fault bits, and the motor reference (theta_d,
    its rate and the feed-forward voltage, eqs. C1-C2)."""
    volts: np.ndarray
    unsaturated: np.ndarray
    saturated: int
    fault: int
    theta_d: np.ndarray
    theta_dot_d: np.ndarray
    v_ff: np.ndarray

    def __post_init__(self):
        for k in ("volts", "unsaturated", "theta_d", "theta_dot_d", "v_ff"):
            setattr(self, k, _vec6(k, getattr(self, k)))
        self.saturated = int(self.saturated)
        self.fault = int(self.fault)
