"""pytest-benchmark: `coman analyze`'s log reader (C++ framing and decoding into numpy,
seq alignment) beside a plain `lcm.EventLog` loop that only decodes, on the same 10 s
daemon log (40,500 events), in the same run.  Target: >= 1 million events per second.

    .venv/bin/python -m pytest bench/bench_analyze.py --benchmark-only -q
"""
import subprocess

import lcm
import pytest

from coman import logs
from coman.daemon_proc import daemon_binary
from coman.msgs import (controller_status_t, force_torque_t, joint_state_t, voltage_command_t,
                        walk_state_t)


@pytest.fixture(scope="module")
def log10(tmp_path_factory):
    p = tmp_path_factory.mktemp("bench") / "run.lcmlog"
    subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--duration", "10", "--mode", "balance",
                    "--log", str(p)], check=True, capture_output=True)
    return p


def test_coman_analyze_reader(benchmark, log10):
    r = benchmark(logs.read, log10)
    n = sum(r.channels.values())
    benchmark.extra_info["events"] = n
    benchmark.extra_info["events_per_s"] = n / benchmark.stats.stats.median
    assert r.q.shape == (10000, 6)


def test_reference_plain_eventlog_decode(benchmark, log10):
    dec = {"COMAN_STATE": joint_state_t, "COMAN_VOLTAGE": voltage_command_t, "COMAN_WALK": walk_state_t,
           "COMAN_STATUS": controller_status_t, "COMAN_FT": force_torque_t}

    def plain():
        n = 0
        for e in lcm.EventLog(str(log10), "r"):
            dec[e.channel].decode(e.data)
            n += 1
        return n
    n = benchmark.pedantic(plain, rounds=3, iterations=1)
    benchmark.extra_info["events_per_s"] = n / benchmark.stats.stats.median
