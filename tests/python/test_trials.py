"""Issue 13: walk trials that vary what varied on the robot (initial posture, start against the
gait phase, noise), and phase switches as the paper did them (bumpless transfer optional, every
switch's raw jump, applied step and eq. (27) verdict in the log)."""
import re
import subprocess
import sys

import numpy as np
import pytest

from coman import analyze, experiment, logs, trajectory
from coman.daemon_proc import daemon_binary


def cli(*args):
    r = subprocess.run([sys.executable, "-m", "coman.cli", *map(str, args)], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    path = tmp_path_factory.mktemp("traj") / "short.csv"
    cli("trajectory", "--preset", "short", "--output", path)
    return path


def test_trials_differ_in_posture_start_and_noise():
    v = [experiment.trial_variation(k) for k in range(10)]
    assert len({x["noise_seed"] for x in v}) == 10
    offs = np.array([x["initial_offset_rad"] for x in v])
    starts = np.array([x["walk_start_s"] for x in v])
    assert np.all(np.abs(offs) <= experiment.TRIAL_POSTURE_RAD) and offs.std() > 0.5e-3
    assert np.all((starts >= 0) & (starts <= experiment.TRIAL_START_S)) and starts.std() > 5e-3
    assert experiment.trial_variation(3) == experiment.trial_variation(3)     # seeded


def test_daemon_starts_the_walk_in_the_trials_posture_and_phase(tmp_path, short):
    """The plant starts at the trajectory's posture S s in, plus the offset; the log's walk
    reference starts S s into the trajectory."""
    off = [0.003, -0.002, 0.001, -0.003, 0.002, -0.001]
    log = tmp_path / "w.lcmlog"
    subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", "reduced", "--mode", "walk",
                    "--trajectory", short, "--walk-start", "0.04", "--initial-offset", ",".join(map(str, off)),
                    "--duration", "0.05", "--log", log], check=True, capture_output=True, timeout=120)
    lg = logs.read(log)
    cols, _, num = trajectory.read_csv(str(short))
    t = num[:, cols.index("t")] if "t" in cols else num[:, 0]
    from coman import DRIVES
    num_cols = [c for c in cols if c != "phase"]
    q_traj = np.array([np.interp(0.04, t, num[:, num_cols.index(f"q_{d}")]) for d in DRIVES])
    np.testing.assert_allclose(lg.q_d[0], q_traj, atol=2e-4)          # the reference at t = 0.04 s
    # the reduced plant's DS lumps the legs: per joint, the mean of the two legs' offsets
    lumped = np.array(off)
    lumped = 0.5 * (lumped + lumped[::-1])
    np.testing.assert_allclose(lg.q[0], q_traj + lumped, atol=1e-3)
    bad = subprocess.run([str(daemon_binary()), "--initial-offset", "0.1,0,0,0,0,0", "--print-config"],
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and "--initial-offset: each angle must be within" in bad.stderr


def test_switches_raw_jump_applied_step_and_violations_from_the_log(tmp_path, short):
    """With the bumpless offset off the raw controller jump reaches the motors (slew-limited);
    on, the applied step is a fraction of it.  The log's switch ticks carry eq. (27)'s margin
    with the actual t_s: the violations found there are the daemon's own count."""
    out = {}
    for mode in ("on", "off"):
        log = tmp_path / f"walk_{mode}.lcmlog"
        r = subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", "contact", "--mode", "walk",
                            "--trajectory", short, "--controller", "A", "--bumpless", mode, "--log", log],
                           check=True, capture_output=True, text=True, timeout=300)
        n = int(re.search(r"(\d+) switching-condition violations", r.stderr).group(1))
        m = analyze.metrics(logs.read(log))
        sw = m["switches"]
        assert len(sw["violations"]) == n
        assert len(sw["margins"]) == sw["count"] and all(v["margin"] < 0 for v in sw["violations"])
        out[mode] = sw
        print(mode, f"raw {max(sw['jumps_V']):.2f} V, applied {sw['max_applied_jump_V']:.2f} V, {n} violations")
    assert max(out["off"]["jumps_V"]) > 1.5
    assert out["off"]["max_applied_jump_V"] > 2 * out["on"]["max_applied_jump_V"]
