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


def test_alpha_ds_grows_with_upper_body_com_height(tmp_path, urdf_path, config_path):
    """docs/model.md: alpha_DS against the unpublished upper-body CoM height (URDF upper_body
    inertial origin), over the estimate range 0.12-0.14 m, and the height the paper's 68.036
    would need (bisection; `pytest -s` prints them)."""
    import coman
    urdf = urdf_path.read_text()
    cfg = config_path.read_text()
    origin = '<origin xyz="0 0 0.140" rpy="0 0 0"/>'
    assert urdf.count(origin) == 1

    def alpha_ds(h):
        u = tmp_path / "coman_sagittal.urdf"
        u.write_text(urdf.replace(origin, f'<origin xyz="0 0 {h!r}" rpy="0 0 0"/>'))
        c = tmp_path / "coman.yaml"
        c.write_text(cfg.replace("urdf: ../models/coman_sagittal.urdf", f"urdf: {u}", 1))
        return coman.load_models(c).model("DS").gravity_bound()["alpha"]

    sweep = {h: alpha_ds(h) for h in (0.120, 0.130, 0.140)}
    lo, hi = 0.12, 0.20
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if alpha_ds(mid) < 68.0360 else (lo, mid)
    print("alpha_DS vs upper-body CoM height: " +
          ", ".join(f"{h:.3f} m -> {a:.2f}" for h, a in sweep.items()) +
          f"; the paper's 68.0360 needs {0.5 * (lo + hi):.4f} m")
    assert sweep[0.120] < sweep[0.130] < sweep[0.140] < 68.0360
    assert 0.5 * (lo + hi) > 0.140
