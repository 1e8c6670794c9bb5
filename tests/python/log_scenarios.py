"""The daemon's event log over real UDP multicast, run by test_daemon_log.py inside a
private network namespace (`unshare -n`, set up as in daemon_scenarios.py).  Each scenario
prints one JSON line; the test reads the log file itself.

    unshare -n python log_scenarios.py complete|cap   (COMAN_LOG=<path>)
"""
import json
import os
import random
import subprocess
import sys
import time

import lcm

from coman.daemon_proc import daemon_binary
from coman.msgs import controller_status_t, operator_command_t
from daemon_scenarios import URL, Bus, netns_setup


def start(*args):
    # The daemon on the configuration's own URL (no enlarged receive buffer): the log must
    # not depend on how much of the bus the daemon's socket can take in.
    return subprocess.Popen([str(daemon_binary()), "--lcm-url", URL, *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def garbage(rng, n):
    """n inbound messages no decoder accepts: random bytes, and one in ten behind the real
    operator_command_t fingerprint (so the decoder, not the fingerprint check, refuses it)."""
    fp = operator_command_t._get_packed_fingerprint()
    out = []
    for k in range(n):
        body = bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300)))
        out.append(fp + body[:5] if k % 10 == 0 else body)
    return out


def complete():
    """30 s paced at 1 kHz with the log on; from 10 s to 20 s a storm of garbage on the
    operator channel at 10 kHz (2.5 times the daemon's own outbound message rate)."""
    log = os.environ["COMAN_LOG"]
    pub = lcm.LCM(URL)
    msgs = garbage(random.Random(10), 1000)
    d = start("--realtime", "on", "--duration", "30", "--mode", "hold", "--log", log)
    time.sleep(10.0)
    sent, t0 = 0, time.monotonic()
    while time.monotonic() - t0 < 10.0:
        for _ in range(10):                     # 10 per millisecond
            pub.publish("COMAN_COMMAND", msgs[sent % len(msgs)])
            sent += 1
        t_next = t0 + sent / 10000.0
        time.sleep(max(0.0, t_next - time.monotonic()))
    storm_s = time.monotonic() - t0
    out, err = d.communicate(timeout=120)
    return {"rc": d.returncode, "sent": sent, "storm_s": storm_s, "stderr": err[-3000:]}


def cap():
    """A paced run whose log reaches --log-max-bytes early: the statuses on the bus say so."""
    log, max_bytes = os.environ["COMAN_LOG"], int(os.environ["COMAN_LOG_MAX_BYTES"])
    statuses = []
    with Bus() as bus:
        bus.lc.subscribe("COMAN_STATUS", lambda ch, data: statuses.append(controller_status_t.decode(data)))
        time.sleep(0.2)
        d = start("--realtime", "on", "--duration", "3", "--mode", "hold", "--log", log,
                  "--log-max-bytes", max_bytes)
        out, err = d.communicate(timeout=60)
        time.sleep(0.2)
    last = statuses[-1] if statuses else None
    fields = ("ticks", "mode", "dropped_records", "log_state", "log_events", "log_bytes",
              "log_events_dropped", "log_events_unwritten")
    return {"rc": d.returncode, "n_status": len(statuses), "stderr": err[-3000:],
            "last": {f: getattr(last, f, None) for f in fields} if last else None,
            "capped_statuses": sum(1 for s in statuses
                                   if getattr(s, "log_state", None) == getattr(controller_status_t, "LOG_CAPPED", -1))}


if __name__ == "__main__":
    netns_setup()
    print(json.dumps(globals()[sys.argv[1]]()))
