"""The simulated plants through the bindings (coman.sim): creation and options, the
step/sensors/truth cycle, C++ runs returning numpy arrays, save/restore, pushes, falls."""
import sys

import numpy as np
import pytest

from coman import sim

FIG2 = np.array([-0.3, 0.3, 0.3, 0.3, 0.3, -0.3])


@pytest.fixture(params=["reduced", "contact"])
def kind(request):
    return request.param


def test_make_plant_and_defaults(kind):
    p = sim.make_plant(kind)
    assert p.kind == kind
    assert isinstance(p, sim.ReducedPlant if kind == "reduced" else sim.ContactPlant)
    assert p.io_period == 1e-3
    assert p.internal_step == (1e-3 if kind == "reduced" else 2e-4)
    assert p.integrator == ("velocity-verlet" if kind == "reduced" else "semi-implicit-euler")
    d = sim.default_options()
    assert d["sensors"]["noise"] is False and d["sensors"]["quantise"] is False
    assert d["sensors"]["delay_one_tick"] is False
    assert d["contact"]["heel_x"] == -0.05 and d["contact"]["toe_x"] == 0.09
    assert p.options == d


def test_option_errors_name_the_field():
    with pytest.raises(sim.OptionsError, match="plant option 'stiffnes' is unknown"):
        sim.make_plant("contact", stiffnes=1.0)
    with pytest.raises(sim.OptionsError, match="plant option 'contact.stifness' is unknown"):
        sim.make_plant("contact", contact={"stifness": 1.0})
    with pytest.raises(ValueError, match=r"PlantOptions.contact.friction = -1: must be >= 0"):
        sim.make_plant("contact", contact={"friction": -1})
    with pytest.raises(ValueError, match="must divide io_period"):
        sim.make_plant("reduced", internal_step=3e-4)
    with pytest.raises(ValueError, match="integrator: expected"):
        sim.make_plant("reduced", integrator="euler")
    with pytest.raises(ValueError, match="wrong type"):
        sim.make_plant("reduced", sensors={"noise": "yes please"})
    assert issubclass(sim.OptionsError, ValueError)
    o = sim.validate_options({"sensors": {"noise": True, "noise_std": {"q": 1e-3}}})
    assert o["sensors"]["noise_std"]["q"] == 1e-3 and o["sensors"]["noise_std"]["tau"] == 0.05


def test_step_sensors_truth(kind):
    p = sim.make_plant(kind)
    s = p.sensors()
    assert set(s) == {"utime", "seq", "q", "qdot", "theta", "theta_dot", "tau", "ft_left", "ft_right"}
    assert s["q"].shape == (6,) and s["ft_left"].shape == (6,)
    p.step(np.zeros(6))
    s = p.sensors()
    assert s["utime"] == 1000 and s["seq"] == 1
    t = p.truth()
    assert t["phase"] == "DS" and t["left"]["contact"] and t["right"]["contact"]
    assert abs(t["left"]["force"][1] + t["right"]["force"][1] - p.total_mass * 9.81) < 1.0
    with pytest.raises(ValueError, match="volts: expected 6 values"):
        p.step(np.zeros(5))


def test_simulate_open_loop_array_constant_callable(kind):
    p = sim.make_plant(kind)
    st = p.save()
    log = p.simulate_open_loop(np.zeros((10, 6)), 0.05)
    assert log["t"].shape == (51,) and log["q"].shape == (51, 6) and log["upper_body"].shape == (51, 3)
    assert np.isnan(log["volts"][-1]).all() and (log["volts"][:-1] == 0).all()
    assert len(log["phase"]) == 51 and log["contact_left"].dtype == bool
    p.restore(st)
    log2 = p.simulate_open_loop([0.0] * 6, 0.05)
    np.testing.assert_array_equal(log["q"], log2["q"])
    p.restore(st)
    log3 = p.simulate_open_loop(lambda t: np.full(6, 2.0 * t), 0.05)
    np.testing.assert_allclose(log3["volts"][10], 2.0 * 0.010, rtol=1e-12)
    with pytest.raises(ValueError, match=r"volts must be 6 values or an \(n, 6\) array"):
        p.simulate_open_loop(np.zeros((3, 5)), 0.01)


def python_calls_during(f, *args):
    """f(*args) under a profiler: its result and the Python functions called meanwhile
    (one code name per call)."""
    calls = []

    def profile(frame, event, arg):
        if event == "call":
            calls.append(frame.f_code.co_name)

    sys.setprofile(profile)
    try:
        out = f(*args)
    finally:
        sys.setprofile(None)
    return out, calls


def test_a_cpp_policy_run_stays_in_cpp():
    """With a C++ policy the 2000 ticks run without one Python call; the same controller
    behind a Python callable costs one call per tick (what the profiler would have seen)
    and gives the identical run."""
    p = sim.make_plant("contact")
    pd = sim.BaselineMotorPd(p)
    pd.add_setpoint(FIG2, t=0.2)
    st = p.save()
    log, calls = python_calls_during(p.simulate, pd, 2.0)
    assert calls == []
    assert not p.fallen and log["t"][-1] == pytest.approx(2.0)
    np.testing.assert_allclose(log["q"][-1], FIG2, atol=2e-3)

    def policy(sensors, t):
        return pd.compute(p)   # the plant's current frame and time: what the C++ run passes

    p.restore(st)
    log_py, calls = python_calls_during(p.simulate, policy, 2.0)
    assert calls.count("policy") == 2000
    for k in ("q", "theta", "volts", "com"):
        np.testing.assert_array_equal(log_py[k], log[k])


def test_save_restore_bitwise(kind):
    p = sim.make_plant(kind, sensors={"noise": True, "delay_one_tick": True})
    pd = sim.BaselineMotorPd(p)
    pd.add_setpoint(0.5 * FIG2, t=0.05)
    p.add_push(20.0, start=0.1, duration=0.05)
    p.simulate(pd, 0.1)
    st = p.save()
    assert st.kind == kind and st.tick == 100
    a = p.simulate(pd, 0.3)
    p.simulate(pd, 0.2)
    p.restore(st.copy())
    b = p.simulate(pd, 0.3)
    for k in ("q", "qdot", "theta", "tau", "ft_left", "ft_right", "com", "cop_x"):
        np.testing.assert_array_equal(a[k], b[k])
    other = sim.make_plant("contact" if kind == "reduced" else "reduced")
    with pytest.raises(ValueError, match="restore: state of a"):
        other.restore(st)


def test_push_and_fall(kind):
    p = sim.make_plant(kind)
    pd = sim.BaselineMotorPd(p)
    p.add_push(400.0, direction=[1.0, 0.0], start=0.1, duration=0.3, point=[0.0, 0.14])
    log = p.simulate(pd, 2.0)
    assert p.fallen and log["fallen"][-1] and not log["fallen"][0]
    t = p.truth()
    assert t["fallen"] and t["fall_reason"] == "upper-body pitch above bound" and t["fall_time"] > 0.1
    assert len(log["t"]) < 2001   # the run stopped at the fall
    before = p.sensors()
    p.step(np.zeros(6))
    assert p.sensors()["seq"] == before["seq"]
    with pytest.raises(ValueError, match="direction must be"):
        p.add_push(1.0, direction=[0.0, 0.0])


def test_reduced_phase_switch_and_accelerations(models):
    p = sim.make_plant("reduced")
    p.reset(q=0.3 * FIG2, phase="DS")
    qdd, thdd = p.accelerations(np.ones(6))
    ref = models.model("DS").forward_dynamics(p.q_model, p.v_model, p.sensors()["theta"],
                                              p.sensors()["theta_dot"], np.ones(6))
    np.testing.assert_array_equal(qdd, ref[0])
    np.testing.assert_array_equal(thdd, ref[1])
    q_before = p.sensors()["q"]
    p.set_phase("RSS")
    assert p.phase == "RSS" and p.q_model.shape == (6,)
    np.testing.assert_array_equal(p.sensors()["q"], q_before)
    with pytest.raises(ValueError, match="RSS -> LSS directly is not supported"):
        p.set_phase("LSS")
    with pytest.raises(ValueError, match="fixed base"):
        p.perturb_velocity(np.zeros(6), [0.1, 0, 0])


def test_python_policy_and_cop_from_ft():
    p = sim.make_plant("contact")
    calls = []

    def policy(sensors, t):
        calls.append(t)
        return np.zeros(6) if t < 0.005 else np.full(6, 0.5)

    log = p.simulate(policy, 0.01)
    assert len(calls) == 10 and log["volts"][6, 0] == 0.5
    t = p.truth()
    s = p.sensors()
    ft_local = {c["name"]: c for c in p.contact_points()}
    assert ft_local["left_heel"]["loaded"]
    # CoP of each foot from its FT reading (sensor 3 mm below the sole point), combined
    cops = []
    for side, ft in (("left", s["ft_left"]), ("right", s["ft_right"])):
        f = t[side]
        sensor = f["sole"] + np.array([np.sin(f["pitch"]) * -0.003, np.cos(f["pitch"]) * -0.003])
        cops.append(sim.cop_from_ft(ft, sensor, f["pitch"]))
    x = sum(c[0] * c[1] for c in cops) / sum(c[1] for c in cops)
    assert x == pytest.approx(t["cop_x"], abs=1e-9)
