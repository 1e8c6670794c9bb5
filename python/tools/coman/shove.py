"""Shoves sized for an initial CoM speed (paper §5.1: pushes "conducing to initial CoM
velocities of approximately 0.2-0.6 m/s"; docs/experiments.md, "Pushes").

The initial CoM speed of a shove is the robot's CoM speed at the shove's end, from the
simulated plant's own truth (not the robot's CoM estimate, which assumes flat feet: a shove
that rolls a foot leaves it wrong).  It depends on the plant: with the feet bolted (the
reduced plant) the ground takes part of the shove's impulse through the ankles, with free
feet (contact, MuJoCo) the foot rolls onto its toe within the shove and almost all of it
goes into the CoM (speed ~ F dt / m).  So each plant gets its own force for a speed, found on
that plant: the standing robot under controller A's joint control (the same as the daemon's
beneath the CoP layer, which hardly acts within the shove's 0.1 s), a few secant steps on
F(v)."""
from __future__ import annotations

import numpy as np

DURATION = 0.1   # s, a shove
START = 0.1      # s into the probe
TOLERANCE = 0.005   # relative, on the speed


def shove_speed(plant_name: str, force: float, duration: float = DURATION) -> float:
    """The CoM speed (m/s, truth) at the end of a rear shove of `force` N for `duration` s at
    the upper body, the robot standing in its initial posture under controller A."""
    from . import gains_io, load_models, sim
    models = load_models()
    plant = sim.make_plant(plant_name)
    if plant_name == "reduced":
        plant.reset(q=[0.0] * 6)
    else:
        plant.reset()
    plant.add_push(force, [1.0, 0.0], START, duration)
    pol = sim.controller_policy(models.model("DS"), "A", gains_io.load()["DS"]["A"], np.zeros((1, 6)))
    log = plant.simulate(pol, START + duration + 0.01)
    t = np.asarray(log["t"])
    k = int(np.searchsorted(t, START + duration - 1e-9))
    return float(np.asarray(log["com_vel"])[min(k, len(t) - 1), 0])


def shove_force(plant_name: str, v0: float, duration: float = DURATION) -> tuple[float, float]:
    """(force N, the speed it gives m/s) of the shove giving the CoM speed v0 at its end on
    the plant: secant steps from the free-body impulse m v0 / duration."""
    from . import load_models
    f = float(load_models().model("DS").total_mass) * v0 / duration
    v = shove_speed(plant_name, f, duration)
    for _ in range(8):
        if abs(v - v0) <= TOLERANCE * v0:
            return f, v
        f *= v0 / v
        v = shove_speed(plant_name, f, duration)
    if abs(v - v0) > TOLERANCE * v0:
        raise RuntimeError(f"shove sizing on the {plant_name} plant: {v0} m/s not reached within "
                           f"{100 * TOLERANCE:g} % (last {f:.1f} N gave {v:.3f} m/s)")
    return f, v

