"""Reading coman_daemon's LCM event logs into numpy arrays (the analysis works from logs
only).  Bad logs (missing, not an LCM log, truncated, wrong channels, undecodable
messages) raise LogError with the file and what is wrong."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SYNC = 0xEDA1DA01
REQUIRED = ("COMAN_STATE", "COMAN_VOLTAGE", "COMAN_WALK")


class LogError(ValueError):
    pass


@dataclass
class RunLog:
    path: str
    t: np.ndarray                 # s, from the daemon's utime of COMAN_STATE
    q: np.ndarray                 # (N, 6) link positions
    volts: np.ndarray             # (N, 6)
    saturated: np.ndarray         # (N, 6) bool
    q_d: np.ndarray               # (N, 6)
    phase: np.ndarray             # (N,) int8
    mode: np.ndarray              # (N,) int8
    com_x: np.ndarray
    com_x_d: np.ndarray
    com_z: np.ndarray
    cop_x: np.ndarray
    cop_valid: np.ndarray
    support_sole_x: np.ndarray
    margin: np.ndarray
    jump: np.ndarray
    ft_left: np.ndarray = None    # (N, 6) [fx fy fz tx ty tz], NaN where no FT record
    ft_right: np.ndarray = None
    status: list = field(default_factory=list)   # decoded controller_status_t
    channels: dict = field(default_factory=dict) # channel -> event count


def _first_index(a: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Index of the first occurrence in ``a`` of each of ``values`` (all present in ``a``).
    A non-increasing ``a`` (repeated or out-of-order seqs) is searched through a stable sort."""
    if np.all(np.diff(a) > 0):
        return np.searchsorted(a, values)
    order = np.argsort(a, kind="stable")
    return order[np.searchsorted(a[order], values)]


def read(path, required=REQUIRED) -> RunLog:
    """Reads a daemon log (parsing and decoding in C++: `coman._core.read_daemon_log`)."""
    from . import _core
    from .msgs import controller_status_t
    p = Path(path)
    if not p.is_file():
        raise LogError(f"{p}: no such log file")
    try:
        d = _core.read_daemon_log(str(p))
    except ValueError as e:
        raise LogError(str(e)) from None
    counts = dict(d["channels"])
    missing = [c for c in required if counts.get(c, 0) == 0]
    if missing:
        raise LogError(f"{p}: missing channel(s) {', '.join(missing)} (found: "
                       f"{', '.join(sorted(counts)) or 'none'}); is this a coman_daemon log?")
    # Align by seq (the tick): every tick publishes one of each.
    seqs = np.intersect1d(np.intersect1d(d["state_seq"], d["volt_seq"]), d["walk_seq"])
    if seqs.size == 0:
        raise LogError(f"{p}: no tick has state, command and walk records together")
    s_i, v_i, w_i = (_first_index(d[k], seqs) for k in ("state_seq", "volt_seq", "walk_seq"))
    w = lambda k: d[k][w_i]
    ft_l = np.full((len(seqs), 6), np.nan)
    ft_r = np.full((len(seqs), 6), np.nan)
    if len(d["ft_seq"]):
        pos = np.searchsorted(d["ft_seq"], seqs)
        ok = (pos < len(d["ft_seq"])) & (d["ft_seq"][np.minimum(pos, len(d["ft_seq"]) - 1)] == seqs)
        ft_l[ok], ft_r[ok] = d["ft_left"][pos[ok]], d["ft_right"][pos[ok]]
    return RunLog(
        path=str(p), t=1e-6 * d["state_utime"][s_i].astype(float), q=d["q"][s_i],
        volts=d["volts"][v_i], saturated=d["saturated"][v_i].astype(bool), q_d=w("q_d"),
        phase=w("phase"), mode=w("mode"), com_x=w("com_x"), com_x_d=w("com_x_d"), com_z=w("com_z"),
        cop_x=w("cop_x"), cop_valid=w("cop_valid").astype(bool), support_sole_x=w("support_sole_x"),
        margin=w("margin"), jump=w("jump"), ft_left=ft_l, ft_right=ft_r,
        status=[controller_status_t.decode(b) for b in d["status_raw"]], channels=counts)
