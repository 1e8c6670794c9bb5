"""The paper's experiments through coman_daemon on the simulated robot: pushes recovered and
a large push reported as a fall, a short walk completed with the FSM in order, and the
main job's report written."""
import json
import subprocess
import sys

import numpy as np
import pytest

from coman import analyze, logs
from coman.daemon_proc import daemon_binary


def cli(*args, timeout=600):
    r = subprocess.run([sys.executable, "-m", "coman.cli", *map(str, args)], capture_output=True,
                       text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    return r


def test_rear_pushes_5_to_25N_are_recovered_and_a_large_one_falls(tmp_path):
    cli("experiment", "push", "--out", tmp_path)
    runs = json.loads((tmp_path / "runs.json").read_text())
    assert [r["force_N"] for r in runs] == [5, 10, 15, 20, 25]
    for r in runs:
        lg = logs.read(r["log"])
        assert lg.status[-1].fault_flags & 2 == 0, f"{r['force_N']} N: fell"   # no stale sensors
        assert lg.mode[-1] == 2                                                # still balancing
        t = lg.t - lg.t[0]
        assert np.ptp(lg.cop_x[(t > 1.0) & lg.cop_valid]) > 0.002              # the push moved it
        assert np.abs(lg.volts).max() <= 24.0
    big = tmp_path / "big.lcmlog"
    subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", "contact", "--mode", "balance",
                    "--duration", "4", "--push", "150,1.0,0.3", "--log", big], check=True, capture_output=True)
    lg = logs.read(big)
    assert lg.status[-1].fault_flags & 2          # the plant stopped: stale sensors, fall reported
    assert lg.mode[-1] == 4                       # safe mode


@pytest.mark.parametrize("plant", ["reduced", "contact"])
def test_short_walk_on_both_plants(tmp_path, plant):
    traj = tmp_path / "short.csv"
    cli("trajectory", "--preset", "short", "--output", traj)
    for ctrl in "ABC":
        log = tmp_path / f"walk_{ctrl}.lcmlog"
        subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", plant, "--mode", "walk",
                        "--trajectory", traj, "--controller", ctrl, "--log", log], check=True, capture_output=True)
        m = analyze.metrics(logs.read(log))
        assert m["voltage"]["peak_V"] <= 24.0
        assert m["loop"]["fault_flags"] & (2 | 1) == 0               # no fall, no sensor fault
        assert m["switches"]["sequence"][:5] == [0, 1, 0, 2, 0]     # DS -> LSS -> DS -> RSS -> DS
        assert m["switches"]["count"] == 8
        assert m["switches"]["max_applied_jump_V"] <= 0.8           # bumpless at the motors
        assert max(m["joint_error_rad"].values()) < 0.1


def test_main_job_writes_logs_and_report(tmp_path):
    cli("experiment", "all", "--trials", "1", "--controllers", "A,B", "--out", tmp_path)
    assert (tmp_path / "report.md").stat().st_size > 2000
    assert (tmp_path / "report.html").read_text().startswith("<!doctype html>")
    text = (tmp_path / "report.md").read_text()
    for needle in ("Table 4", "Table 7", "Table 9", "Table 10", "Fig. 5"):
        assert needle in text
    assert len(list((tmp_path / "logs").glob("*.lcmlog"))) == 1 + 5 + 2 * 2   # 2 plants
    assert len(list((tmp_path / "figures").glob("*.png"))) >= 5


def test_force_driven_phase_switching_on_the_contact_plant(tmp_path):
    """walk.switch_on = forces: every switch happens inside [t_d - early, t_d + max delay],
    on the measured foot loads or, at the latest, forced at the bound (reported)."""
    traj = tmp_path / "short.csv"
    cli("trajectory", "--preset", "short", "--json", "--output", traj)
    t_d = [float(x.split("(")[0]) for x in
           next(l for l in traj.read_text().splitlines() if l.startswith("# switching times t_d:"))
           .split(":", 1)[1].split()]
    log = tmp_path / "walk.lcmlog"
    subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", "contact", "--mode", "walk",
                    "--trajectory", traj, "--controller", "B", "--switch-on", "forces", "--log", log],
                   check=True, capture_output=True)
    m = analyze.metrics(logs.read(log))
    assert m["switches"]["sequence"] == [0, 1, 0, 2, 0, 1, 0, 2, 0]
    for t_sw, td in zip(m["switches"]["times_s"], t_d):
        assert td - 0.05 - 1e-3 <= t_sw <= td + 0.05 + 2e-3
    assert m["loop"]["fault_flags"] & (1 | 2) == 0
