"""Our planar dynamics against Pinocchio built independently from the same URDF, base fixed
at the support foot: M, tau_g, C(q, qd) qd and d tau_g/dq at 1000+ random configurations
inside the joint limits, to 1e-9 relative; also the swing-sole and CoM positions."""
import numpy as np
import pinocchio as pin
import pytest

import pinocchio_reference as ref

N_CONFIGS = 1200
RTOL = 1e-9


@pytest.fixture(scope="module")
def pin_models(urdf_path):
    return ref.phase_models(str(urdf_path))


def rel_err(a, b):
    return np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12)


@pytest.mark.parametrize("phase", ["DS", "LSS", "RSS"])
def test_against_pinocchio(models, pin_models, phase):
    ours = models.model(phase)
    pm, placed = pin_models[phase]
    pd = pm.createData()
    assert pm.nq == ours.dof
    rng = np.random.default_rng(2018)
    worst = {"M": 0.0, "g": 0.0, "Cv": 0.0, "dg": 0.0}
    for _ in range(N_CONFIGS):
        q = ours.lower + rng.random(ours.dof) * (ours.upper - ours.lower)
        v = rng.uniform(-3.0, 3.0, ours.dof)
        M = pin.crba(pm, pd, q)
        M = np.triu(M) + np.triu(M, 1).T
        g = pin.computeGeneralizedGravity(pm, pd, q)
        cv = pin.rnea(pm, pd, q, v, np.zeros(ours.dof)) - g
        dg = pin.computeGeneralizedGravityDerivatives(pm, pd, q)
        worst["M"] = max(worst["M"], rel_err(ours.mass_matrix(q), M))
        worst["g"] = max(worst["g"], rel_err(ours.gravity(q), -g))        # tau_g = -g_pin
        worst["Cv"] = max(worst["Cv"], rel_err(ours.coriolis(q, v), cv))
        worst["Cv"] = max(worst["Cv"], rel_err(ours.coriolis_matrix(q, v) @ v, cv))
        worst["dg"] = max(worst["dg"], rel_err(ours.gravity_jacobian(q), -dg))
    print(phase, worst)
    for k, e in worst.items():
        assert e < RTOL, f"{phase} {k}: worst relative error {e:.2e}"


@pytest.mark.parametrize("phase", ["LSS", "RSS"])
def test_swing_foot_and_com_against_pinocchio(models, pin_models, phase):
    ours = models.model(phase)
    pm, placed = pin_models[phase]
    pd = pm.createData()
    swing = "r" if phase == "LSS" else "l"
    rng = np.random.default_rng(7)
    for _ in range(200):
        q = ours.lower + rng.random(6) * (ours.upper - ours.lower)
        pin.forwardKinematics(pm, pd, q)
        sole = ref.point_world(pm, pd, placed, f"{swing}_sole")
        ankle = ref.point_world(pm, pd, placed, f"{swing}_foot")
        np.testing.assert_allclose(ours.swing_sole(q), sole[[0, 2]], atol=1e-12)
        np.testing.assert_allclose(ours.swing_ankle(q), ankle[[0, 2]], atol=1e-12)
        # Pinocchio's CoM of the moving bodies plus the fixed support foot.
        com_moving = pin.centerOfMass(pm, pd, q)
        m_moving = sum(pm.inertias[i].mass for i in range(1, pm.njoints))
        base = pm.inertias[0]
        com = (m_moving * com_moving + base.mass * base.lever) / (m_moving + base.mass)
        np.testing.assert_allclose(ours.com(q), com[[0, 2]], atol=1e-12)


def test_reference_is_sensitive(models, pin_models, urdf_path, tmp_path):
    """The comparison can fail: a 1 % heavier thigh in the reference URDF is detected."""
    text = urdf_path.read_text().replace('<mass value="2.77"/>', '<mass value="2.7977"/>', 1)
    p = tmp_path / "heavier.urdf"
    p.write_text(text)
    pm, _ = ref.phase_models(str(p))["LSS"]
    pd = pm.createData()
    q = np.full(6, 0.2)
    assert rel_err(models.model("LSS").mass_matrix(q), pin.crba(pm, pd, q)) > 1e-4
