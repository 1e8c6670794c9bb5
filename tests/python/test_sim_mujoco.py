"""MuJoCo as an independent check of the contact plant (models/coman_sagittal_mujoco.xml,
generated from the URDF by coman.mujoco_model).

- The rigid-body dynamics: MuJoCo's M(q) and bias C(q, v) v + g(q) equal the contact
  plant's floating-base ones at random states (to rounding).
- A passive motion with contacts: both robots locked rigid (MuJoCo: the posture baked into
  the bodies; ours: lock_joints), tipped onto their toes with the CoM ahead of them, fall
  forwards pivoting on the toes for 1 s.  The contact models differ (MuJoCo's soft
  constraint vs our Hunt-Crossley spring with a stick spring; our toe sinks a fraction of a millimetre,
  and its stored elastic energy returns into the motion), so the trajectories agree to a
  stated tolerance, not to rounding: upper-body x, z within 10 mm and pitch within 0.03 rad
  over the 1 s (observed 5.0 mm, 4.8 mm and 0.014 rad while the pitch goes 0.30 -> 0.89 rad).
"""
from pathlib import Path

import mujoco   # in python/requirements.txt: a missing or broken install fails, not skips
import numpy as np
import pytest

from coman import mujoco_model, sim


@pytest.fixture(scope="module")
def mj_model(repo):
    return mujoco.MjModel.from_xml_path(str(repo / "models" / "coman_sagittal_mujoco.xml"))


def test_generated_model_is_up_to_date(repo, urdf_path):
    xml = mujoco_model.generate(urdf_path)
    assert (repo / "models" / "coman_sagittal_mujoco.xml").read_text() == xml, \
        "regenerate with: python -m coman.mujoco_model"


def test_mass_matrix_and_bias_equal_mujoco(mj_model):
    m = mj_model
    d = mujoco.MjData(m)
    idx = mujoco_model.joint_order_to_drive(m)
    perm = [0, 1, 2] + idx
    p = sim.make_plant("contact")
    rng = np.random.default_rng(0)
    worst_m = worst_b = 0.0
    for _ in range(200):
        q = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-1.2, 1.2, 6)])
        v = rng.uniform(-2, 2, 9)
        d.qpos[perm] = q
        d.qvel[perm] = v
        mujoco.mj_forward(m, d)
        M = np.zeros((9, 9))
        mujoco.mj_fullM(m, d, M)
        Mm = M[np.ix_(perm, perm)]
        bm = d.qfrc_bias[perm]
        worst_m = max(worst_m, np.abs(p.mass_matrix(q) - Mm).max() / np.abs(Mm).max())
        worst_b = max(worst_b, np.abs(p.bias(q, v) - bm).max() / np.abs(bm).max())
    print(f"contact plant vs MuJoCo {mujoco.__version__}: max rel |dM| = {worst_m:.2e}, |d bias| = {worst_b:.2e}")
    assert worst_m < 1e-12 and worst_b < 1e-12


def _rotate_about(q, point, beta):
    c, s = np.cos(beta), np.sin(beta)
    r = q[:2] - point
    out = q.copy()
    out[:2] = point + np.array([c * r[0] + s * r[1], -s * r[0] + c * r[1]])
    out[2] += beta
    return out


def test_locked_robot_tipping_over_matches_mujoco(urdf_path):
    q_lock = np.array([-0.2, 0.0, 0.0, 0.0, 0.0, -0.2])   # leaning forwards at the ankles
    beta = 0.1                                            # and tipped onto the toes
    p = sim.make_plant("contact", internal_step=1e-4, contact={"lock_joints": True},   # MuJoCo's step
                       fall={"pitch_min": -3.0, "pitch_max": 3.0, "height_min": -1.0, "height_max": 2.0})
    p.reset(q=q_lock)
    q = p.q
    q[1] -= p.contact_points()[1]["pos"][1]                # toes touching z = 0, not sunk
    toe = np.array([p.contact_points()[1]["pos"][0], 0.0])
    q = _rotate_about(q, toe, beta)
    s = p.sensors()
    p.set_state(q, np.zeros(9), s["theta"], s["theta_dot"])
    assert p.contact_points()[0]["pos"][1] > 0.01          # heels 14 mm up
    assert p.truth()["com"][0] > toe[0]                    # CoM (5 mm) ahead of the toes
    ours = p.simulate_open_loop(np.zeros(6), 1.0)["upper_body"]

    m = mujoco.MjModel.from_xml_string(
        mujoco_model.generate(urdf_path, locked=dict(zip(mujoco_model.DRIVES, q_lock))))
    assert m.nq == 3 and m.opt.timestep == p.internal_step
    d = mujoco.MjData(m)
    d.qpos[:] = q[:3]
    mj = [d.qpos.copy()]
    for _ in range(1000):
        mujoco.mj_step(m, d, nstep=10)
        mj.append(d.qpos.copy())
    mj = np.array(mj)
    err = np.abs(ours - mj).max(axis=0)
    print(f"locked tipping over 1 s: pitch {ours[0, 2]:.3f} -> {ours[-1, 2]:.3f} rad (MuJoCo {mj[-1, 2]:.3f}); "
          f"max |dx| = {1e3 * err[0]:.1f} mm, |dz| = {1e3 * err[1]:.1f} mm, |dpitch| = {err[2]:.4f} rad")
    assert ours[-1, 2] - ours[0, 2] > 0.4                  # it really fell
    assert err[0] < 0.01 and err[1] < 0.01 and err[2] < 0.03


def test_contact_pairs_give_the_dynamic_collisions_run_to_the_bit(tmp_path, urdf_path):
    """The generated model's four floor-sphere <pair>s and no link geoms (docs/sim.md "Step")
    against the model before (contacts from MuJoCo's dynamic collision through contype /
    conaffinity, a capsule per link; bench/run_plant's reference): the same MuJoCo-plant run
    to the bit, through a push that lifts the heels (the contact set changes) into a fall."""
    dyn = tmp_path / "dynamic_collision.xml"
    dyn.write_text(mujoco_model.generate(urdf_path, contact_pairs=False, link_capsules=True))
    assert "<pair" not in dyn.read_text() and 'conaffinity="1"' in dyn.read_text() and "capsule" in dyn.read_text()
    logs_ = []
    for o in ({"model": str(dyn)}, {}):
        p = sim.make_plant("mujoco", mujoco=o)
        pd = sim.BaselineMotorPd(p)
        pd.add_setpoint([-0.3, 0.3, 0.3, 0.3, 0.3, -0.3], t=0.1)
        p.add_push(100.0, [1.0, 0.0], 0.3, 0.15)
        logs_.append(p.simulate(pd, 0.8))
    cop = np.asarray(logs_[1]["cop_x"])
    assert np.nanmin(cop) < 0.0 < 0.08 < np.nanmax(cop)   # from the heels' side onto the toes
    for k in ("q", "qdot", "theta", "ft_left", "ft_right", "upper_body", "com", "com_vel", "cop_x"):
        assert np.array_equal(logs_[0][k], logs_[1][k], equal_nan=True), k


def test_truth_com_velocity_is_mujocos_subtree_velocity():
    """The MuJoCo plant's true CoM velocity (its own sum over the bodies' cvel) against
    MuJoCo's mj_subtreeVel of the same state, along a pushed Fig. 2 step."""
    p = sim.make_plant("mujoco")
    m = mujoco.MjModel.from_xml_path(p.model_path)
    d = mujoco.MjData(m)
    perm = [0, 1, 2] + mujoco_model.joint_order_to_drive(m)
    ub = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "upper_body")
    pd = sim.BaselineMotorPd(p)
    pd.add_setpoint([-0.3, 0.3, 0.3, 0.3, 0.3, -0.3], t=0.05)
    p.add_push(40.0, [1.0, 0.0], 0.1, 0.1)
    worst = fastest = 0.0
    for _ in range(6):
        p.simulate(pd, 0.05)
        d.qpos[perm], d.qvel[perm] = p.q, p.v
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        ref = d.subtree_linvel[ub][[0, 2]]
        fastest = max(fastest, np.linalg.norm(ref))
        worst = max(worst, np.abs(p.truth()["com_vel"] - ref).max())
    print(f"MuJoCo plant CoM velocity vs mj_subtreeVel: max |d| {worst:.1e} m/s (up to {fastest:.3f} m/s)")
    assert fastest > 0.02                                    # it moves
    assert worst < 1e-12
