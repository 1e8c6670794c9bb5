"""coman_daemon end to end: LCM rate and sequence, fuzzed input, the robot HAL against a
stand-in robot, gains push, graceful shutdown with a complete log, --require-rt.
Multi-process LCM runs inside a private network namespace (daemon_scenarios.py)."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import lcm
import pytest

from coman.daemon_proc import daemon_binary
from coman.msgs import joint_state_t, voltage_command_t

HERE = Path(__file__).resolve().parent


def scenario(name, timeout=120, env=None):
    r = subprocess.run(["unshare", "-n", sys.executable, str(HERE / "daemon_scenarios.py"), name],
                       capture_output=True, text=True, timeout=timeout, env={**os.environ, **(env or {})})
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_state_at_configured_rate_without_gaps_for_10s():
    r = scenario("rate")
    assert r["rc"] == 0, r["stderr"]
    # Every tick's state published, in order: 1 .. 10000 (10 s at 1 kHz; the subscriber
    # started first).  A state message the test did not see must be one the kernel counted as
    # dropped at a full receive buffer (UDP; the namespace cannot raise net.core.rmem_max).
    assert r["first_seq"] == 1 and r["last_seq"] == 10000, r
    assert r["n"] + r["lost"] == 10000, r
    assert r["publish_refused"] == 0, r["stderr"]
    assert r["lost"] <= r["udp_rcvbuf_errors"], r
    # The period, from the daemon's own state stamps: the median tick-to-tick interval.
    assert r["median_interval_us"] == pytest.approx(1000.0, rel=0.01), r
    # The schedule: every 1 ms slot of the span either ticked or is a deadline miss the daemon
    # counted and printed (a VM stall of ~270 ms once made the plain tick rate 973.6 Hz; the
    # loop skips missed deadlines, it does not burst to make them up, so those slots are
    # misses, and an unreported loss of time still fails here).
    assert r["deadline_misses"] is not None, r["stderr"]
    slots_hz = (r["n"] - 1 + r["deadline_misses"]) / r["span_s"]
    assert slots_hz == pytest.approx(1000.0, rel=0.01), r
    # How many deadlines are missed is the machine's, not the daemon's: a vCPU the host has
    # descheduled stalls every thread on it (a CI run missed 2147 of 12146 slots, ticks at a
    # 1000 us median and every slot accounted; bench/run_daemon_timing measures misses and
    # wake-up latency against cyclictest in the same run).  They are a result, so the test
    # requires them counted (above) and reported in the status stream, and prints them.  The
    # daemon's own share is its compute time, which a systematic overrun would show (and the
    # median interval above with it).
    # (The last status message the test saw; were datagrams dropped, it may be an earlier one.)
    if r["udp_rcvbuf_errors"] == 0:
        assert r["status_misses_last"] == r["deadline_misses"], r
    else:
        assert r["status_misses_last"] <= r["deadline_misses"], r
    assert r["compute_p50_us_median"] < 250.0, r
    print(f"rate: {r['rate_hz']:.1f} Hz ticks, median interval {r['median_interval_us']} us, "
          f"{r['deadline_misses']} deadline misses, slots {slots_hz:.1f} Hz, "
          f"{r['long_interval_slots']} slots in intervals over 1.5 ms, longest {r['longest_interval_us']} us, "
          f"compute p50 {r['compute_p50_us_median']:.1f} us, {r['lost']} state messages lost "
          f"({r['udp_rcvbuf_errors']} datagrams dropped at full receive buffers)")


def test_fuzzed_and_malformed_messages_are_rejected_and_counted():
    r = scenario("fuzz")
    assert r["rc"] == 0, r["stderr"]
    assert r["volts_max"] <= 24.0
    assert r["rejected"] >= r["sent_bad"] - 1   # every bad one counted (random bytes may decode)
    assert "wrong_run=1" in r["stderr"]          # the valid e-stop for another run was refused
    assert r["mode"] == 1                        # still holding
    assert (5, False, "K_m1 must be > 0 (positive definite)") in [tuple(a) for a in r["acks"]]


def test_commands_only_from_this_run_and_signed_with_the_key():
    """Issue 10: a second experiment or a replayed log on the same multicast group could
    drive the robot.  Commands now carry the run id the daemon prints and publishes, and
    with lcm.auth_key_file their HMAC-SHA256 must verify."""
    r = scenario("origin")
    assert r["rc"] == 0, r["stderr"]
    assert r["run_id"] == 4242 and "run id 4242" in r["stderr"]
    assert r["mode_after_bad"] == 1              # still hold: unsigned, mis-signed, other run
    assert r["rejected"] == 3
    assert "wrong_run=1" in r["stderr"] and "bad_mac=2" in r["stderr"]
    from coman.msgs import controller_status_t as st   # the status carries the reasons too
    assert r["rejected_by"][st.REJECT_WRONG_RUN] == 1 and r["rejected_by"][st.REJECT_BAD_MAC] == 2
    assert r["mode"] == 0                        # the signed command of this run was taken


def test_robot_hal_against_a_stand_in_robot():
    r = scenario("robot")
    assert r["rc"] == 0, r["stderr"]
    assert r["commands"] > 1000
    assert r["max_volts"] <= 24.0
    assert r["mode_before"] == 1 and r["faults_before"] & 2 == 0, (r["faults_before"], r["stderr"])  # hold, not stale
    assert r["mode_after"] == 4 and r["faults_after"] & 2            # safe, FAULT_SENSOR_STALE
    # Over 1000 commands answer frames the stand-in sent, never an older one than the command
    # before it, and once the stand-in stops the commands answer its final frame (a lost
    # datagram or two at most): the daemon acts on the newest frame, not a stale one.
    assert r["answered"] > 1000 and r["answered_max"] <= r["final_seq"]
    assert r["answered_backwards"] == 0
    assert len(r["lags"]) == 5 and all(0 <= lag <= 2 for lag in r["lags"]), r["lags"]


def test_gains_push_to_a_running_daemon(repo):
    r = scenario("gains", env={"COMAN_GAINS_FILE": str(repo / "config" / "gains.yaml")})
    assert r["rc"] == 0
    assert r["push_rc"] == 0, r["push_out"] + r["push_err"]
    assert r["acks"] == 9                        # 3 phases x 3 controllers


def test_sigterm_ramps_to_zero_and_the_log_is_complete(tmp_path):
    log = tmp_path / "run.lcmlog"
    d = subprocess.Popen([str(daemon_binary()), "--lcm-url", "memq://", "--realtime", "on",
                          "--mode", "balance", "--setpoint", "0.1,0.2,-0.1,-0.1,0.2,0.1",
                          "--log", str(log)], stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)
    d.send_signal(signal.SIGTERM)
    _, err = d.communicate(timeout=30)
    assert d.returncode == 0, err
    states, volts = [], []
    for e in lcm.EventLog(str(log), "r"):
        if e.channel == "COMAN_STATE":
            states.append(joint_state_t.decode(e.data).seq)
        elif e.channel == "COMAN_VOLTAGE":
            volts.append(voltage_command_t.decode(e.data))
    assert len(states) == len(volts) > 1000
    assert states == list(range(1, len(states) + 1))      # no event lost
    assert max(abs(v) for v in volts[-1].volts) == 0.0    # ramped to zero
    steps = [max(abs(a - b) for a, b in zip(v1.volts, v0.volts)) for v0, v1 in zip(volts, volts[1:])]
    assert max(steps) <= 1.0 + 1e-9                        # slew-limited all the way
    assert "published" in err and "0 records dropped" in err


def test_sigkill_leaves_a_readable_log(tmp_path):
    """Issue 10: what SIGKILL leaves must be a readable log.  The daemon's writer thread may be
    killed mid-event; the readers take every complete event and say the tail is partial."""
    from coman import analyze, logs
    log = tmp_path / "killed.lcmlog"
    d = subprocess.Popen([str(daemon_binary()), "--lcm-url", "memq://", "--realtime", "on",
                          "--mode", "hold", "--log", str(log)], stderr=subprocess.DEVNULL)
    time.sleep(1.5)
    d.kill()
    d.wait(timeout=30)
    run = logs.read(log)
    assert len(run.t) > 1000
    m = analyze.metrics(run)
    assert m["truncated_tail_bytes"] == run.truncated_tail_bytes
    if run.truncated_tail_bytes:
        assert any("incomplete event" in w for w in analyze.completeness_warnings(m))
    n = sum(1 for _ in lcm.EventLog(str(log), "r"))   # LCM's own reader agrees
    assert n >= sum(run.channels.values())
    print(f"killed after 1.5 s: {len(run.t)} ticks read, tail {run.truncated_tail_bytes} bytes partial")


def test_require_rt_refuses_without_realtime_privileges():
    # An unprivileged user cannot get SCHED_FIFO: --require-rt must refuse to start.
    r = subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups",
                        str(daemon_binary()), "--lcm-url", "memq://", "--realtime", "on",
                        "--duration", "1", "--require-rt"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 3
    assert "--require-rt" in r.stderr and "SCHED_FIFO" in r.stderr
    # Without the flag the same run warns once and completes.
    r = subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups",
                        str(daemon_binary()), "--lcm-url", "memq://", "--realtime", "on",
                        "--duration", "0.5"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("warning: running without full real-time set-up") == 1


def test_bad_configuration_names_the_key(tmp_path, repo):
    cfg = tmp_path / "daemon.yaml"
    cfg.write_text((repo / "config" / "daemon.yaml").read_text()
                   .replace("rate_hz: 1000", "rate_hz: fast")
                   .replace("robot_config: coman.yaml", f"robot_config: {repo}/config/coman.yaml")
                   .replace("gains: gains.yaml", f"gains: {repo}/config/gains.yaml"))
    r = subprocess.run([str(daemon_binary()), "--config", str(cfg), "--print-config"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert "rate_hz: expected a number" in r.stderr
    r = subprocess.run([str(daemon_binary()), "--hal", "moon"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "hal: expected one of sim, robot, idle" in r.stderr
    r = subprocess.run([str(daemon_binary()), "--print-config", "--rate", "2000"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and "rate_hz: 2000" in r.stdout
