"""The reported killer messages against a running coman_daemon (robot HAL, a stand-in robot
streaming valid frames), inside a private network namespace like daemon_scenarios.py:
the 80-byte operator_command_t whose trajectory length field is 0 (and -1), and a
joint_state_t on the robot sensor channel whose first joint_name has length 0.  Prints
one JSON line: whether the daemon was alive after them, its exit, the status it published
and the per-reason reject counts it printed at exit.

    unshare -n python inbound_scenario.py
"""
import json
import re
import struct
import tempfile
import threading
import time
from pathlib import Path

import lcm

from coman import data_path
from coman.msgs import controller_status_t, force_torque_t, joint_state_t, operator_command_t, voltage_command_t
from daemon_scenarios import URL, Bus, netns_setup, stand_in_robot, start_daemon

NAMES = ["LA", "LK", "LH", "RH", "RK", "RA"]


def killer_operator(length):
    """The reported 80-byte killer on today's layout: operator_command_t with the trajectory
    length field (byte 84) = length and no string bytes, then the 32-byte mac."""
    b = operator_command_t().encode()          # 121 bytes: ..., int32 1, b"\0", mac[32]
    at = 8 + 8 + 8 + 8 + 4 + 48                 # fingerprint, utime, seq, run_id, codes, setpoint
    assert b[at:at + 5] == struct.pack(">i", 1) + b"\0"
    return b[:at] + struct.pack(">i", length) + b[at + 5:]   # 120 bytes


def killer_joint_state(seq):
    """A joint_state_t whose joint_name[0] has length field 0 (its bytes removed)."""
    js = joint_state_t()
    js.seq = seq
    js.num_joints = 6
    js.joint_name = NAMES
    js.q = js.qdot = js.theta = js.theta_dot = js.tau = [0.0] * 6
    b = js.encode()
    at = 8 + 8 + 8 + 1                          # fingerprint, utime, seq, num_joints
    assert b[at:at + 7] == struct.pack(">i", 3) + b"LA\0"
    return b[:at] + struct.pack(">i", 0) + b[at + 7:]


def main():
    netns_setup()
    state = {"publish": True, "seq": 0}
    statuses, commands = [], []
    with Bus() as bus:
        bus.lc.subscribe("COMAN_STATUS", lambda ch, d: statuses.append(controller_status_t.decode(d)))
        bus.lc.subscribe("COMAN_ROBOT_VOLTAGE", lambda ch, d: commands.append(voltage_command_t.decode(d).seq))

        robot_io = lambda: stand_in_robot(state)   # a still robot at the stance, 1 kHz

        t = threading.Thread(target=robot_io, daemon=True)
        t.start()
        # A Python stand-in on a loaded machine can pause for a good fraction of a second;
        # staleness is not what this scenario is about, so the sensor timeout is 0.5 s.
        cfgdir = Path(tempfile.mkdtemp())
        text = data_path("config", "daemon.yaml").read_text()
        assert "sensor_timeout: 0.005" in text
        text = text.replace("sensor_timeout: 0.005", "sensor_timeout: 0.5")
        text = text.replace("robot_config: coman.yaml", f"robot_config: {data_path('config', 'coman.yaml')}")
        text = text.replace("gains: gains.yaml", f"gains: {data_path('config', 'gains.yaml')}")
        (cfgdir / "daemon.yaml").write_text(text)
        d = start_daemon("--config", cfgdir / "daemon.yaml", "--hal", "robot", "--duration", "4", "--mode", "hold")
        time.sleep(1.5)
        sent = 0
        for length in (0, -1, 0):
            msg = killer_operator(length)
            assert len(msg) == 120
            bus.lc.publish("COMAN_COMMAND", msg)
            sent += 1
            time.sleep(0.01)
        for k in range(3):
            bus.lc.publish("COMAN_ROBOT_SENSORS", killer_joint_state(10 ** 6 + k))
            sent += 1
            time.sleep(0.01)
        commands_at_killers = len(commands)
        time.sleep(0.5)
        alive_after = d.poll() is None
        commands_after = len(commands) - commands_at_killers
        out, err = d.communicate(timeout=60)
        state["publish"] = False
        t.join(timeout=5)
        time.sleep(0.2)
    last = statuses[-1] if statuses else None
    m = re.search(r"rejected by reason:(.*)", err)
    by_reason = dict(kv.split("=") for kv in m.group(1).split()) if m else {}
    print(json.dumps({"rc": d.returncode, "alive_after": alive_after, "sent": sent,
                      "commands_after": commands_after,
                      "rejected": last.rejected_messages if last else -1,
                      "mode": last.mode if last else -1,
                      "faults": last.fault_flags if last else -1,
                      "by_reason": {k: int(v) for k, v in by_reason.items()}, "stderr": err[-800:]}))


if __name__ == "__main__":
    main()
