"""The daemon's control loop from Python (C++ ``ControlLoop``, bound as ``coman._core.loop``).

The same loop object ``coman_daemon`` runs: modes, the phase FSM with its switching
condition, the CoP estimate and CoP/ZMP layer, the safety chain (pre-check, soft stop,
saturation, slew limit), bumpless transfer and the registered controllers.  Any simulator
drives it by handing it one sensor frame per control period (docs/sim.md, "The daemon's
loop from Python")::

    from coman import loop, sim
    plant = sim.make_plant("contact")
    plant.reset(q=[0.0] * 6)
    ctl = loop.ControlLoop(plant="contact", controller="B", mode="hold")
    for _ in range(1000):
        volts = ctl.tick(plant.sensors())     # a dict, or a loop.SensorFrame
        plant.step(volts)
    print(ctl.status())                       # mode, phase, controller, faults by name, ...

On the same plant the ticks are the daemon's, to the bit (tests/python/test_loop.py).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _core, data_path

_loop = _core.loop   # a pybind11 submodule: reached by attribute
SensorFrame = _loop.SensorFrame

__all__ = ["ControlLoop", "LoopStatus", "SensorFrame", "default_daemon_config"]


def default_daemon_config():
    return data_path("config", "daemon.yaml")


@dataclass(frozen=True)
class LoopStatus:
    """What the loop is doing after a tick (names, not codes)."""
    mode: str
    phase: str
    controller: str
    faults: list = field(default_factory=list)   # fault names (controller_status_t FAULT_*, lower case)
    fault_flags: int = 0
    ticks: int = 0
    time: float = 0.0                            # s of loop time
    volts: np.ndarray = None                     # the command of the last tick
    saturated: int = 0                           # bit per drive
    slew_limited: int = 0
    q_d: np.ndarray = None                       # the reference the controller used
    cop_valid: bool = False
    cop_x: float = 0.0
    com_x: float = 0.0
    switching_margin: float = 0.0
    switch_count: int = 0
    last_switch_jump: float = 0.0
    max_switch_jump: float = 0.0
    switch_violations: int = 0
    ft_switches: int = 0                         # walk.switch_on forces: switches the FT sensors triggered
    forced_switches: int = 0                     # ... and those forced at the window's end
    # the last switch's raw jump per drive, split (cpp/daemon/switch_jump.hpp): feedforward,
    # ds_averaging, gains, ds_legs, ds_feedforward and their sum total
    last_switch_terms: dict = field(default_factory=dict)
    switch_deferred_ticks: int = 0               # ticks walk.switch_instant least_jump held switches back
    ds_per_leg: bool = False                     # walk.ds_law in force: the per-leg DS law
    ds_whole_body: bool = False                  # walk.ds_feedforward whole_body
    ds_right_share: float = 0.5                  # the right foot's load share its feed-forward uses now
    walk_finished: bool = False
    finished: bool = False


class ControlLoop:
    """The daemon's loop.  ``config``: a daemon configuration (default config/daemon.yaml);
    keyword options override it as coman_daemon's flags do: ``controller`` (any registered
    name), ``feedforward``, ``gains``, ``plant`` (which plant the frames come from: decides
    the ``auto`` choices and, for ``reduced``, that a phase switch remaps its state),
    ``hal``, ``trajectory``, ``switch_on``, ``cop_feedback``, ``switch_instant``,
    ``switch_jump_target``, ``ds_law``, ``ds_feedforward``, ``gain_blend``, ``bumpless_transfer``, ``bumpless_time_constant``, ``rate_hz``,
    ``initial_phase``.
    ``mode``: the initial mode (idle, hold, balance, walk); ``setpoint``: the balance set-point;
    ``on_phase(name)``: called at each phase switch, before the tick's command is returned
    (the reduced plant's ``set_phase``)."""

    def __init__(self, config=None, *, mode: str = "hold", setpoint=None, on_phase=None, **options):
        self._loop = _loop.ControlLoop(str(config or default_daemon_config()), options, mode,
                                       None if setpoint is None else np.asarray(setpoint, float), on_phase)

    def tick(self, frame) -> np.ndarray:
        """One control period on ``frame`` (a SensorFrame or a dict as Plant.sensors()
        returns): the six volts to apply until the next frame."""
        return self._loop.tick(frame)

    def status(self) -> LoopStatus:
        return LoopStatus(**self._loop.status())

    # The operator's commands, as coman_daemon takes them over LCM (applied at the next tick).
    def set_mode(self, mode: str):
        self._loop.set_mode(mode)

    def set_controller(self, controller: str, tracking: bool = True):
        self._loop.set_controller(controller, tracking)

    def set_setpoint(self, q):
        self._loop.set_setpoint(np.asarray(q, float))

    def set_gains(self, phase: str, controller: str, gains: dict, seq: int = 0):
        self._loop.set_gains(phase, controller, {k: np.asarray(v, float) for k, v in dict(gains).items()}, seq)

    def acks(self):
        return self._loop.acks()

    def estop(self):
        self._loop.estop()

    def reset(self):
        self._loop.reset()

    def heartbeat(self):
        self._loop.heartbeat()

    def report_fall(self, why: str):
        self._loop.report_fall(why)

    def request_shutdown(self):
        """Ramp to 0 V; ``finished`` once there."""
        self._loop.request_shutdown()

    @property
    def finished(self) -> bool:
        return self._loop.finished

    @property
    def rate_hz(self) -> float:
        return self._loop.rate_hz

    @property
    def trajectory_duration(self) -> float:
        return self._loop.trajectory_duration

    def trajectory_start(self) -> np.ndarray:
        return self._loop.trajectory_start()

    def effective_config(self) -> str:
        return self._loop.effective_config()
