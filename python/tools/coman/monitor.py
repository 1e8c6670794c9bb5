"""Live view of the daemon's status channel (controller_status_t, lcm.channels.status of
config/daemon.yaml) and optionally its state channel: phase, mode, controller, centre of
pressure, switching margin, saturated drives, loop timing (period, jitter, compute time
p50/p99/max, deadline misses), fault flags by name, and rejected / malformed messages.
Names come from the constants of the .lcm files.  On a terminal the view refreshes in
place; with --plain (or when the output is not a terminal) it prints one line per status
message.  --count N exits 0 after N status messages; --timeout S exits 2 when no status
message arrives for S seconds.  A log replays with --lcm-url 'file://LOG?speed=0' (exit 0 at
its end when it held a status message)."""
from __future__ import annotations

import sys
import time
from collections import deque

import numpy as np

from . import lcm_io
from .cli_types import existing_file, nonnegative_float, positive_float
from .errors import InputError

HELP = "live status of the running daemon (phase, mode, timing, faults) in the terminal"


def add_arguments(p):
    p.add_argument("--config", type=existing_file,
                   help="daemon configuration for the LCM URL and channels (default config/daemon.yaml)")
    p.add_argument("--lcm-url", help="LCM URL (default lcm.url of the configuration)")
    p.add_argument("--state", action="store_true", help="also show the state channel (joint_state_t)")
    p.add_argument("--plain", action="store_true", help="one line per status message, no screen refresh")
    p.add_argument("--count", type=int, metavar="N", help="exit after N status messages")
    p.add_argument("--timeout", type=positive_float, metavar="S",
                   help="exit 2 when no status message arrives for S seconds")
    p.add_argument("--refresh", type=nonnegative_float, default=10.0, metavar="HZ",
                   help="screen refreshes per second at most (default 10; 0: no limit)")


class Monitor:
    """Subscribes to the status (and optionally state) channel of ``lc`` and keeps the
    latest decoded messages; malformed or wrong-type messages are counted, never raised."""

    def __init__(self, lc, status_channel: str, state_channel: str | None = None):
        types = lcm_io.message_types()
        self.lc = lc
        self.status_type = types["controller_status_t"]
        self.state_type = types["joint_state_t"]
        self.command_type = types["operator_command_t"]
        self.status_channel = status_channel
        self.state_channel = state_channel
        self.status = None
        self.state = None
        self.received = {status_channel: 0}
        self.malformed = {status_channel: 0}
        self.last_error = None
        self.new_status = deque()
        self._times = deque(maxlen=101)
        self._subs = [lc.subscribe(status_channel, self._on_status)]
        if state_channel:
            self.received[state_channel] = 0
            self.malformed[state_channel] = 0
            self._subs.append(lc.subscribe(state_channel, self._on_state))

    def close(self):
        for s in self._subs:
            self.lc.unsubscribe(s)
        self._subs = []

    def _bad(self, channel, err):
        self.malformed[channel] += 1
        self.last_error = f"{channel}: {err}"

    def _on_status(self, channel, data):
        d = lcm_io.safe_decode(self.status_type, data)
        if not d.ok:
            self._bad(channel, d.error)
            return
        self.received[channel] += 1
        self.status = d.msg
        self._times.append(time.monotonic())
        self.new_status.append(d.msg)

    def _on_state(self, channel, data):
        d = lcm_io.safe_decode(self.state_type, data)
        if not d.ok:
            self._bad(channel, d.error)
            return
        self.received[channel] += 1
        self.state = d.msg

    def rate_hz(self) -> float:
        t = self._times
        return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else 0.0

    # -- formatting ------------------------------------------------------------------

    def names(self, s) -> dict:
        st, cmd = self.status_type, self.command_type
        return {
            "phase": lcm_io.name_of(st, "PHASE_", s.phase),
            "mode": lcm_io.name_of(cmd, "MODE_", s.mode),
            "controller": lcm_io.name_of(st, "CONTROLLER_", s.controller),
            "faults": lcm_io.flag_names(s.fault_flags, st, "FAULT_"),
            "saturated": lcm_io.mask_names(s.saturated_mask),
            "log": lcm_io.name_of(st, "LOG_", s.log_state),
            "hal": lcm_io.name_of(st, "HAL_", s.hal_state),
            "driver": lcm_io.flag_names(s.driver_faults, st, "DRIVER_"),
        }

    def plain_line(self, s) -> str:
        n = self.names(s)
        malformed = sum(self.malformed.values())
        return (f"seq={s.seq} t={s.utime / 1e6:.6f} phase={n['phase']} mode={n['mode']} "
                f"ctrl={n['controller']} tracking={'on' if s.tracking else 'off'} "
                f"cop={s.cop_x:+.4f}{'' if s.cop_valid else '(invalid)'} "
                f"margin={s.switching_margin:+.4g} switches={s.switch_count} "
                f"sat={'|'.join(n['saturated']) or '-'} "
                f"period={s.period_p50_us:.1f}/{s.period_p99_us:.1f}/{s.period_max_us:.1f}us "
                f"jitter_p99={s.jitter_p99_us:.1f}us "
                f"compute={s.compute_p50_us:.1f}/{s.compute_p99_us:.1f}/{s.compute_max_us:.1f}us "
                f"misses={s.deadline_misses}/{s.ticks} "
                f"faults={'|'.join(n['faults']) or '-'} rejected={s.rejected_messages} "
                f"gaps={s.sensor_gaps} malformed={malformed} records_dropped={s.dropped_records} "
                f"log={n['log']} log_events={s.log_events} log_bytes={s.log_bytes} "
                f"log_dropped={s.log_events_dropped} log_unwritten={s.log_events_unwritten} "
                f"hal={n['hal']} driver={'|'.join(n['driver']) or '-'}"
                + (f" state_seq={self.state.seq}" if self.state is not None else ""))

    def screen(self, url: str = "", color: bool = True) -> list:
        def hi(text, code):
            return f"\x1b[{code}m{text}\x1b[0m" if color else text

        head = f"COMAN monitor  {url}  {self.status_channel}" + (
            f" + {self.state_channel}" if self.state_channel else "") + "   (Ctrl-C quits)"
        s = self.status
        lines = [hi(head, "1")]
        if s is None:
            lines.append("waiting for status ...")
        else:
            n = self.names(s)
            sat = " ".join(hi(d, "7") if d in n["saturated"] else d for d in lcm_io.DRIVE_NAMES)
            margin_ok = s.switching_margin >= 0
            lines += [
                f"status     seq {s.seq}   t {s.utime / 1e6:.6f} s   {self.rate_hz():.1f} Hz   "
                f"received {self.received[self.status_channel]}",
                f"phase      {hi(n['phase'], '1'):<5}   mode {hi(n['mode'], '1')}   "
                f"controller {n['controller']} (tracking {'on' if s.tracking else 'off'})",
                f"CoP        x {s.cop_x:+.4f} m {'(valid)' if s.cop_valid else hi('(invalid)', '33')}   "
                f"switching margin {hi(f'{s.switching_margin:+.4g}', '32' if margin_ok else '31')}   "
                f"switches {s.switch_count} (last |dV| {s.last_switch_voltage_jump:.2f} V)",
                f"saturated  {sat}" + ("" if n["saturated"] else "   (none)"),
                f"period     p50 {s.period_p50_us:8.1f}  p99 {s.period_p99_us:8.1f}  "
                f"max {s.period_max_us:8.1f} us   jitter p99 {s.jitter_p99_us:.1f} us",
                f"compute    p50 {s.compute_p50_us:8.1f}  p99 {s.compute_p99_us:8.1f}  "
                f"max {s.compute_max_us:8.1f} us   deadline misses "
                + hi(str(s.deadline_misses), "31" if s.deadline_misses else "0") + f" / {s.ticks} ticks",
                "faults     " + (hi(" ".join(n["faults"]), "31") if n["faults"] else "none"),
                f"rejected   by daemon {s.rejected_messages}   sensor gaps {s.sensor_gaps}   "
                f"malformed here " + ", ".join(f"{c} {k}" for c, k in self.malformed.items()),
                # The daemon's record: anything lost or not written is red.
                "record     loop records dropped "
                + hi(str(s.dropped_records), "31" if s.dropped_records else "0")
                + "   log " + hi(n["log"], "0" if n["log"] in ("WRITING", "OFF") else "31")
                + f" {s.log_events} events {s.log_bytes / 1e6:.1f} MB   dropped "
                + hi(str(s.log_events_dropped), "31" if s.log_events_dropped else "0")
                + "   not written " + hi(str(s.log_events_unwritten), "31" if s.log_events_unwritten else "0"),
            ]
        if self.state_channel:
            js = self.state
            if js is None:
                lines.append("state      waiting ...")
            else:
                q = np.degrees(np.asarray(js.q, dtype=float))
                names = list(js.joint_name) or list(lcm_io.DRIVE_NAMES)
                lines.append(f"state      seq {js.seq}   q [deg] " + "  ".join(
                    f"{nm} {v:+7.2f}" for nm, v in zip(names, q)))
        if self.last_error:
            lines.append(hi(f"last malformed: {self.last_error}", "33"))
        return lines


def monitor(lc, status_channel: str, state_channel: str | None = None, *, count=None,
            timeout=None, plain=True, out=None, url: str = "", refresh_hz: float = 10.0,
            mon: Monitor | None = None) -> int:
    """Run the view on ``lc`` until ``count`` status messages (exit 0), ``timeout`` seconds
    without one (exit 2) or Ctrl-C (exit 0).  Pass ``mon`` to reuse a Monitor that is
    already subscribed (messages published after its creation are seen)."""
    out = out or sys.stdout
    own = mon is None
    mon = mon or Monitor(lc, status_channel, state_channel)
    tty = not plain
    shown = 0
    drawn = 0
    last_draw = 0.0
    last = time.monotonic()
    period = 1.0 / refresh_hz if refresh_hz > 0 else 0.0

    def draw():
        nonlocal drawn, last_draw
        lines = mon.screen(url, color=True)
        up = f"\x1b[{drawn}F" if drawn else ""
        out.write(up + "\x1b[J" + "\n".join(lines) + "\n")
        out.flush()
        drawn = len(lines)
        last_draw = time.monotonic()

    try:
        if tty:
            out.write("\x1b[?25l")
            draw()
        while count is None or shown < count:
            wait = 0.1
            if timeout is not None:
                wait = min(wait, max(0.0, last + timeout - time.monotonic()))
            try:
                lc.handle_timeout(max(1, int(wait * 1000)))
            except OSError:
                # The provider stopped: the end of a file:// log, or a closed socket.
                if tty:
                    draw()
                if shown:
                    return 0
                print(f"coman monitor: LCM input ended with no status on {status_channel}",
                      file=sys.stderr)
                return 2
            now = time.monotonic()
            if mon.new_status:
                last = now
                while mon.new_status and (count is None or shown < count):
                    s = mon.new_status.popleft()
                    shown += 1
                    if not tty:
                        print(mon.plain_line(s), file=out, flush=True)
                if tty and (now - last_draw >= period or (count is not None and shown >= count)):
                    draw()
            elif timeout is not None and now - last >= timeout:
                if tty:
                    draw()
                print(f"coman monitor: no status on {status_channel} for {timeout:g} s",
                      file=sys.stderr)
                return 2
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        if tty:
            out.write("\x1b[?25h")
            out.flush()
        if own:
            mon.close()


def run(args) -> int:
    if args.count is not None and args.count < 1:
        raise InputError("--count must be at least 1")
    cfg = lcm_io.load_config(args.config)
    url = args.lcm_url or cfg.url
    lc = lcm_io.open_lcm(url)
    plain = args.plain or not sys.stdout.isatty()
    return monitor(lc, cfg.channel("status"), cfg.channel("state") if args.state else None,
                   count=args.count, timeout=args.timeout, plain=plain, url=url,
                   refresh_hz=args.refresh)
