"""Reading coman_daemon's LCM event logs into numpy arrays (the analysis works from logs
only).  Bad logs (missing, not an LCM log, truncated, wrong channels, undecodable
messages) raise LogError with the file and what is wrong.  gzip- and xz-compressed logs
(`coman experiment --logs compressed`) are read the same way, recognised by their magic
bytes whatever their name.  The ticks missing from a log (sequence gaps in the per-tick
records) are counted and located in RunLog.gaps."""
from __future__ import annotations

import gzip
import lzma
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SYNC = 0xEDA1DA01
REQUIRED = ("COMAN_STATE", "COMAN_VOLTAGE", "COMAN_WALK")
# The per-tick records whose sequence numbers must run without gaps (one each per tick).
TICK_CHANNELS = {"COMAN_STATE": "state_seq", "COMAN_VOLTAGE": "volt_seq", "COMAN_WALK": "walk_seq"}
COMPRESSION = {b"\x1f\x8b": ("gzip", gzip.decompress, (OSError, EOFError, zlib.error)),
               b"\xfd7zXZ\x00": ("xz", lzma.decompress, (lzma.LZMAError, EOFError))}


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
    gaps: dict = field(default_factory=dict)     # ticks missing from the log (tick_gaps)
    truncated_tail_bytes: int = 0                # > 0: the log ends in an incomplete event
                                                 # (its writer was killed); read up to it


def _first_index(a: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Index of the first occurrence in ``a`` of each of ``values`` (all present in ``a``).
    A non-increasing ``a`` (repeated or out-of-order seqs) is searched through a stable sort."""
    if np.all(np.diff(a) > 0):
        return np.searchsorted(a, values)
    order = np.argsort(a, kind="stable")
    return order[np.searchsorted(a[order], values)]


def tick_gaps(d: dict, max_ranges: int = 1000) -> dict:
    """The ticks missing from a log read by `_core.read_daemon_log`: between the first and
    the last tick seen, every tick whose state, command or walk record is absent.
    missing_ticks counts them; per_channel counts each channel's; ranges are [first, last]
    seq of each run of missing ticks (at most max_ranges, in order); after_s the daemon
    time (s, utime of COMAN_STATE) of the tick before each range."""
    seqs = {ch: np.unique(d[k]) for ch, k in TICK_CHANNELS.items() if len(d[k])}
    if not seqs:
        return {"missing_ticks": 0, "expected_ticks": 0, "per_channel": {}, "ranges": [], "after_s": []}
    lo = min(int(s[0]) for s in seqs.values())
    hi = max(int(s[-1]) for s in seqs.values())
    expected = np.arange(lo, hi + 1)
    per = {ch: int(len(expected) - len(s)) for ch, s in seqs.items()}
    present = expected.copy()
    for s in seqs.values():
        present = np.intersect1d(present, s, assume_unique=True)
    missing = np.setdiff1d(expected, present, assume_unique=True)
    ranges = []
    if missing.size:
        breaks = np.nonzero(np.diff(missing) != 1)[0]
        starts = np.r_[missing[0], missing[breaks + 1]]
        ends = np.r_[missing[breaks], missing[-1]]
        ranges = [[int(a), int(b)] for a, b in zip(starts[:max_ranges], ends[:max_ranges])]
    state_seq, state_t = d["state_seq"], 1e-6 * d["state_utime"].astype(float)
    after = []
    for a, _ in ranges:
        i = np.nonzero(state_seq == a - 1)[0]
        after.append(float(state_t[i[0]]) if i.size else None)
    return {"missing_ticks": int(missing.size), "expected_ticks": int(len(expected)),
            "per_channel": per, "ranges": ranges, "after_s": after}


def _read_raw(p: Path) -> dict:
    from . import _core
    with open(p, "rb") as f:
        head = f.read(6)
    for magic, (name, decompress, errors) in COMPRESSION.items():
        if head.startswith(magic):
            try:
                data = decompress(p.read_bytes())
            except errors as e:
                raise LogError(f"{p}: not a valid {name}-compressed log ({e})") from None
            return _core.read_daemon_log_bytes(data, str(p))
    return _core.read_daemon_log(str(p))


def read(path, required=REQUIRED) -> RunLog:
    """Reads a daemon log, plain or compressed (parsing and decoding in C++:
    `coman._core.read_daemon_log`)."""
    from .msgs import controller_status_t
    p = Path(path)
    if not p.is_file():
        raise LogError(f"{p}: no such log file")
    try:
        d = _read_raw(p)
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
        status=[controller_status_t.decode(b) for b in d["status_raw"]], channels=counts,
        gaps=tick_gaps(d), truncated_tail_bytes=int(d.get("truncated_tail_bytes", 0)))
