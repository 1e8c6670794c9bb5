"""`coman monitor`: status lines with names from the .lcm constants, malformed messages
counted (never fatal), --count / --timeout, the refreshing screen; in-process on memq://
and end to end over UDP multicast inside a private network namespace."""
import io
import shutil
import subprocess
import sys
import textwrap

import pytest

from coman import lcm_io, monitor
from coman.msgs import controller_status_t, gains_ack_t, operator_command_t

CFG = lcm_io.load_config()
STATUS, STATE = CFG.channel("status"), CFG.channel("state")


def status(seq):
    st = controller_status_t
    return lcm_io.from_numpy(
        st, utime=seq * 20000, seq=seq, phase=st.PHASE_LSS, controller=st.CONTROLLER_B,
        mode=operator_command_t.MODE_BALANCE, tracking=True, cop_x=0.0125, cop_valid=True,
        switching_margin=-0.002, switch_count=3, period_p50_us=1000.0, period_p99_us=1004.5,
        period_max_us=1020.0, jitter_p99_us=4.5, compute_p50_us=11.0, compute_p99_us=19.5,
        compute_max_us=33.0, deadline_misses=2, ticks=seq * 20,
        fault_flags=st.FAULT_WATCHDOG | st.FAULT_FALL, rejected_messages=5, sensor_gaps=1,
        saturated_mask=0b100001, dropped_records=2, log_state=st.LOG_CAPPED, log_events=seq * 80,
        log_bytes=seq * 16000, log_events_dropped=4, log_events_unwritten=9)


@pytest.fixture
def lc():
    import lcm
    return lcm.LCM("memq://")


def test_plain_lines_and_malformed_counted(lc):
    mon = monitor.Monitor(lc, STATUS, STATE)
    lc.publish(STATUS, status(1).encode())
    lc.publish(STATUS, b"\x01\x02\x03")                      # too short
    lc.publish(STATUS, gains_ack_t().encode())               # wrong type
    lc.publish(STATUS, status(2).encode()[:-2])              # truncated
    lc.publish(STATE, lcm_io.joint_state([0.1] * 6, [0] * 6, [0.1] * 6, [0] * 6, utime=1, seq=44).encode())
    lc.publish(STATE, b"junk-on-state")
    lc.publish(STATUS, status(3).encode())
    lc.publish(STATUS, status(4).encode())
    lc.publish(STATUS, status(5).encode())                   # beyond --count
    out = io.StringIO()
    assert monitor.monitor(lc, STATUS, STATE, count=3, plain=True, out=out, mon=mon) == 0
    lines = out.getvalue().splitlines()
    assert len(lines) == 3
    assert [ln.split()[0] for ln in lines] == ["seq=1", "seq=3", "seq=4"]
    for ln in lines:
        for part in ("phase=LSS", "mode=BALANCE", "ctrl=B", "tracking=on", "cop=+0.0125",
                     "margin=-0.002", "sat=LA|RA", "period=1000.0/1004.5/1020.0us",
                     "jitter_p99=4.5us", "compute=11.0/19.5/33.0us", "faults=WATCHDOG|FALL",
                     "rejected=5", "gaps=1", "records_dropped=2", "log=CAPPED", "log_dropped=4",
                     "log_unwritten=9"):
            assert part in ln, (part, ln)
    assert "malformed=0" in lines[0] and "malformed=4" in lines[1]
    assert "state_seq=44" in lines[1]
    assert mon.malformed == {STATUS: 3, STATE: 1}
    assert mon.last_error.startswith(f"{STATE}: ")          # the last malformed one


def test_screen_names_and_refresh(lc):
    mon = monitor.Monitor(lc, STATUS, STATE)
    text = "\n".join(mon.screen("memq://", color=False))
    assert "waiting for status" in text and "state      waiting" in text
    lc.publish(STATUS, status(1).encode())
    lc.publish(STATUS, b"bad")
    lc.publish(STATUS, status(2).encode())
    out = io.StringIO()
    assert monitor.monitor(lc, STATUS, STATE, count=2, plain=False, out=out, mon=mon,
                           refresh_hz=1000) == 0
    raw = out.getvalue()
    assert "\x1b[J" in raw and "\x1b[?25h" in raw            # redrawn in place, cursor back
    screen = "\n".join(mon.screen("memq://", color=False))
    for part in ("phase      LSS", "mode BALANCE", "controller B (tracking on)", "x +0.0125 m (valid)",
                 "saturated  LA LK LH RH RK RA", "faults     WATCHDOG FALL", "deadline misses 2 / 40 ticks",
                 "rejected   by daemon 5", f"malformed here {STATUS} 1, {STATE} 0",
                 "record     loop records dropped 2   log CAPPED 160 events 0.0 MB   dropped 4   not written 9"):
        assert part in screen, (part, screen)


def test_timeout_exits_2(lc, capsys):
    assert monitor.monitor(lc, STATUS, count=3, timeout=0.2, plain=True, out=io.StringIO()) == 2
    assert "no status" in capsys.readouterr().err


def _can_unshare():
    if not shutil.which("unshare") or not shutil.which("ip"):
        return False
    r = subprocess.run(["unshare", "-n", "sh", "-c", "ip link set lo up"], capture_output=True)
    return r.returncode == 0


PUBLISHER = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, sys.argv[1])
    from coman import lcm_io
    from test_lcm_monitor import status
    cfg = lcm_io.load_config()
    lc = lcm_io.open_lcm(cfg.url)
    js = lcm_io.joint_state([0.0] * 6, [0.0] * 6, [0.0] * 6, [0.0] * 6, utime=0, seq=9)
    t_end = time.monotonic() + 15
    seq = 0
    while time.monotonic() < t_end:
        seq += 1
        lc.publish(cfg.channel("status"), b"\\xde\\xad\\xbe\\xef")
        lc.publish(cfg.channel("state"), js.encode())
        lc.publish(cfg.channel("status"), status(seq).encode())
        time.sleep(0.02)
""")


@pytest.mark.skipif(not _can_unshare(), reason="needs unshare -n (a private network namespace)")
def test_cli_over_udp_multicast_in_a_network_namespace(tmp_path):
    # The daemon's own URL (udpm, TTL 0), but inside a namespace with only loopback.
    here = str(__import__("pathlib").Path(__file__).resolve().parent)
    (tmp_path / "pub.py").write_text(PUBLISHER)
    script = textwrap.dedent(f"""
        ip link set lo up && ip route add 224.0.0.0/4 dev lo || exit 77
        "{sys.executable}" "{tmp_path / 'pub.py'}" "{here}" &
        pub=$!
        "{sys.executable}" -m coman.cli monitor --count 3 --plain --timeout 10 --state
        rc=$?
        kill $pub 2>/dev/null; wait $pub 2>/dev/null
        exit $rc
    """)
    r = subprocess.run(["unshare", "-n", "bash", "-c", script], capture_output=True, text=True,
                       timeout=60)
    if r.returncode == 77:
        pytest.skip("cannot configure loopback multicast in the namespace")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 3, r.stdout
    assert all("phase=LSS" in ln and "faults=WATCHDOG|FALL" in ln for ln in lines)
    assert "malformed=0" not in lines[-1]


def test_cli_arguments(capsys):
    from coman import cli
    with pytest.raises(ValueError):
        monitor.run(cli.build_parser().parse_args(["monitor", "--count", "0"]))
    assert cli.main(["monitor", "--lcm-url", "memq://", "--timeout", "0.1", "--plain"]) == 2


def test_replays_a_log_file(tmp_path, capsys):
    # An LCM event log (what lcm-logger and the daemon's --log write), read through the
    # file:// provider as fast as possible; malformed events are counted.
    import lcm
    from coman import cli
    path = tmp_path / "run.lcmlog"
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for i in range(1, 5):
        log.write_event(i * 20000, STATUS, status(i).encode())
        log.write_event(i * 20000 + 1, STATUS, b"not a status")
        log.write_event(i * 20000 + 2, "OTHER", b"ignored")
    log.close()
    assert cli.main(["monitor", "--lcm-url", f"file://{path}?speed=0", "--plain"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in lines] == ["seq=1", "seq=2", "seq=3", "seq=4"]
    assert "malformed=3" in lines[-1]
    empty = tmp_path / "empty.lcmlog"
    lcm.EventLog(str(empty), "w", overwrite=True).close()
    assert cli.main(["monitor", "--lcm-url", f"file://{empty}?speed=0", "--plain"]) == 2
