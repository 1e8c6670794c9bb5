"""Multi-process daemon scenarios, run by test_daemon.py inside a private network namespace
(`unshare -n`): loopback up and a multicast route on it, so LCM's UDP multicast never
leaves the namespace.  Each scenario prints one JSON line with what it measured.

    unshare -n python daemon_scenarios.py rate|fuzz|robot|gains
"""
import json
import os
import random
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import lcm

from coman.daemon_proc import daemon_binary
from coman.msgs import (controller_status_t, force_torque_t, gains_ack_t, gains_update_t,
                        joint_reference_t, joint_state_t, operator_command_t, voltage_command_t)

URL = "udpm://239.255.76.67:7667?ttl=0"
RUN_ID = 4242          # the run id the scenarios give their daemon (--run-id)


def netns_setup():
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    subprocess.run(["ip", "route", "add", "224.0.0.0/4", "dev", "lo"], check=True)
    # Let LCM's requested socket buffers take effect (this namespace only).
    for k in ("rmem_max", "rmem_default"):
        try:
            with open(f"/proc/sys/net/core/{k}", "w") as f:
                f.write("4194304")
        except OSError:
            pass


def start_daemon(*args):
    return subprocess.Popen([str(daemon_binary()), "--lcm-url", URL + "&recv_buf_size=4194304", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


class Bus:
    """An LCM handle serviced on a background thread (a large socket buffer, so a busy
    Python process does not lose datagrams)."""

    def __init__(self):
        self.lc = lcm.LCM(URL + "&recv_buf_size=4194304")
        self.stop = False
        self.t = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self.stop:
            self.lc.handle_timeout(20)

    def __enter__(self):
        self.t.start()
        return self

    def __exit__(self, *a):
        self.stop = True
        self.t.join()


def stand_in_robot(state):
    """The stand-in robot: a still robot at the stance publishing joint state and foot FT at
    1 kHz on the robot channels while state["publish"]; state["seq"] counts the frames."""
    pub = lcm.LCM(URL)
    js = joint_state_t()
    js.num_joints = 6
    js.joint_name = ["LA", "LK", "LH", "RH", "RK", "RA"]
    js.q = js.qdot = js.theta = js.theta_dot = js.tau = [0.0] * 6
    ft = force_torque_t()
    ft.left = [0.0, 0.0, 84.8, 0.0, 0.0, 0.0]
    ft.right = [0.0, 0.0, 84.8, 0.0, 0.0, 0.0]
    t_next = time.monotonic()
    while state["publish"]:
        state["seq"] += 1
        js.seq = ft.seq = state["seq"]
        js.utime = ft.utime = int(time.monotonic() * 1e6)
        pub.publish("COMAN_ROBOT_SENSORS", js.encode())
        pub.publish("COMAN_ROBOT_FT", ft.encode())
        t_next += 0.001
        time.sleep(max(0.0, t_next - time.monotonic()))


def udp_rcvbuf_errors():
    """Datagrams this network namespace's kernel dropped because a receiving socket's buffer
    was full (/proc/net/snmp, Udp RcvbufErrors): every LCM socket here, the daemon's included."""
    rows = [line.split() for line in Path("/proc/net/snmp").read_text().splitlines() if line.startswith("Udp:")]
    return int(rows[1][rows[0].index("RcvbufErrors")])


def rate():
    raw, raw_status = [], []
    with Bus() as bus:
        bus.lc.subscribe("COMAN_STATE", lambda ch, data: raw.append(data))   # decode later
        bus.lc.subscribe("COMAN_STATUS", lambda ch, data: raw_status.append(data))
        time.sleep(0.3)
        d = start_daemon("--realtime", "on", "--duration", "10", "--mode", "hold")
        out, err = d.communicate(timeout=60)
        time.sleep(0.3)
    msgs = [joint_state_t.decode(b) for b in raw]
    seqs, utimes = [m.seq for m in msgs], [m.utime for m in msgs]
    gaps = sum(1 for a, b in zip(seqs, seqs[1:]) if b != a + 1)
    lost = sum(b - a - 1 for a, b in zip(seqs, seqs[1:]) if b > a + 1)
    span = (utimes[-1] - utimes[0]) * 1e-6 if len(utimes) > 1 else 0
    intervals = sorted(b - a for a, b in zip(utimes, utimes[1:]))
    # The loop skips (and counts) the deadlines a stall made it miss rather than bursting to
    # catch up, so ticks + counted misses, not ticks alone, fill the span on a stalling VM.
    m = re.search(r"(\d+) deadline misses", err)
    refused = re.search(r"\((\d+) refused by the transport\)", err)
    # Where the time went: the slots the long intervals (over 1.5 periods) cover, the longest one.
    long_slots = sum(round(i / 1000.0) - 1 for i in intervals if i > 1500)
    status = [controller_status_t.decode(b) for b in raw_status]
    compute_p50 = sorted(st.compute_p50_us for st in status)
    return {"rc": d.returncode, "n": len(seqs), "gaps": gaps, "first_seq": seqs[0] if seqs else None,
            "last_seq": seqs[-1] if seqs else None, "lost": lost,
            "publish_refused": int(refused.group(1)) if refused else None,
            "udp_rcvbuf_errors": udp_rcvbuf_errors(),
            "status_misses_last": status[-1].deadline_misses if status else None,
            "compute_p50_us_median": compute_p50[len(compute_p50) // 2] if status else None,
            "span_s": span, "rate_hz": (len(seqs) - 1) / span if span else 0,
            "median_interval_us": intervals[len(intervals) // 2] if intervals else 0,
            "long_interval_slots": long_slots, "longest_interval_us": intervals[-1] if intervals else 0,
            "deadline_misses": int(m.group(1)) if m else None, "stderr": err[-500:]}


def fuzz():
    volts_max, statuses, acks = [0.0], [], []
    with Bus() as bus:
        bus.lc.subscribe("COMAN_VOLTAGE", lambda ch, d: volts_max.append(
            max(abs(v) for v in voltage_command_t.decode(d).volts)))
        bus.lc.subscribe("COMAN_STATUS", lambda ch, d: statuses.append(controller_status_t.decode(d)))
        bus.lc.subscribe("COMAN_GAINS_ACK", lambda ch, d: acks.append(gains_ack_t.decode(d)))
        d = start_daemon("--realtime", "on", "--duration", "6", "--mode", "hold", "--run-id", str(RUN_ID))
        time.sleep(1.0)
        rng = random.Random(7)
        sent = 0
        for ch in ("COMAN_COMMAND", "COMAN_REFERENCE", "COMAN_GAINS"):
            for _ in range(100):                       # random bytes (paced: UDP must not drop them)
                bus.lc.publish(ch, bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300))))
                sent += 1
                time.sleep(0.002)
        good = operator_command_t()
        good.run_id = RUN_ID
        good.command = operator_command_t.CMD_SET_SETPOINT
        good.setpoint = [float("nan")] * 6             # non-finite field
        bus.lc.publish("COMAN_COMMAND", good.encode()); sent += 1
        good.setpoint = [0.0, 0.0, 0.0, 0.0, 0.0, 9.0]   # outside the joint limits
        bus.lc.publish("COMAN_COMMAND", good.encode()); sent += 1
        bad_mode = operator_command_t()
        bad_mode.run_id = RUN_ID
        bad_mode.command = operator_command_t.CMD_SET_MODE
        bad_mode.mode = 42                             # unknown code
        bus.lc.publish("COMAN_COMMAND", bad_mode.encode()); sent += 1
        ref = joint_reference_t()
        ref.run_id = RUN_ID
        ref.q = [float("inf")] * 6
        bus.lc.publish("COMAN_REFERENCE", ref.encode()); sent += 1
        bus.lc.publish("COMAN_COMMAND", force_torque_t().encode()); sent += 1   # wrong fingerprint
        bus.lc.publish("COMAN_COMMAND", operator_command_t().encode()[:-3]); sent += 1  # truncated
        other_run = operator_command_t()               # a valid command for another run
        other_run.run_id = RUN_ID + 1
        other_run.command = operator_command_t.CMD_ESTOP
        bus.lc.publish("COMAN_COMMAND", other_run.encode()); sent += 1
        g = gains_update_t()
        g.run_id = RUN_ID
        g.seq = 5
        g.K_m1 = [-1.0] * 6
        g.K_m2 = [1.0] * 6
        bus.lc.publish("COMAN_GAINS", g.encode()); sent += 1
        out, err = d.communicate(timeout=60)
        time.sleep(0.2)
    last = statuses[-1] if statuses else None
    return {"rc": d.returncode, "sent_bad": sent, "volts_max": max(volts_max),
            "rejected": last.rejected_messages if last else -1,
            "mode": last.mode if last else -1,
            "acks": [(a.request_seq, a.accepted, a.reason) for a in acks], "stderr": err[-500:]}


def robot():
    got, statuses = [], []
    state = {"publish": True, "seq": 0}
    with Bus() as bus:
        bus.lc.subscribe("COMAN_ROBOT_VOLTAGE", lambda ch, d: got.append(voltage_command_t.decode(d)))
        bus.lc.subscribe("COMAN_STATUS", lambda ch, d: statuses.append((time.monotonic(), controller_status_t.decode(d))))

        robot_io = lambda: stand_in_robot(state)
        t = threading.Thread(target=robot_io, daemon=True)
        t.start()
        time.sleep(0.3)
        # A Python stand-in cannot promise 1 kHz on a loaded machine (seen to stall for over
        # 50 ms beside other builds): allow 250 ms between frames.
        import tempfile
        from coman import data_path
        cfgdir = Path(tempfile.mkdtemp())
        text = data_path("config", "daemon.yaml").read_text()
        text = text.replace("sensor_timeout: 0.005", "sensor_timeout: 0.25")
        text = text.replace("robot_config: coman.yaml", f"robot_config: {data_path('config', 'coman.yaml')}")
        text = text.replace("gains: gains.yaml", f"gains: {data_path('config', 'gains.yaml')}")
        (cfgdir / "daemon.yaml").write_text(text)
        d = start_daemon("--config", cfgdir / "daemon.yaml", "--hal", "robot", "--duration", "4",
                         "--mode", "hold")
        time.sleep(2.0)
        commands_while_alive = len(got)
        state["publish"] = False
        t_stop = time.monotonic()
        t.join(timeout=5)
        final_seq = state["seq"]          # the last frame the stand-in sent
        out, err = d.communicate(timeout=60)
        time.sleep(0.2)
    before = [s for (ts, s) in statuses if ts < t_stop - 0.2]
    after = [s for (ts, s) in statuses if ts > t_stop + 0.3]
    # Sensor frame -> command matching: each command names the frame it answers.  The last
    # commands come long after the stand-in stopped, so they answer its final frame (lag 0).
    answered = [c.sensor_seq for c in sorted(got, key=lambda c: c.seq) if c.sensor_seq > 0]
    lags = [final_seq - c.sensor_seq for c in got if c.sensor_seq > 0][-5:]
    return {"rc": d.returncode, "commands": commands_while_alive, "lags": lags,
            "final_seq": final_seq, "answered": len(answered),
            "answered_max": max(answered, default=0),
            "answered_backwards": sum(1 for a, b in zip(answered, answered[1:]) if b < a),
            "max_volts": max((max(abs(v) for v in c.volts) for c in got), default=0.0),
            "mode_before": before[-1].mode if before else -1,
            "faults_before": before[-1].fault_flags if before else -1,
            "mode_after": after[-1].mode if after else -1,
            "faults_after": after[-1].fault_flags if after else -1,
            "stderr": err[-500:]}


def gains():
    acks = []
    with Bus() as bus:
        bus.lc.subscribe("COMAN_GAINS_ACK", lambda ch, d: acks.append(gains_ack_t.decode(d)))
        d = start_daemon("--realtime", "on", "--duration", "5", "--mode", "hold")
        time.sleep(0.8)
        push = subprocess.run([sys.executable, "-m", "coman.cli", "gains", "push",
                               os.environ["COMAN_GAINS_FILE"], "--lcm-url", URL],
                              capture_output=True, text=True, timeout=60)
        out, err = d.communicate(timeout=60)
    return {"rc": d.returncode, "push_rc": push.returncode, "push_out": push.stdout[-800:],
            "push_err": push.stderr[-800:], "acks": sum(1 for a in acks if a.accepted)}


def origin():
    """A daemon with an HMAC key: unsigned or mis-signed commands and another run's are
    refused and counted; a signed command of this run is taken."""
    import tempfile
    from coman import lcm_io
    key = b"0123456789abcdef-shared-key-for-the-test"
    kf = Path(tempfile.mkdtemp()) / "key"
    kf.write_bytes(key)
    statuses = []
    with Bus() as bus:
        bus.lc.subscribe("COMAN_STATUS", lambda ch, d: statuses.append(controller_status_t.decode(d)))
        d = start_daemon("--realtime", "on", "--duration", "4", "--mode", "hold", "--run-id", str(RUN_ID),
                         "--auth-key-file", str(kf))
        time.sleep(1.0)
        m = operator_command_t()
        m.run_id = RUN_ID
        m.command = operator_command_t.CMD_SET_MODE
        m.mode = operator_command_t.MODE_IDLE
        bus.lc.publish("COMAN_COMMAND", m.encode())                        # unsigned
        bus.lc.publish("COMAN_COMMAND", lcm_io.signed(m.encode(), b"x" * 32))   # wrong key
        m.run_id = RUN_ID + 1
        bus.lc.publish("COMAN_COMMAND", lcm_io.signed(m.encode(), key))    # another run's
        time.sleep(0.5)
        mode_after_bad = statuses[-1].mode if statuses else -1
        m.run_id = RUN_ID
        bus.lc.publish("COMAN_COMMAND", lcm_io.signed(m.encode(), key))    # this run's, signed
        time.sleep(0.5)
        out, err = d.communicate(timeout=60)
    last = statuses[-1] if statuses else None
    return {"rc": d.returncode, "mode_after_bad": mode_after_bad, "mode": last.mode if last else -1,
            "rejected": last.rejected_messages if last else -1, "run_id": last.run_id if last else -1,
            "rejected_by": list(last.rejected_by) if last else [], "stderr": err[-800:]}


if __name__ == "__main__":
    netns_setup()
    print(json.dumps(globals()[sys.argv[1]]()))
