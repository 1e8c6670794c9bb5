"""The simulated SEA robot (C++ ``coman_sim``, bound as ``coman._core.sim``).

The plants of the registry behind one interface (docs/sim.md; ``plants()`` lists them):

- ``reduced``: the paper's own simulation (sec. 5.2), the DS, LSS and RSS flexible-joint
  models switched by ``plant.set_phase("LSS")`` etc. (velocity Verlet, 1 ms);
- ``contact``: a planar floating-base robot on compliant heel/toe contacts with friction
  (semi-implicit Euler with implicit contact damping, 0.2 ms);
- ``mujoco``: the contact plant's drives on MuJoCo's rigid bodies and soft contacts
  (models/coman_sagittal_mujoco.xml, 1 ms; ``mujoco={"model": ..., "joint_map": ...}``).

Example::

    from coman import sim
    plant = sim.make_plant("contact", internal_step=1e-4, sensors={"noise": True})   # finer than the 0.2 ms default
    plant.reset(q=[0.0] * 6)                   # standing, motors at the static equilibrium
    pd = sim.BaselineMotorPd(plant)            # a test/baseline policy, not a paper controller
    pd.add_setpoint([-0.3, 0.3, 0.3, 0.3, 0.3, -0.3], t=0.5)
    log = plant.simulate(pd, 3.0)              # dict of numpy arrays, runs in C++
    log = plant.simulate_open_loop(lambda t: [0.0] * 6, 0.5)

A registered joint controller alone (frame + reference -> volts), without the daemon's
modes, FSM or safety chain: ``sim.Controller(models.model("DS"), "B", gains, tracking=True)``
and ``.compute(q, qdot, theta, theta_dot, q_d, ...)``; ``sim.controllers()`` lists the
registered ones.  The daemon's whole loop: ``coman.loop.ControlLoop``.

Options are keyword arguments (nested dicts for ``sensors``, ``fall``, ``contact``);
``default_options()`` lists them all with their defaults.  Unknown or invalid options
raise ``OptionsError`` (a ``ValueError``) naming the field.
"""
from __future__ import annotations

from . import DRIVES, _core, default_config

_sim = _core.sim   # a pybind11 submodule: reached by attribute, not by import machinery
BaselineMotorPd = _sim.BaselineMotorPd
ContactPlant = _sim.ContactPlant
OptionsError = _sim.OptionsError
Plant = _sim.Plant
PlantState = _sim.PlantState
ReducedPlant = _sim.ReducedPlant
MujocoPlant = getattr(_sim, "MujocoPlant", None)   # None in a build without MuJoCo
plants = _sim.plants            # the registry: [{name, description, free_feet}]
mujoco_version = _sim.mujoco_version
VoltagePolicy = _sim.VoltagePolicy
ControllerPolicy = _sim.ControllerPolicy
controller_policy = _sim.controller_policy   # the paper's controllers A, B, C as a policy
cop_from_ft = _sim.cop_from_ft
Controller = _core.Controller                # any registered controller: frame + reference -> volts
controllers = _core.controllers              # the registry: name, wire code, description, gains
default_options = _sim.default_options
validate_options = _sim.validate_options

__all__ = ["make_plant", "default_options", "validate_options", "cop_from_ft", "Plant",
           "ReducedPlant", "ContactPlant", "MujocoPlant", "PlantState", "plants", "plant_names", "VoltagePolicy",
           "BaselineMotorPd", "ControllerPolicy", "controller_policy", "Controller", "controllers",
           "OptionsError", "DRIVES"]


def make_plant(kind: str = "contact", config=None, damping_variant: str = "", **options) -> Plant:
    """The plant of that registry name (``plant_names()``) from a config file (default:
    config/coman.yaml); an unknown name raises OptionsError listing the names."""
    return _sim.make_plant(kind, str(config or default_config()), damping_variant, options)


def plant_names() -> list[str]:
    """The registry's plant names, in its order."""
    return [p["name"] for p in plants()]
