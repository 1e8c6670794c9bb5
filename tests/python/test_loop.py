"""The daemon's ControlLoop from Python (coman.loop): on the same plant it gives the daemon's
ticks to the bit, walking (phase FSM, CoP layer on the contact plant, bumpless transfer at
each switch, the safety chain and the shutdown ramp), compared with the daemon's own log of
the same run; and its status and errors are readable."""
import subprocess
import sys

import numpy as np
import pytest

from coman import logs, loop, sim
from coman.daemon_proc import daemon_binary


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    path = tmp_path_factory.mktemp("traj") / "short.csv"
    r = subprocess.run([sys.executable, "-m", "coman.cli", "trajectory", "--preset", "short", "--output", str(path)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return path


@pytest.mark.parametrize("plant_kind,controller", [("contact", "B"), ("reduced", "A")])
def test_python_loop_gives_the_daemons_ticks_to_the_bit(tmp_path, short, plant_kind, controller):
    duration = 2.5   # s: into the third swing, then the shutdown ramp
    log = tmp_path / "daemon.log"
    subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", plant_kind, "--mode", "walk",
                    "--trajectory", short, "--controller", controller, "--duration", str(duration),
                    "--log", log], check=True, capture_output=True, timeout=600)
    lg = logs.read(log)
    plant = sim.make_plant(plant_kind)
    ctl = loop.ControlLoop(plant=plant_kind, controller=controller, mode="walk", trajectory=str(short),
                           on_phase=plant.set_phase)
    plant.reset(q=ctl.trajectory_start())
    volts, q, phases = [], [], []
    n_run = int(duration * ctl.rate_hz + 0.5)
    while not ctl.finished:
        if len(volts) == n_run:
            ctl.request_shutdown()   # as the daemon's runner at --duration
        frame = plant.sensors()
        v = ctl.tick(frame)
        plant.step(v)
        volts.append(v)
        q.append(frame["q"])
        phases.append(ctl.status().phase)
    volts, q = np.array(volts), np.array(q)
    assert volts.shape == lg.volts.shape
    assert np.array_equal(volts, lg.volts) and np.array_equal(q, lg.q)   # every bit
    st = ctl.status()
    assert st.switch_count >= 3 and {"DS", "LSS", "RSS"} <= set(phases)
    assert st.controller == controller and np.all(st.volts == 0.0) and st.finished
    assert np.max(np.abs(np.diff(volts, axis=0))) <= 1.0 + 1e-12   # the slew limit held


def test_status_names_faults_and_bad_input_is_refused():
    plant = sim.make_plant("reduced")
    plant.reset(q=[0.0] * 6)
    ctl = loop.ControlLoop(plant="reduced", controller="C")
    for _ in range(20):
        plant.step(ctl.tick(plant.sensors()))
    assert (ctl.status().mode, ctl.status().phase, ctl.status().faults) == ("hold", "DS", [])
    frame = loop.SensorFrame(plant.sensors())
    frame.q[2] = np.nan                   # a numpy view on the frame
    ctl.tick(frame)
    st = ctl.status()
    assert st.mode == "safe" and "sensor_nonfinite" in st.faults
    ctl.set_controller("A")
    ctl.tick(plant.sensors())
    assert ctl.status().controller == "A"
    with pytest.raises(ValueError, match="expected 'A', 'B' or 'C', got 'D'"):
        ctl.set_controller("D")
    with pytest.raises(KeyError, match="unknown option 'plnt'"):
        loop.ControlLoop(plnt="contact")
    with pytest.raises(ValueError, match="controller .*got 'Z'"):
        loop.ControlLoop(controller="Z")
    with pytest.raises(KeyError, match="missing field 'theta'"):
        ctl.tick({"utime": 0, "seq": 1, "q": np.zeros(6), "qdot": np.zeros(6)})


def test_the_type_stubs_cover_every_public_binding():
    """coman/_core.pyi names every public name of the bindings (so stubs do not rot)."""
    import ast
    from pathlib import Path

    import coman
    from coman import _core
    tree = ast.parse((Path(coman.__file__).parent / "_core.pyi").read_text())

    def names(body):
        out = {}
        for n in body:
            if isinstance(n, (ast.ClassDef, ast.FunctionDef)):
                out[n.name] = n
            elif isinstance(n, ast.AnnAssign):
                out[n.target.id] = n
        return out
    top = names(tree.body)
    public = lambda m: {n for n in dir(m) if not n.startswith("_")}
    assert public(_core) <= set(top), public(_core) - set(top)
    for sub in ("loop", "sim"):
        assert public(getattr(_core, sub)) <= set(names(top[sub].body)), sub
    assert public(_core.loop.ControlLoop) <= set(names(names(top["loop"].body)["ControlLoop"].body))
    assert public(_core.Controller) <= set(names(top["Controller"].body))
