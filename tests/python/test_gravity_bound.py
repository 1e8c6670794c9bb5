"""alpha of eq. (6) from our global search against an independent optimiser: scipy's
differential evolution (with L-BFGS-B polish) maximising ||d g/dq||_2 computed by Pinocchio's
computeGeneralizedGravityDerivatives on the independently built reference model."""
import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import differential_evolution

import pinocchio_reference as ref


@pytest.mark.parametrize("phase", ["DS", "LSS"])
def test_alpha_matches_independent_global_optimiser(models, urdf_path, phase):
    ours = models.model(phase)
    pm, _ = ref.phase_models(str(urdf_path))[phase]
    pd = pm.createData()

    def neg_norm(q):
        return -np.linalg.norm(pin.computeGeneralizedGravityDerivatives(pm, pd, q), 2)

    de = differential_evolution(neg_norm, list(zip(ours.lower, ours.upper)), seed=3,
                                tol=1e-12, maxiter=400, polish=True)
    alpha_ref = -de.fun
    b = ours.gravity_bound()
    # Our value is attained at a point inside the box ...
    assert np.all(b["q"] >= ours.lower - 1e-12) and np.all(b["q"] <= ours.upper + 1e-12)
    assert b["alpha"] == pytest.approx(-neg_norm(b["q"]), rel=1e-12)
    # ... and it is the supremum the independent search finds (to its tolerance).
    assert b["alpha"] >= alpha_ref * (1 - 1e-6)
    assert b["alpha"] == pytest.approx(alpha_ref, rel=1e-4)


def test_alpha_bounds_every_sample(models):
    """No random configuration inside the box exceeds alpha."""
    rng = np.random.default_rng(0)
    for phase in ("DS", "LSS"):
        m = models.model(phase)
        a = m.gravity_bound()["alpha"]
        for _ in range(2000):
            q = m.lower + rng.random(m.dof) * (m.upper - m.lower)
            assert np.linalg.norm(m.gravity_jacobian(q), 2) <= a * (1 + 1e-12)
