"""Closed loop in C++ from Python: the paper's controllers driving the simulated plants
through coman.sim.controller_policy and Plant.simulate (no Python call per tick)."""
import numpy as np
import pytest

import coman
from coman import gains_io
from coman import sim


@pytest.mark.parametrize("ctrl", ["A", "B", "C"])
def test_paper_controllers_hold_and_step_the_reduced_plant(ctrl):
    models = coman.load_models()
    g = gains_io.load()["DS"][ctrl]
    step = np.array([[-0.1, 0.2, -0.1, -0.1, 0.2, -0.1]])
    plant = sim.make_plant("reduced")
    pol = sim.controller_policy(models.model("DS"), ctrl, g, step)
    log = plant.simulate(pol, 4.0)
    q = np.asarray(log["q"])
    assert q.shape[1] == 6 and len(q) >= 3999
    np.testing.assert_allclose(q[-1], step[0], atol=2e-3)     # converged to the set-point
    v = np.asarray(log["volts"])
    v = v[np.isfinite(v).all(axis=1)]        # the last sample has no command after it
    assert len(v) >= 3999 and np.abs(v).max() <= 24.0


def test_tracking_reference_table_is_followed():
    models = coman.load_models()
    g = gains_io.load()["DS"]["B"]
    t = np.arange(0, 3.0, 1e-3)
    w, A = 2 * np.pi * 0.5, 0.05
    s, c = np.sin(w * t)[:, None], np.cos(w * t)[:, None]
    shape = np.array([[-1.0, 2.0, -1.0, -1.0, 2.0, -1.0]])
    q, qd, qdd = A * s * shape, A * w * c * shape, -A * w * w * s * shape
    q3, q4 = -A * w ** 3 * c * shape, A * w ** 4 * s * shape
    pol = sim.controller_policy(models.model("DS"), "B", g, q, qd, qdd, q3, q4, tracking=True)
    plant = sim.make_plant("reduced")
    log = plant.simulate(pol, 3.0)
    err = np.abs(np.asarray(log["q"])[1000:2999] - q[1001:3000]).max()
    assert err < 5e-3


def test_bad_arguments_are_clear_errors():
    models = coman.load_models()
    g = gains_io.load()["DS"]["A"]
    with pytest.raises(ValueError, match="type must be 'A', 'B' or 'C'"):
        sim.controller_policy(models.model("DS"), "D", g, np.zeros((1, 6)))
    with pytest.raises(ValueError, match=r"reference q must be \(n, 6\)"):
        sim.controller_policy(models.model("DS"), "A", g, np.zeros((1, 5)))


def test_a_sustained_push_only_leans_the_robot():
    """Under controller A a rear push held for 1.5 s leans the bolted reduced plant to a
    static deflection: the CoM speed peaks early and stays below the paper's 0.2-0.6 m/s
    for its 5-25 N (docs/experiments.md, "Pushes")."""
    models = coman.load_models()
    g = gains_io.load()["DS"]["A"]
    peaks = {}
    for F in (5.0, 25.0):
        plant = sim.make_plant("reduced")
        plant.reset(q=[0.0] * 6)
        plant.add_push(F, [1.0, 0.0], 0.5, 1.5)
        log = plant.simulate(sim.controller_policy(models.model("DS"), "A", g, np.zeros((1, 6))), 2.0)
        t, com = np.asarray(log["t"]), np.asarray(log["com"])
        v = np.abs(np.asarray(log["com_vel"])[:, 0])
        lean = com[-1, 0] - com[0, 0]
        print(f"{F:g} N held 1.5 s: peak CoM speed {v.max():.3f} m/s, lean {1e3 * lean:.1f} mm")
        assert abs(v[-1]) < 0.01                   # at rest again while still pushed
        assert 0.0 < lean < 0.05                   # a lean of centimetres
        peaks[F] = v.max()
    assert peaks[5.0] < 0.05 and peaks[25.0] < 0.2     # below the paper's range (observed 0.158)
    assert peaks[25.0] > 3 * peaks[5.0]
