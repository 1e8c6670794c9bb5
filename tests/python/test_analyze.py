"""The analyser from logs only: exact figures on a synthetic log with known errors, and
clear errors for bad logs (missing, not a log, truncated, wrong channels, wrong types)."""
import lcm
import numpy as np
import pytest

from coman import analyze, logs
from coman.msgs import controller_status_t, joint_state_t, voltage_command_t, walk_state_t

N = 1000          # ticks at 1 kHz
ERR = np.array([0.02, 0.01, 0.005, 0.005, 0.01, 0.02])   # |q - q_d| per drive


def synthetic(path, n=N, skip=(), extra=(), missing=None):
    """missing: channel -> ticks whose event on that channel is left out."""
    missing = missing or {}
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for k in range(1, n + 1):
        t = k * 1000
        js = joint_state_t()
        js.utime, js.seq, js.num_joints = t, k, 6
        js.joint_name = ["LA", "LK", "LH", "RH", "RK", "RA"]
        q_d = np.full(6, 0.1 * np.sin(k / 100))
        js.q = list(q_d + ERR * (1 if k % 2 else -1))
        js.qdot = js.theta = js.theta_dot = js.tau = [0.0] * 6
        vc = voltage_command_t()
        vc.utime, vc.seq, vc.sensor_seq, vc.num_drives = t, k, k, 6
        vc.volts = [3.0 * np.sin(k / 50)] * 5 + [10.0 if k == 500 else 1.0]
        vc.saturated = [False] * 6
        vc.slew_limited = [False] * 6
        vc.mode = 3
        ws = walk_state_t()
        ws.utime, ws.seq, ws.mode = t, k, 3
        ws.phase = 0 if k < 400 else 1 if k < 700 else 0      # DS -> LSS -> DS
        ws.q_d, ws.qd_d = list(q_d), [0.0] * 6
        ws.com_x_d = 0.001 * k                                   # 1 m/s desired
        ws.com_x = ws.com_x_d - 0.00002 * k                     # error grows 20 mm/s
        ws.com_z = 0.5
        ws.cop_x, ws.cop_valid, ws.support_sole_x = 0.01, True, 0.0
        ws.switching_margin = 0.02
        ws.volts_jump = 0.5 if k in (400, 700) else 0.0
        for ch, m in (("COMAN_STATE", js), ("COMAN_VOLTAGE", vc), ("COMAN_WALK", ws)):
            if ch not in skip and k not in missing.get(ch, ()):
                log.write_event(t, ch, m.encode())
        if k % 20 == 0:
            s = controller_status_t()
            s.ticks, s.compute_p99_us = k, 12.0
            log.write_event(t, "COMAN_STATUS", s.encode())
    for ch, data in extra:
        log.write_event(0, ch, data)
    log.close()
    return path


def test_known_errors_come_out_exactly(tmp_path):
    m = analyze.metrics(logs.read(synthetic(tmp_path / "s.lcmlog")))
    assert m["ticks"] == N and m["walk_ticks"] == N
    assert m["joint_error_rad"]["ankle"] == pytest.approx(0.02, abs=1e-12)
    assert m["joint_error_rad"]["knee"] == pytest.approx(0.01, abs=1e-12)
    assert m["joint_error_rad"]["hip"] == pytest.approx(0.005, abs=1e-12)
    # X-CoM error 0.02 mm per tick: mean over k = 1..N of 0.02 k um, final 20 mm, over 0.999 s
    assert m["xcom_error_mm"]["mean"] == pytest.approx(0.02 * (N + 1) / 2, rel=1e-9)
    assert m["xcom_error_mm"]["final"] == pytest.approx(20.0, rel=1e-9)
    assert m["xcom_error_mm"]["gradient_mm_per_s"] == pytest.approx(20.0 / 0.999, rel=1e-9)
    assert m["xcom_error_mm"]["desired_travel_m"] == pytest.approx(0.999, rel=1e-9)
    assert m["voltage"]["peak_V"] == pytest.approx(10.0)
    assert m["voltage"]["peak_per_drive_V"][5] == pytest.approx(10.0)
    assert m["switches"]["count"] == 2
    assert m["switches"]["sequence"] == [0, 1, 0]
    assert m["switches"]["times_s"] == pytest.approx([0.4, 0.7])
    assert m["switches"]["max_voltage_jump_V"] == pytest.approx(0.5)
    assert m["cop"]["valid_fraction"] == 1.0
    assert m["loop"]["ticks"] == N


def test_bad_logs_give_clear_errors(tmp_path):
    with pytest.raises(logs.LogError, match="no such log file"):
        logs.read(tmp_path / "nope.lcmlog")
    junk = tmp_path / "junk.lcmlog"
    junk.write_bytes(b"this is not an LCM log at all")
    with pytest.raises(logs.LogError, match="not an LCM event log"):
        logs.read(junk)
    good = synthetic(tmp_path / "g.lcmlog")
    # A log whose writer was killed ends in a partial event: read up to it, and said so.
    trunc = tmp_path / "t.lcmlog"
    trunc.write_bytes(good.read_bytes()[:-7])
    full, cut = logs.read(good), logs.read(trunc)
    assert full.truncated_tail_bytes == 0 and cut.truncated_tail_bytes > 7
    assert sum(cut.channels.values()) == sum(full.channels.values()) - 1
    corrupt = tmp_path / "c.lcmlog"
    b = bytearray(good.read_bytes())
    b[len(b) // 2: len(b) // 2 + 64] = bytes(64)     # a hole in the middle: no sync word there
    corrupt.write_bytes(bytes(b))
    with pytest.raises(logs.LogError, match="corrupt at event|truncated|not a|decode"):
        logs.read(corrupt)
    with pytest.raises(logs.LogError, match=r"missing channel\(s\) COMAN_WALK"):
        logs.read(synthetic(tmp_path / "w.lcmlog", n=50, skip=("COMAN_WALK",)))
    wrong = synthetic(tmp_path / "x.lcmlog", n=10, extra=[("COMAN_STATE", walk_state_t().encode())])
    with pytest.raises(logs.LogError, match="is not a joint_state_t"):
        logs.read(wrong)


def test_push_metrics_refuses_logs_without_rest_cop_or_push_window(tmp_path):
    lg = logs.read(synthetic(tmp_path / "p.lcmlog"))
    assert analyze.push_metrics(lg, 0.5, 0.2)["rest_cop_x"] == pytest.approx(0.01)
    with pytest.raises(logs.LogError, match=r"p\.lcmlog: no ticks in the push window"):
        analyze.push_metrics(lg, 5.0, 0.2)          # the log is 1 s long
    lg.cop_valid[:] = False
    with pytest.raises(logs.LogError, match=r"p\.lcmlog: no valid CoP before the push"):
        analyze.push_metrics(lg, 0.5, 0.2)


def test_push_metrics_after_a_step_settles_on_the_new_stance(tmp_path):
    """A recovery step (a phase other than double support after the push) moves where the CoP
    settles: the settling is measured against the new stance (the mean valid CoP of the last
    0.5 s), not the rest before the push, and the run says it stepped."""
    lg = logs.read(synthetic(tmp_path / "s.lcmlog"))
    t = lg.t - lg.t[0]
    assert t[-1] > 0.95
    lg.phase[:] = 0                                          # standing throughout
    in_place = analyze.push_metrics(lg, 0.2, 0.05)
    assert not in_place["stepped"] and in_place["settled_cop_x"] == in_place["rest_cop_x"]
    lg.phase[(t > 0.25) & (t < 0.35)] = 1                    # the step: single support
    lg.cop_x[t >= 0.25] = 0.09                               # the new stance's CoP...
    lg.cop_x[(t > 0.4) & (t < 0.45)] = 0.2                   # ... after it has rocked
    lg.cop_valid[:] = True
    pm = analyze.push_metrics(lg, 0.2, 0.05)
    assert pm["stepped"] and not pm["fell"]
    assert pm["settled_cop_x"] == pytest.approx(0.09)
    assert pm["recovery_s"] == pytest.approx(t[t < 0.45].max() - 0.25, abs=2e-3)
    assert pm["rest_cop_x"] == pytest.approx(0.01)


def test_cli_reports_bad_log_without_traceback(tmp_path):
    import subprocess, sys
    junk = tmp_path / "junk.lcmlog"
    junk.write_bytes(b"\x00" * 40)
    r = subprocess.run([sys.executable, "-m", "coman.cli", "analyze", str(junk)], capture_output=True, text=True)
    assert r.returncode == 2 and "not an LCM event log" in r.stderr and "Traceback" not in r.stderr


GAPS = {"COMAN_STATE": set(range(101, 111)) | {500, 700},
        "COMAN_VOLTAGE": set(range(101, 111)) | {500},
        "COMAN_WALK": set(range(101, 111)) | {500}}


def test_missing_ticks_are_counted_and_located(tmp_path):
    m = analyze.metrics(logs.read(synthetic(tmp_path / "gaps.lcmlog", missing=GAPS)))
    g = m["log_gaps"]
    assert g["missing_ticks"] == 12 and g["expected_ticks"] == N
    assert g["per_channel"] == {"COMAN_STATE": 12, "COMAN_VOLTAGE": 11, "COMAN_WALK": 11}
    assert g["ranges"] == [[101, 110], [500, 500], [700, 700]]
    assert g["after_s"] == pytest.approx([0.1, 0.499, 0.699])   # the tick before each gap
    assert m["ticks"] == N - 12           # the analysis uses the ticks that have all three
    complete = analyze.metrics(logs.read(synthetic(tmp_path / "full.lcmlog")))["log_gaps"]
    assert complete["missing_ticks"] == 0 and complete["ranges"] == []


def test_cli_warns_about_gaps_in_text_and_json(tmp_path):
    import json, subprocess, sys
    path = synthetic(tmp_path / "gaps.lcmlog", missing=GAPS)
    r = subprocess.run([sys.executable, "-m", "coman.cli", "analyze", str(path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "12 of 1000 ticks missing" in r.stdout and "seq 101-110" in r.stdout
    assert "12 of 1000 ticks missing" in r.stderr          # a warning, also when stdout is parsed
    r = subprocess.run([sys.executable, "-m", "coman.cli", "analyze", "--json", str(path)],
                       capture_output=True, text=True)
    assert r.returncode == 0 and json.loads(r.stdout)["log_gaps"]["missing_ticks"] == 12
    r = subprocess.run([sys.executable, "-m", "coman.cli", "analyze", str(synthetic(tmp_path / "ok.lcmlog"))],
                       capture_output=True, text=True)
    assert "missing" not in r.stdout + r.stderr


@pytest.mark.parametrize("suffix", [".gz", ".xz"])
def test_compressed_logs_read_transparently(tmp_path, suffix):
    import gzip, lzma
    plain = synthetic(tmp_path / "s.lcmlog", missing=GAPS)
    packed = tmp_path / ("s.lcmlog" + suffix)
    packed.write_bytes((gzip if suffix == ".gz" else lzma).compress(plain.read_bytes()))
    a, b = logs.read(plain), logs.read(packed)
    assert b.path == str(packed)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.volts, b.volts) and a.channels == b.channels
    ma, mb = analyze.metrics(a), analyze.metrics(b)
    ma.pop("log"), mb.pop("log")
    assert ma == mb
    bad = tmp_path / ("bad.lcmlog" + suffix)
    bad.write_bytes(packed.read_bytes()[:-20])
    with pytest.raises(logs.LogError, match=r"bad\.lcmlog" + suffix.replace(".", r"\.") + ": .*compressed"):
        logs.read(bad)
