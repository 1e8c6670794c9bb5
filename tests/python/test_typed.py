"""coman.typed: the controller names come from the C++ registry (and the tools' lists with
them); gains, controller outputs and sensor frames have classes with numpy attributes that
convert to and from the bindings' dicts, which keep working; the phase and mode enums are
strings, taken wherever the strings were."""
import numpy as np
import pytest

from coman import _core, gains_io, load_models, loop, sim
from coman.typed import ControllerOutput, Gains, Mode, Phase, SensorFrame, registered_controllers


def test_controller_names_are_the_registrys_and_the_tools_use_them():
    from coman import campaign, experiment, gains_push
    names = registered_controllers()
    assert names == tuple(c["name"] for c in _core.controllers())
    assert names[:3] == ("A", "B", "C")   # the paper's, registered first
    assert gains_push.CONTROLLERS == names and campaign.CONTROLLERS == names
    import argparse
    p = argparse.ArgumentParser()
    experiment.add_arguments(p)
    assert p.get_default("controllers") == ",".join(names)
    with pytest.raises(SystemExit):
        p.parse_args(["walk", "--controllers", "A,Z"])


def test_gains_and_controller_output_are_typed_and_still_read_as_dicts():
    g_dict = gains_io.load()["DS"]["B"]
    g = Gains.from_dict(g_dict)
    assert isinstance(g.K_m1, np.ndarray) and g.K_m1.shape == (6,)
    assert np.array_equal(g.K_j1, np.asarray(g_dict["K_j1"], float))
    assert set(g) == {"K_m1", "K_m2", "K_j1", "K_j2"} and np.array_equal(g["K_m2"], g.K_m2)
    back = g.to_dict()
    assert all(np.array_equal(back[k], np.asarray(g_dict[k], float)) for k in g_dict)
    assert np.array_equal(Gains.from_dict({"K_m1": [1.0] * 6}).K_j2, np.zeros(6))   # unused: 0
    with pytest.raises(ValueError, match="K_m1: expected 6 values"):
        Gains(K_m1=[1.0, 2.0])
    with pytest.raises(ValueError, match="K_m2 must be finite"):
        Gains(K_m2=[np.nan] * 6)
    with pytest.raises(KeyError, match="unknown field.*K_x"):
        Gains.from_dict({"K_x": np.zeros(6)})

    model = load_models().model(Phase.DS)   # an enum where the string was
    ctrl = _core.Controller(model, "B", g.to_dict(), True, 24.0)
    q = np.full(6, 0.05)
    raw = ctrl.compute(q, np.zeros(6), q, np.zeros(6), np.zeros(6))
    out = ControllerOutput.from_dict(raw)
    assert np.array_equal(out.volts, raw["volts"]) and out["fault"] == raw["fault"] == out.fault
    assert np.any(out.volts != 0.0) and out.v_ff.shape == (6,)
    assert set(out.to_dict()) == set(raw)


def test_sensor_frame_round_trips_and_enums_are_taken_where_strings_were():
    plant = sim.make_plant("reduced")
    plant.reset(q=[0.02] * 6)
    d = plant.sensors()
    f = SensorFrame.from_dict(d)
    assert f.seq == d["seq"] and np.array_equal(f.q, d["q"])
    back = f.to_dict()
    assert set(back) == {"utime", "seq", "q", "qdot", "theta", "theta_dot", "tau", "ft_left", "ft_right"}
    assert all(np.array_equal(back[k], d[k]) for k in d)
    assert SensorFrame.from_dict(back).to_dict()["ft_left"].tolist() == back["ft_left"].tolist()

    assert Phase("LSS") is Phase.LSS and Phase.RSS == "RSS" and str(Mode.HOLD) == "hold"
    ctl = loop.ControlLoop(plant="reduced", controller="A", mode=Mode.HOLD)
    ctl.tick(f)
    ctl.set_mode(Mode.BALANCE)
    ctl.tick(plant.sensors())
    assert ctl.status().mode == Mode.BALANCE
    ctl.set_gains(Phase.DS, "A", Gains.from_dict(gains_io.load()["DS"]["A"]), seq=7)   # a Gains where the dict was
    ctl.tick(plant.sensors())
    assert ctl.acks()[-1][:2] == (7, True)
