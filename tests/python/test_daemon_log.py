"""coman_daemon's event log (docs/daemon.md, "LCM and logging"): complete over real UDP
multicast even while the operator channel is flooded with garbage, drop counters in the
status and the run summary, the size cap, and the configuration of the cap."""
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import lcm
import numpy as np
import pytest

from coman import _core
from coman.daemon_proc import daemon_binary
from coman.msgs import controller_status_t

HERE = Path(__file__).resolve().parent
SUMMARY = re.compile(r"stopped after (\d+) ticks .* (\d+) records dropped, (\d+) published \((\d+) refused by the transport\); "
                     r"log (\S+): (\d+) events, (\d+) bytes written, (\d+) events dropped \(log ring full\), "
                     r"(\d+) not written \(cap or write failure\)")


def scenario(name, env, timeout=180):
    r = subprocess.run(["unshare", "-n", sys.executable, str(HERE / "log_scenarios.py"), name],
                       capture_output=True, text=True, timeout=timeout, env={**os.environ, **env})
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def summary(stderr):
    m = SUMMARY.search(stderr)
    assert m, stderr
    ticks, dropped, published, refused, path, events, nbytes, log_dropped, unwritten = m.groups()
    return {"ticks": int(ticks), "dropped_records": int(dropped), "published": int(published),
            "refused": int(refused),
            "path": path, "log_events": int(events), "log_bytes": int(nbytes),
            "log_events_dropped": int(log_dropped), "log_events_unwritten": int(unwritten)}


def test_paced_30s_over_udp_logs_every_tick_during_an_inbound_storm(tmp_path):
    log = tmp_path / "run.lcmlog"
    r = scenario("complete", {"COMAN_LOG": str(log)})
    assert r["rc"] == 0, r["stderr"]
    assert r["sent"] >= 99000 and r["storm_s"] < 11.0      # the storm happened (10 kHz, 10 s)
    s = summary(r["stderr"])
    print(r["stderr"].strip().splitlines()[-1])
    assert s["dropped_records"] == 0 and s["log_events_dropped"] == 0 and s["log_events_unwritten"] == 0
    assert s["refused"] == 0
    d = _core.read_daemon_log(str(log))
    n = s["ticks"]
    assert n >= 30000
    # Every tick's four records, in order, none missing.
    for k in ("state_seq", "volt_seq", "walk_seq", "ft_seq"):
        assert np.array_equal(d[k], np.arange(1, n + 1)), (k, len(d[k]), n)
    # A standard LCM event log: lcm.EventLog reads all of it; the file is what the daemon counted.
    events = sum(1 for _ in lcm.EventLog(str(log), "r"))
    assert events == d["events"] == s["log_events"]
    assert log.stat().st_size == s["log_bytes"]
    st = [controller_status_t.decode(b) for b in d["status_raw"]]
    assert [x.seq for x in st] == list(range(1, len(st) + 1)) and len(st) >= n // 20 - 1
    last = st[-1]
    assert last.dropped_records == 0 and last.log_events_dropped == 0 and last.log_events_unwritten == 0
    assert last.log_state == controller_status_t.LOG_WRITING
    # Counts as of each status: they never go back, and the last is close to the file's.
    assert all(b.log_bytes >= a.log_bytes and b.log_events >= a.log_events for a, b in zip(st, st[1:]))
    assert 0.99 * s["log_bytes"] < last.log_bytes <= s["log_bytes"]
    # The inbound garbage is in the log as received, and the daemon refused each one.
    received = d["channels"].get("COMAN_COMMAND", 0)
    assert received > 0.5 * r["sent"]
    assert received == last.rejected_messages
    assert last.mode == 1                                     # held the robot throughout


def test_size_cap_stops_logging_says_so_and_keeps_controlling(tmp_path):
    log, cap = tmp_path / "capped.lcmlog", 300_000
    r = scenario("cap", {"COMAN_LOG": str(log), "COMAN_LOG_MAX_BYTES": str(cap)}, timeout=90)
    assert r["rc"] == 0, r["stderr"]
    msg = [ln for ln in r["stderr"].splitlines() if "log.max_bytes" in ln]
    assert len(msg) == 1, r["stderr"]                          # one message, naming file and cap
    assert str(log) in msg[0] and str(cap) in msg[0] and "control continues" in msg[0]
    s = summary(r["stderr"])
    assert s["ticks"] >= 3000 and s["log_events_unwritten"] > 1000
    assert 0 < log.stat().st_size == s["log_bytes"] <= cap
    d = _core.read_daemon_log(str(log))                       # whole events only
    assert np.array_equal(d["state_seq"], np.arange(1, len(d["state_seq"]) + 1))
    # The capped log says so itself: it ends with the status that reports the cap.
    st = [controller_status_t.decode(b) for b in d["status_raw"]]
    assert st[-1].log_state == controller_status_t.LOG_CAPPED
    assert {x.log_state for x in st[:-1]} == {controller_status_t.LOG_WRITING}
    a = subprocess.run([sys.executable, "-m", "coman.cli", "analyze", str(log)], capture_output=True,
                       text=True, timeout=60)
    assert a.returncode == 0 and "stopped logging at log.max_bytes" in a.stdout, a.stdout + a.stderr
    last = r["last"]
    assert last["log_state"] == controller_status_t.LOG_CAPPED
    assert last["log_events_unwritten"] > 0 and last["log_bytes"] == s["log_bytes"]
    assert last["mode"] == 1 and last["ticks"] > 2500          # still controlling
    assert r["capped_statuses"] > 100


def test_log_cap_configuration_names_the_key(tmp_path, repo):
    daemon = str(daemon_binary())
    r = subprocess.run([daemon, "--print-config"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and "max_bytes: 2147483648" in r.stdout      # 2 GiB by default
    r = subprocess.run([daemon, "--print-config", "--log-max-bytes", "5e6"], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 0 and "max_bytes: 5000000" in r.stdout
    for bad in ("0", "-5", "1000", "2.5e6x"):
        r = subprocess.run([daemon, "--print-config", "--log-max-bytes", bad], capture_output=True,
                           text=True, timeout=30)
        assert r.returncode == 2 and "--log-max-bytes" in r.stderr, (bad, r.stderr)
    cfg = tmp_path / "daemon.yaml"
    cfg.write_text((repo / "config" / "daemon.yaml").read_text()
                   .replace("max_bytes: 2147483648", "max_bytes: lots")
                   .replace("robot_config: coman.yaml", f"robot_config: {repo}/config/coman.yaml")
                   .replace("gains: gains.yaml", f"gains: {repo}/config/gains.yaml"))
    r = subprocess.run([daemon, "--config", str(cfg), "--print-config"], capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 2 and "log.max_bytes: expected a number" in r.stderr, r.stderr
    cfg.write_text(cfg.read_text().replace("max_bytes: lots", "max_bytes: 100"))
    r = subprocess.run([daemon, "--config", str(cfg), "--print-config"], capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 2 and "log.max_bytes" in r.stderr and "65536" in r.stderr, r.stderr


def test_unpaced_run_logs_every_tick_and_what_it_counted(tmp_path):
    """The experiments' set-up (memq://, simulated time): complete, and the summary line's
    counts are the file's."""
    log = tmp_path / "u.lcmlog"
    r = subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--duration", "3", "--mode", "hold",
                        "--log", str(log)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    s = summary(r.stderr)
    d = _core.read_daemon_log(str(log))
    assert np.array_equal(d["state_seq"], np.arange(1, s["ticks"] + 1))
    assert s["log_events"] == d["events"] and s["log_bytes"] == log.stat().st_size
    assert s["log_events_dropped"] == 0 and s["log_events_unwritten"] == 0
