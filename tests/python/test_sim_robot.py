"""Lockstep over LCM (issue 12): an outside simulator process is the robot.  The daemon
(`--hal robot --lockstep`) walks the `short` and `paper` presets against `coman sim-robot
--engine contact` over real UDP multicast in a private network namespace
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

from coman import logs
from coman.daemon_proc import daemon_binary
from coman.msgs import controller_status_t, joint_state_t, voltage_command_t

HERE = Path(__file__).resolve().parent


def cli(*args):
    return subprocess.run([sys.executable, "-m", "coman.cli", *map(str, args)], check=True,
                          capture_output=True, text=True)


def channel_records(path, channel, msg_type):
    return [msg_type.decode(e.data) for e in lcm.EventLog(str(path), "r") if e.channel == channel]


def bits(values):
    return struct.pack(f">{len(values)}d", *values)


@pytest.mark.parametrize("preset", ["short", "paper"])
def test_lockstep_walk_against_sim_robot_is_the_in_process_walk_bit_for_bit(tmp_path, preset):
    traj = tmp_path / f"{preset}.csv"
    cli("trajectory", "--preset", preset, "--output", traj)
    ref_log, robot_log = tmp_path / "sim.lcmlog", tmp_path / "robot.lcmlog"
    ref = subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--hal", "sim", "--plant", "contact",
                          "--mode", "walk", "--trajectory", traj, "--log", ref_log],
                         capture_output=True, text=True, timeout=300)
    assert ref.returncode == 0, ref.stderr
    p = subprocess.run(["unshare", "-n", sys.executable, str(HERE / "sim_robot_scenario.py"), str(traj),
                        str(robot_log), "contact"], capture_output=True, text=True, timeout=900)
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
    print(f"{preset}: {len(want)} commands, all bit-identical to the in-process run")
    assert max(max(abs(v) for v in m.volts) for m in want) > 1.0   # it did walk: not all near 0 V
    # One tick per sensor frame: tick k answers frame k, none skipped, none twice.
    answered = [m.sensor_seq for m in got]
    assert answered == list(range(answered[0], answered[0] + len(answered)))
    assert answered == [m.sensor_seq for m in want]
    states_w = channel_records(ref_log, "COMAN_STATE", joint_state_t)
    states_g = channel_records(robot_log, "COMAN_STATE", joint_state_t)
    assert all(bits(a.q) == bits(b.q) and bits(a.theta) == bits(b.theta) for a, b in zip(states_w, states_g))
    # The walk went through to the end on both, no fault that stops the robot.
    last = channel_records(robot_log, "COMAN_STATUS", controller_status_t)[-1]
    assert last.fault_flags & ~controller_status_t.FAULT_SWITCH_CONDITION == 0, last.fault_flags
    assert last.driver_faults == 0 and last.hal_state == controller_status_t.HAL_ACTIVE
    assert logs.read(robot_log) is not None
