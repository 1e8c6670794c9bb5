"""Errors cross the binding as Python exceptions carrying the C++ message."""
import numpy as np
import pytest

import coman


def test_config_error_type_and_message(tmp_path, config_path):
    bad = tmp_path / "c.yaml"
    bad.write_text(config_path.read_text().replace("voltage_limit: 24.0", "voltage_limit: abc"))
    with pytest.raises(coman.ConfigError, match=r"c\.yaml: sea\.voltage_limit: expected a number"):
        coman.load_models(bad)
    assert issubclass(coman.ConfigError, ValueError)


def test_model_error_type_and_message(tmp_path, config_path, urdf_path):
    u = tmp_path / "r.urdf"
    u.write_text(urdf_path.read_text().replace('<axis xyz="0 1 0"/>', '<axis xyz="1 0 0"/>', 1))
    c = tmp_path / "c.yaml"
    c.write_text(config_path.read_text().replace("../models/coman_sagittal.urdf", str(u)))
    with pytest.raises(coman.ModelError, match=r"r\.urdf: joint 'l_hip_pitch': axis must be"):
        coman.load_models(c)


def test_wrong_length_vector_raises(models):
    m = models.model("LSS")
    with pytest.raises(ValueError, match="q: expected 6 values for model LSS, got 3"):
        m.mass_matrix(np.zeros(3))
    with pytest.raises(ValueError, match="theta: expected 6 values"):
        m.forward_dynamics(np.zeros(6), np.zeros(6), np.zeros(5), np.zeros(6), np.zeros(6))


def test_numpy_in_and_out(models):
    m = models.model("DS")
    M = m.mass_matrix(np.zeros(3))
    assert isinstance(M, np.ndarray) and M.shape == (3, 3)
    T = m.stiffness_matrix(33.0)
    assert T.shape == (9, 9)
    np.testing.assert_allclose(T, T.T)


def test_controllers_refuse_missing_gains_and_bad_voltage_limits():
    """A gain the controller needs must be given (a missing one would be a silent 0), and the
    voltage limit every command ends in must be finite and positive."""
    from coman import gains_io, sim
    models = coman.load_models()
    g = dict(gains_io.load()["DS"]["A"])
    del g["K_m2"]
    with pytest.raises(ValueError, match="gains: K_m2 must be > 0"):
        sim.controller_policy(models.model("DS"), "A", g, np.zeros((1, 6)))
    with pytest.raises(ValueError, match="gains: K_m2 must be > 0"):
        coman._core.Controller(models.model("DS"), "A", g, True, 24.0)
    full = gains_io.load()["DS"]["A"]
    for bad in (-1.0, 0.0, float("inf")):
        with pytest.raises(ValueError, match="voltage limit must be finite and > 0"):
            sim.controller_policy(models.model("DS"), "A", full, np.zeros((1, 6)), voltage_limit=bad)
