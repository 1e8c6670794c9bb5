"""Gains for the running daemon.  `coman gains push FILE` loads a gains file (validated by
the same C++ loader the daemon uses), then for every phase (DS, LSS, RSS) and controller
(A, B, C) publishes a gains_update_t on the gains channel (lcm.channels.gains of
config/daemon.yaml) and waits for the daemon's gains_ack_t with the matching request_seq.
It prints accepted, or rejected with the daemon's reason, per update.  Every update carries
the daemon's run id (read from its status message unless --run-id gives it) and, with
--key-file, its HMAC-SHA256 (the daemon's lcm.auth_key_file).  Exit status: 0 all accepted,
1 any rejected, 2 no acknowledgement within --timeout (no daemon?) or a bad file."""
from __future__ import annotations

import sys
import time

from . import _core, lcm_io
from .cli_types import existing_file, positive_float, positive_int
from .errors import InputError
from .typed import registered_controllers

HELP = "send a gains file to the running daemon (gains push FILE)"

PHASES = ("DS", "LSS", "RSS")
CONTROLLERS = registered_controllers()   # the C++ registry's (controller_registry.hpp)
GAIN_NAMES = ("K_m1", "K_m2", "K_j1", "K_j2")


def add_arguments(p):
    sub = p.add_subparsers(dest="gains_action", metavar="ACTION")
    sub.required = True
    push = sub.add_parser("push", help="publish every phase/controller of FILE and wait for the acks",
                          description=__doc__)
    push.add_argument("file", type=existing_file, help="gains file (the format of config/gains.yaml)")
    push.add_argument("--config", type=existing_file,
                      help="daemon configuration for the LCM URL and channels (default config/daemon.yaml)")
    push.add_argument("--lcm-url", help="LCM URL (default lcm.url of the configuration)")
    push.add_argument("--timeout", type=positive_float, default=2.0,
                      help="seconds to wait for each acknowledgement (default 2)")
    push.add_argument("--phase", action="append", choices=PHASES,
                      help="only this phase (repeatable; default all)")
    push.add_argument("--controller", action="append", choices=CONTROLLERS,
                      help="only this controller (repeatable; default all)")
    push.add_argument("--run-id", type=positive_int,
                      help="the daemon's run id (default: read from its status message)")
    push.add_argument("--key-file", type=existing_file,
                      help="HMAC-SHA256 key to sign the updates with (the daemon's lcm.auth_key_file)")


def phase_code(name: str) -> int:
    return int(getattr(lcm_io.message_types()["controller_status_t"], f"PHASE_{name}"))


def controller_code(name: str) -> int:
    return int(getattr(lcm_io.message_types()["controller_status_t"], f"CONTROLLER_{name}"))


def make_update(phase: str, controller: str, gains: dict, seq: int, utime=None, run_id: int = 0):
    """The gains_update_t for one phase and controller of a loaded gains dict."""
    g = gains[phase][controller]
    return lcm_io.from_numpy(
        lcm_io.message_types()["gains_update_t"],
        utime=lcm_io.now_utime() if utime is None else utime, seq=seq, run_id=run_id,
        phase=phase_code(phase), controller=controller_code(controller),
        **{k: g[k] for k in GAIN_NAMES})


def fresh_seq() -> int:
    """A request id unlikely to repeat across runs (microseconds of the wall clock), so an
    acknowledgement left over from an earlier push is never taken for ours."""
    return time.time_ns() // 1000


def push(lc, gains: dict, *, channel: str, ack_channel: str, timeout: float = 2.0,
         phases=PHASES, controllers=CONTROLLERS, seq0: int | None = None, out=None,
         run_id: int = 0, key: bytes | None = None) -> int:
    """Publish each update on ``lc`` (an ``lcm.LCM``) and wait for its acknowledgement,
    handling ``lc`` meanwhile (so a stand-in daemon on a memq:// LCM answers in-process).
    Prints one line per update to ``out``; returns the exit status (0, 1, 2)."""
    out = out or sys.stdout
    ack_type = lcm_io.message_types()["gains_ack_t"]
    acks = {}
    bad = [0]

    def on_ack(_channel, data):
        d = lcm_io.safe_decode(ack_type, data)
        if d.ok:
            acks[d.msg.request_seq] = d.msg
        else:
            bad[0] += 1

    sub = lc.subscribe(ack_channel, on_ack)
    seq = fresh_seq() if seq0 is None else int(seq0)
    rejected = sent = 0
    try:
        for ph in phases:
            for ctrl in controllers:
                msg = make_update(ph, ctrl, gains, seq, run_id=run_id)
                lc.publish(channel, lcm_io.signed(msg.encode(), key))
                sent += 1
                deadline = time.monotonic() + timeout
                while seq not in acks:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        break
                    try:
                        lc.handle_timeout(max(1, min(100, int(left * 1000))))
                    except OSError:      # the provider stopped (file:// at its end)
                        break
                ack = acks.pop(seq, None)
                label = f"{ph:<3} {ctrl}"
                if ack is None:
                    print(f"{label}  no acknowledgement on {ack_channel} within {timeout:g} s "
                          f"(is coman_daemon running?)", file=out)
                    if bad[0]:
                        print(f"({bad[0]} malformed message(s) on {ack_channel} ignored)", file=out)
                    return 2
                if ack.accepted:
                    print(f"{label}  accepted", file=out)
                else:
                    rejected += 1
                    print(f"{label}  rejected: {ack.reason or '(no reason given)'}", file=out)
                seq += 1
    finally:
        lc.unsubscribe(sub)
    if bad[0]:
        print(f"({bad[0]} malformed message(s) on {ack_channel} ignored)", file=out)
    print(f"{sent - rejected} of {sent} accepted" if rejected else f"all {sent} accepted", file=out)
    return 1 if rejected else 0


def run(args) -> int:
    if args.gains_action != "push":
        raise ValueError(f"unknown gains action {args.gains_action!r}")   # argparse allows push only
    gains = _core.load_gains(str(args.file))   # validates; ConfigError -> exit 2 in cli
    cfg = lcm_io.load_config(args.config)
    key = lcm_io.read_key(args.key_file) if args.key_file else None
    lc = lcm_io.open_lcm(args.lcm_url or cfg.url)
    run_id = args.run_id
    if run_id is None:
        run_id = lcm_io.discover_run_id(lc, cfg.channel("status"), args.timeout)
        if run_id is None:
            print(f"coman gains push: no controller_status_t on {cfg.channel('status')} within "
                  f"{args.timeout:g} s to learn the daemon's run id (is coman_daemon running? "
                  "or give --run-id)", file=sys.stderr)
            return 2
    return push(lc, gains, channel=cfg.channel("gains"), ack_channel=cfg.channel("gains_ack"),
                timeout=args.timeout, phases=tuple(dict.fromkeys(args.phase or PHASES)),
                controllers=tuple(dict.fromkeys(args.controller or CONTROLLERS)),
                run_id=run_id, key=key)
