"""Lockstep over LCM (issue 12): an outside simulator process is the robot.  The daemon
(`--hal robot --lockstep`) walks the `short` and `paper` presets against `coman sim-robot
--engine contact` and `--engine mujoco` over real UDP multicast in a private network namespace
(sim_robot_scenario.py), and every command it sends is the one the in-process simulator
(`--hal sim --plant contact`) gives, bit for bit: the doubles cross LCM unchanged and each
frame is answered exactly once, so the two runs are the same computation."""
import json
import struct
import subprocess
import sys
from pathlib import Path

import lcm
import pytest

from coman import analyze, logs, trajectory
from coman.daemon_proc import daemon_binary
from coman.msgs import controller_status_t, joint_state_t, operator_command_t, voltage_command_t

HERE = Path(__file__).resolve().parent


def cli(*args):
    return subprocess.run([sys.executable, "-m", "coman.cli", *map(str, args)], check=True,
                          capture_output=True, text=True)


def channel_records(path, channel, msg_type):
    return [msg_type.decode(e.data) for e in lcm.EventLog(str(path), "r") if e.channel == channel]


def bits(values):
    return struct.pack(f">{len(values)}d", *values)


def lockstep_walk_is_the_in_process_walk(tmp_path, preset, engine):
    """Walks `preset` twice, in-process (--hal sim --plant ENGINE) and in lockstep against
    `coman sim-robot --engine ENGINE` over UDP multicast in a private network namespace, and
    checks that every command and state record is the same, bit for bit."""
    traj = tmp_path / f"{preset}.csv"
    cli("trajectory", "--preset", preset, "--output", traj)
    ref_log, robot_log = tmp_path / "sim.lcmlog", tmp_path / "robot.lcmlog"
    ref = subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--hal", "sim", "--plant", engine,
                          "--mode", "walk", "--trajectory", traj, "--log", ref_log],
                         capture_output=True, text=True, timeout=300)
    assert ref.returncode == 0, ref.stderr
    p = subprocess.run(["unshare", "-n", sys.executable, str(HERE / "sim_robot_scenario.py"), str(traj),
                        str(robot_log), engine], capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout.strip().splitlines()[-1])
    assert r["rc"] == 0, r["stderr"]
    assert r["robot_rc"] == 0, r["robot_stderr"]
    assert "robot HAL, unpaced" in r["stderr"]
    assert "the daemon went quiet" in r["robot_stderr"]

    want = channel_records(ref_log, "COMAN_VOLTAGE", voltage_command_t)
    got = channel_records(robot_log, "COMAN_VOLTAGE", voltage_command_t)
    assert len(want) > 1000 and [m.seq for m in got] == [m.seq for m in want]
    differing = [m.seq for m, n in zip(want, got) if bits(m.volts) != bits(n.volts)]
    assert not differing, f"{len(differing)} of {len(want)} commands differ, the first at tick {differing[0]}"
    print(f"{preset} on {engine}: {len(want)} commands, all bit-identical to the in-process run")
    assert max(max(abs(v) for v in m.volts) for m in want) > 1.0   # it did walk: not all near 0 V
    # One tick per sensor frame: tick k answers frame k, none skipped, none twice.
    answered = [m.sensor_seq for m in got]
    assert answered == list(range(answered[0], answered[0] + len(answered)))
    assert answered == [m.sensor_seq for m in want]
    states_w = channel_records(ref_log, "COMAN_STATE", joint_state_t)
    states_g = channel_records(robot_log, "COMAN_STATE", joint_state_t)
    assert len(states_w) == len(states_g)
    assert all(bits(a.q) == bits(b.q) and bits(a.theta) == bits(b.theta) for a, b in zip(states_w, states_g))
    # The walk went through to the end, no fault that stops the robot.
    last = channel_records(robot_log, "COMAN_STATUS", controller_status_t)[-1]
    assert last.fault_flags & ~controller_status_t.FAULT_SWITCH_CONDITION == 0, last.fault_flags
    assert last.driver_faults == 0 and last.hal_state == controller_status_t.HAL_ACTIVE
    # The log's analysis: no fall, every phase switch of the trajectory made, ended holding.
    lg = logs.read(robot_log)
    m = analyze.metrics(lg)
    phases = list(trajectory.read_csv(traj)[1])
    switches = sum(a != b for a, b in zip(phases, phases[1:]))
    assert not m["fell"], analyze.fall_line(m)
    assert m["switches"]["count"] == switches > 0, (m["switches"]["count"], switches)
    assert lg.mode[-1] == operator_command_t.MODE_HOLD   # the walk ended, holding
    print(f"{preset} on {engine}: {analyze.fall_line(m)}, {m['switches']['count']} of {switches} switches")


def mujoco_plant_built() -> str:
    """"" when coman.sim.make_plant("mujoco") builds a plant, else its error."""
    from coman import sim
    try:
        sim.make_plant("mujoco")
        return ""
    except (ValueError, RuntimeError, TypeError) as e:
        return str(e)


@pytest.mark.parametrize("preset", ["short", "paper"])
def test_the_mujoco_engine_walks_in_lockstep_where_the_mujoco_plant_is_built(tmp_path, preset):
    """--engine mujoco is a name lookup in coman.sim: with the MuJoCo plant built, the walk
    of the preset (short; paper: 12 steps, 10 s) in lockstep against it is the in-process
    --plant mujoco walk, bit for bit, and walks to the end without a fall; without it,
    sim-robot refuses with one line naming the engine (exit 2)."""
    why = mujoco_plant_built()
    if not why:
        lockstep_walk_is_the_in_process_walk(tmp_path, preset, "mujoco")
        return
    r = subprocess.run([sys.executable, "-m", "coman.cli", "sim-robot", "--engine", "mujoco",
                        "--lcm-url", "memq://"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1 and "--engine mujoco" in r.stderr and "'mujoco'" in r.stderr, r.stderr


def test_calibrate_recovers_the_offsets_of_an_uncalibrated_robot(repo):
    """`coman calibrate` over memq://: the daemon's published readings of a robot held in its
    home posture with encoder offsets and FT bias, the calibration now in use added back."""
    import numpy as np
    from coman import calibrate, lcm_io
    from coman.msgs import force_torque_t
    cfg = lcm_io.load_config(repo / "config" / "daemon.yaml")
    lc = lcm.LCM("memq://")
    rng = np.random.default_rng(3)
    home = np.array([0.0, 0.1, -0.1, -0.1, 0.1, 0.0])
    link, motor = np.array([0.02, -0.01, 0.03, 0.0, -0.04, 0.05]), np.array([0.1, -0.2, 0.0, 0.3, 0.0, -0.1])
    bias = np.array([1.5, 0.0, -3.0, 0.0, 0.2, 0.0])

    def the_daemon_publishes():
        for k in range(200):
            js = lcm_io.joint_state(home + link + rng.normal(0, 1e-4, 6), np.zeros(6),
                                    home + motor + rng.normal(0, 1e-4, 6), np.zeros(6))
            lc.publish(cfg.channel("state"), js.encode())
            ft = force_torque_t()
            ft.left = list(bias + rng.normal(0, 0.05, 6))
            ft.right = list(2 * bias)
            lc.publish(cfg.channel("ft"), ft.encode())
    s = calibrate.collect(lc, cfg, 0.3, subscribed=the_daemon_publishes)
    current = {k: np.full(6, 0.01) for k in ("link_offset", "motor_offset", "ft_bias_left", "ft_bias_right")}
    v = calibrate.values(s, current, home)
    assert len(s["q"]) == 200
    assert np.allclose(v["link_offset"], link + 0.01, atol=3e-5)
    assert np.allclose(v["motor_offset"], motor + 0.01, atol=3e-5)
    assert np.allclose(v["ft_bias_left"], bias + 0.01, atol=0.02)
    assert np.allclose(v["ft_bias_right"], 2 * bias + 0.01, atol=1e-12)
    assert "link_offset: [" in calibrate.yaml_block(v, s)
    with pytest.raises(ValueError, match="expected at least 10"):
        calibrate.collect(lcm.LCM("memq://"), cfg, 0.05)
