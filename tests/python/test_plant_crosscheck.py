"""The plant registry from Python and the command line, and the three plants side by side
through coman_daemon (docs/sim.md, "The plants against each other"): the Fig. 2 set-point
step in the variant all three survive (ankle -0.3, knee +0.3, hip +0.3 rad per leg, balance
mode, controller A) and the `short` walk preset (controller A).  The table of docs/sim.md is
printed by

    .venv/bin/python -m pytest -q -s tests/python/test_plant_crosscheck.py

The contact and MuJoCo plants (the same drives, two independent rigid-body and contact
models) must agree to 5 mrad RMS over the run on every joint together: on the step, and on
the walk both with the CoP feedback layer on (the default with free feet: the layer feeds
each plant's measured CoP back into the references, so the two contact models' CoPs must
agree too; they do with MuJoCo's contacts as soft as the contact plant's soles, solref
10 ms, docs/sim.md) and with the paper's pure joint tracking (--no-cop-feedback).
"""
import subprocess
import sys

import numpy as np
import pytest

from coman import analyze, logs, sim
from coman.daemon_proc import daemon_binary

PLANTS = ("reduced", "contact", "mujoco")
STEP = "-0.3,0.3,0.3,0.3,0.3,-0.3"
SAFE = 4


def test_the_registry_names_the_plants_everywhere(tmp_path):
    assert sim.plant_names() == list(PLANTS)
    assert [p["free_feet"] for p in sim.plants()] == [False, True, True]
    with pytest.raises(sim.OptionsError, match="plant 'mujoko' is unknown; expected one of: reduced, contact, mujoco"):
        sim.make_plant("mujoko")
    r = subprocess.run([str(daemon_binary()), "--plant", "mujoko"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "expected one of reduced, contact, mujoco, got 'mujoko'" in r.stderr, r.stderr
    r = subprocess.run([sys.executable, "-m", "coman.cli", "experiment", "walk", "--plants", "contact,mujoko",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "reduced, contact, mujoco" in r.stderr, r.stderr
    r = subprocess.run([str(daemon_binary()), "--help"], capture_output=True, text=True, timeout=30)
    assert all(f"  {p} " in r.stdout for p in PLANTS), r.stdout


def test_the_daemons_auto_choices_treat_mujoco_like_the_contact_plant():
    r = subprocess.run([str(daemon_binary()), "--print-config", "--plant", "mujoco"], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    line = lambda key: next(l for l in r.stdout.splitlines() if l.strip().startswith(key))
    assert line("switch_on:").split("#")[1].strip() == "forces"
    assert line("enabled:").split("#")[1].strip() == "on"


def test_mujoco_plant_from_python_and_its_errors():
    p = sim.make_plant("mujoco")
    assert isinstance(p, sim.MujocoPlant) and p.kind == "mujoco" and p.internal_step == 1e-3
    assert p.model_path.endswith("models/coman_sagittal_mujoco.xml")
    assert sim.mujoco_version() == __import__("mujoco").__version__   # the wheel's library
    pd = sim.BaselineMotorPd(p)
    log = p.simulate(pd, 0.3)
    assert not log["fallen"][-1] and log["contact_left"][-1] and log["contact_right"][-1]
    with pytest.raises(sim.OptionsError, match="PlantOptions.mujoco.model = '/nope.xml': cannot read the file"):
        sim.make_plant("mujoco", mujoco={"model": "/nope.xml"})
    with pytest.raises(sim.OptionsError, match="no hinge joint 'knee' for drive l_knee_pitch"):
        sim.make_plant("mujoco", mujoco={"joint_map": "l_knee_pitch=knee"})
    with pytest.raises(sim.OptionsError, match="unknown; expected one of: model joint_map"):
        sim.make_plant("mujoco", mujoco={"file": "x.xml"})


def _run(tmp_path, plant, *args):
    log = tmp_path / f"{plant}.lcmlog"
    r = subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", plant, "--controller", "A",
                        "--log", str(log), *args], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"{plant}: {r.stderr}"
    lg = logs.read(log)
    safe = np.nonzero(lg.mode == SAFE)[0]
    return lg, (float(lg.t[safe[0]] - lg.t[0]) if len(safe) else None)


def _side_by_side(runs, what):
    """Prints the table rows of one experiment; returns the contact-vs-MuJoCo joint RMS, rad."""
    n = min(len(lg.t) for lg, _ in runs.values())
    q = {p: lg.q[:n] for p, (lg, _) in runs.items()}
    rms = lambda a, b: float(np.sqrt(np.mean((q[a] - q[b]) ** 2)))
    print(f"\n{what}: {n} ticks")
    print(f"  {'plant':<8} {'fell':>8} {'tracking RMS':>13} {'max |q - q_d|':>14} {'switches':>9}")
    for p, (lg, fell) in runs.items():
        e = lg.q[:n] - lg.q_d[:n]
        sw = analyze.metrics(lg)["switches"]["count"]
        print(f"  {p:<8} {('%.3f s' % fell) if fell is not None else 'no':>8} {1e3 * np.sqrt(np.mean(e ** 2)):>10.2f} mrad "
              f"{1e3 * np.abs(e).max():>9.2f} mrad {sw:>9}")
    pairs = [(a, b) for a, b in (("contact", "mujoco"), ("reduced", "contact"), ("reduced", "mujoco"))
             if a in runs and b in runs]
    print("  joint RMS difference: " + ", ".join(f"{a} vs {b} {1e3 * rms(a, b):.2f} mrad" for a, b in pairs))
    c, m = runs["contact"][0], runs["mujoco"][0]
    qd = float(np.sqrt(np.mean((c.q_d[:n] - m.q_d[:n]) ** 2)))
    cop = float(np.sqrt(np.nanmean((c.cop_x[:n] - m.cop_x[:n]) ** 2)))
    print(f"  contact vs mujoco: reference q_d RMS difference {1e3 * qd:.2f} mrad, measured CoP RMS difference "
          f"{1e3 * cop:.2f} mm")
    return rms("contact", "mujoco")


def test_fig2_step_side_by_side_through_the_daemon(tmp_path):
    runs = {p: _run(tmp_path, p, "--mode", "balance", "--setpoint", STEP, "--duration", "3") for p in PLANTS}
    d = _side_by_side(runs, f"Fig. 2 set-point step {STEP} rad, balance, controller A, 3 s")
    assert all(fell is None for _, fell in runs.values())
    assert d <= 5e-3


def test_short_walk_side_by_side_through_the_daemon(tmp_path):
    traj = tmp_path / "short.csv"
    r = subprocess.run([sys.executable, "-m", "coman.cli", "trajectory", "--preset", "short", "--output", str(traj)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    walk = ("--mode", "walk", "--trajectory", str(traj))
    runs = {p: _run(tmp_path, p, *walk) for p in PLANTS}
    d_layer = _side_by_side(runs, "short walk preset, controller A (defaults: CoP feedback on, FT switching on the "
                                  "free feet)")
    (tmp_path / "pure").mkdir()
    pure = {p: _run(tmp_path / "pure", p, *walk, "--no-cop-feedback") for p in ("contact", "mujoco")}
    d = _side_by_side(pure, "short walk preset, controller A, --no-cop-feedback (pure joint tracking)")
    for p, (lg, fell) in [*runs.items(), *pure.items()]:
        assert fell is None, f"{p} fell at {fell:.3f} s"
        assert lg.mode[-1] == 1, p   # the walk ended, holding
    assert d <= 5e-3
    assert d_layer <= 5e-3


def test_a_users_mjcf_with_a_joint_map_is_the_same_robot(tmp_path, repo):
    """The generated model with two joints renamed, loaded through mujoco.joint_map: the
    same physics, so the same run to the bit; without the map the renamed joint is refused."""
    xml = (repo / "models" / "coman_sagittal_mujoco.xml").read_text()
    xml = xml.replace('name="l_knee_pitch"', 'name="LKnee"').replace('name="r_hip_pitch"', 'name="RHip"')
    path = tmp_path / "my_robot.xml"
    path.write_text(xml)
    with pytest.raises(sim.OptionsError, match="no hinge joint 'l_knee_pitch' for drive l_knee_pitch"):
        sim.make_plant("mujoco", mujoco={"model": str(path)})
    mine = sim.make_plant("mujoco", mujoco={"model": str(path), "joint_map": "l_knee_pitch=LKnee,r_hip_pitch=RHip"})
    stock = sim.make_plant("mujoco")
    logs_ = []
    for p in (mine, stock):
        pd = sim.BaselineMotorPd(p)
        pd.add_setpoint([-0.3, 0.3, 0.3, 0.3, 0.3, -0.3], t=0.1)
        p.add_push(20.0, [1.0, 0.0], 0.3, 0.1)
        logs_.append(p.simulate(pd, 0.6))
    for k in ("q", "theta", "ft_left", "ft_right", "upper_body"):
        assert np.array_equal(logs_[0][k], logs_[1][k]), k
