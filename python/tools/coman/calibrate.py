"""Calibration values for robot_hal.calibration (docs/bringup.md).  With the robot held still
in a known posture (--home, default the zero posture: upright, legs straight) and its feet
unloaded, `coman calibrate` averages the daemon's published state and foot wrenches over
--seconds and prints the robot_hal block that makes them read the posture and zero wrenches:

    link_offset  = current link_offset  + mean(q)     - home
    motor_offset = current motor_offset + mean(theta) - home   (springs unloaded: theta = q)
    ft_bias_*    = current ft_bias_*    + mean(wrench)

The daemon publishes calibrated readings (raw - current values, cpp/hal calibration.hpp), so
the current values of --config are added back: running it again after pasting the block
prints the same values.  The spread (standard deviation) per drive is printed beside them; a
spread far above the encoder resolution means the robot was not still.  Exit status 0, or 2
when no state arrives within the time (no daemon?) or too few samples did."""
from __future__ import annotations

import sys
import time

import numpy as np

from . import lcm_io
from .cli_types import existing_file, positive_float
from .errors import InputError
from .sim_robot import DRIVES, six

HELP = "encoder offsets and FT bias for robot_hal.calibration from the running daemon's readings"


def add_arguments(p):
    p.add_argument("--config", type=existing_file,
                   help="daemon configuration: channels and the calibration now in use (default config/daemon.yaml)")
    p.add_argument("--lcm-url", help="LCM URL (default lcm.url of the configuration)")
    p.add_argument("--seconds", type=positive_float, default=2.0, help="averaging time, s (default 2)")
    p.add_argument("--home", type=six("--home"), default=[0.0] * 6,
                   help="the posture the robot is held in, rad, drive order (default the zero posture)")


def current_calibration(path) -> dict:
    import yaml
    doc = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    cal = ((doc.get("robot_hal") or {}).get("calibration")) or {}
    out = {}
    for k in ("link_offset", "motor_offset", "ft_bias_left", "ft_bias_right"):
        v = cal.get(k, [0.0] * 6)
        if not (isinstance(v, list) and len(v) == 6):
            raise InputError(f"{path}: robot_hal.calibration.{k}: expected a list of 6 numbers")
        out[k] = np.array(v, dtype=float)
    return out


def collect(lc, cfg, seconds: float, min_samples: int = 10, subscribed=None) -> dict:
    """Arrays of the state's q, theta and the feet's wrenches over `seconds` of wall clock
    (`subscribed()`, when given, is called once the subscriptions exist)."""
    from coman.msgs import force_torque_t, joint_state_t
    q, th, fl, fr = [], [], [], []

    def on_state(ch, data):
        d = lcm_io.safe_decode(joint_state_t, data, finite=True)
        if d and len(d.msg.q) == 6:
            q.append(d.msg.q)
            th.append(d.msg.theta)

    def on_ft(ch, data):
        d = lcm_io.safe_decode(force_torque_t, data, finite=True)
        if d:
            fl.append(d.msg.left)
            fr.append(d.msg.right)
    subs = [lc.subscribe(cfg.channel("state"), on_state), lc.subscribe(cfg.channel("ft"), on_ft)]
    if subscribed:
        subscribed()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        lc.handle_timeout(20)
    for s in subs:
        lc.unsubscribe(s)
    if len(q) < min_samples or len(fl) < min_samples:
        raise InputError(f"{cfg.channel('state')}/{cfg.channel('ft')}: {len(q)} states and {len(fl)} wrenches in "
                         f"{seconds:g} s, expected at least {min_samples} (is the daemon running?)")
    return {"q": np.array(q), "theta": np.array(th), "ft_left": np.array(fl), "ft_right": np.array(fr)}


def values(samples: dict, current: dict, home) -> dict:
    home = np.asarray(home, dtype=float)
    return {"link_offset": current["link_offset"] + samples["q"].mean(0) - home,
            "motor_offset": current["motor_offset"] + samples["theta"].mean(0) - home,
            "ft_bias_left": current["ft_bias_left"] + samples["ft_left"].mean(0),
            "ft_bias_right": current["ft_bias_right"] + samples["ft_right"].mean(0)}


def yaml_block(v: dict, samples: dict) -> str:
    def row(a):
        return "[" + ", ".join(f"{x:.6g}" for x in a) + "]"
    spread = {"link_offset": samples["q"].std(0), "motor_offset": samples["theta"].std(0),
              "ft_bias_left": samples["ft_left"].std(0), "ft_bias_right": samples["ft_right"].std(0)}
    lines = ["robot_hal:", "  calibration:                    # coman calibrate, "
             f"{len(samples['q'])} samples; drive order {' '.join(DRIVES)}"]
    for k in ("link_offset", "motor_offset", "ft_bias_left", "ft_bias_right"):
        lines.append(f"    {k}: {row(v[k])}    # spread {row(spread[k])}")
    return "\n".join(lines)


def run(args) -> int:
    cfg = lcm_io.load_config(args.config)
    current = current_calibration(cfg.path)
    lc = lcm_io.open_lcm(args.lcm_url or cfg.url)
    s = collect(lc, cfg, args.seconds)
    print(yaml_block(values(s, current, args.home), s))
    print(f"coman calibrate: paste the block into {cfg.path} (robot_hal:) and restart the daemon", file=sys.stderr)
    return 0
