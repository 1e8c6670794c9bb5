"""LCM helpers for the tools: the URL and channel names of config/daemon.yaml, decoding
that reports malformed messages instead of raising, numpy conversion, and the names of the
constants in the .lcm files (modes, phases, fault bits).

    cfg = lcm_io.load_config()                  # the installed config/daemon.yaml
    lc = lcm_io.open_lcm(cfg.url)
    def on_status(channel, data):
        d = lcm_io.safe_decode(controller_status_t, data)
        if d.error: ...                          # wrong fingerprint, truncated, trailing bytes
        else: use(d.msg)
    lc.subscribe(cfg.channels["status"], on_status)

The message classes are lcm-gen's, generated at build time into ``coman.msgs``.
"""
from __future__ import annotations

import io
import math
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from . import DRIVES, ConfigError, data_path, lcm_schema

DRIVE_NAMES = DRIVES

# config/daemon.yaml lcm.channels key -> message type carried
CHANNEL_TYPES = {
    "state": "joint_state_t",
    "ft": "force_torque_t",
    "command": "voltage_command_t",
    "status": "controller_status_t",
    "operator": "operator_command_t",
    "reference": "joint_reference_t",
    "gains": "gains_update_t",
    "gains_ack": "gains_ack_t",
    "robot_sensors": "joint_state_t",
    "robot_ft": "force_torque_t",
    "robot_command": "voltage_command_t",
    "walk": "walk_state_t",
}


def default_daemon_config() -> Path:
    return data_path("config", "daemon.yaml")


@dataclass(frozen=True)
class LcmConfig:
    url: str
    channels: dict = field(default_factory=dict)   # key (state, status, ...) -> channel name
    status_rate_hz: float = 50.0
    path: Path | None = None

    def channel(self, key: str) -> str:
        try:
            return self.channels[key]
        except KeyError:
            raise ConfigError(f"{self.path}: lcm.channels.{key} is missing") from None

    def type_of(self, key: str):
        """The message class of a channel key (lcm.channels.<key>)."""
        return message_types()[CHANNEL_TYPES[key]]

    def channel_types(self) -> dict:
        """channel name -> message class, for every configured channel."""
        return {name: self.type_of(key) for key, name in self.channels.items() if key in CHANNEL_TYPES}


def load_config(path=None) -> LcmConfig:
    """The ``lcm`` section of a daemon configuration (default: the installed config/daemon.yaml)."""
    import yaml

    p = Path(path) if path else default_daemon_config()
    try:
        doc = yaml.safe_load(p.read_text(encoding="utf-8"))
    except OSError as e:
        raise ConfigError(f"{p}: cannot read: {e.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a text (UTF-8 YAML) daemon configuration") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"{p}: not valid YAML: {e}") from None
    sec = (doc or {}).get("lcm") if isinstance(doc, dict) else None
    if not isinstance(sec, dict):
        raise ConfigError(f"{p}: lcm: missing or not a mapping")
    url = sec.get("url")
    if not isinstance(url, str) or not url:
        raise ConfigError(f"{p}: lcm.url: missing or not a string")
    ch = sec.get("channels")
    if not isinstance(ch, dict) or not ch:
        raise ConfigError(f"{p}: lcm.channels: missing or not a mapping")
    channels = {}
    for k, v in ch.items():
        if not isinstance(v, str) or not v:
            raise ConfigError(f"{p}: lcm.channels.{k}: not a channel name")
        same = [o for o, c in channels.items() if c == v]
        if same:     # the daemon refuses it too: one channel would carry two message types
            raise ConfigError(f"{p}: lcm.channels.{k}: same channel {v!r} as "
                              f"lcm.channels.{same[0]} (every channel needs its own name)")
        channels[str(k)] = v
    for k in ("state", "status", "gains", "gains_ack"):
        if k not in channels:
            raise ConfigError(f"{p}: lcm.channels.{k} is missing")
    rate = sec.get("status_rate_hz", 50.0)
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not rate > 0:
        raise ConfigError(f"{p}: lcm.status_rate_hz: must be a positive number")
    return LcmConfig(url=url, channels=channels, status_rate_hz=float(rate), path=p)


def open_lcm(url: str):
    """An ``lcm.LCM`` on ``url`` (udpm://..., memq://, file://...?mode=r)."""
    import lcm

    try:
        return lcm.LCM(url)
    except (RuntimeError, OSError, ValueError) as e:
        raise ConfigError(f"cannot open LCM at {url!r}: {e}") from None


def now_utime() -> int:
    """Microseconds of the monotonic clock (the utime convention of msgs/*.lcm)."""
    return time.monotonic_ns() // 1000


# ------------------------------------------------------------------ types and constants

@lru_cache(maxsize=None)
def message_types() -> dict:
    """type name -> generated class, for every type in coman.msgs."""
    from . import msgs
    return {name: getattr(msgs, name) for name in msgs.__all__}


@lru_cache(maxsize=None)
def _by_fingerprint() -> dict:
    return {cls._get_packed_fingerprint(): cls for cls in message_types().values()}


def fingerprint(msg_type) -> int:
    """The 64-bit LCM fingerprint of a generated class (unsigned)."""
    return int.from_bytes(msg_type._get_packed_fingerprint(), "big")


def type_of_data(data):
    """The coman.msgs class whose fingerprint starts ``data``, or None."""
    return _by_fingerprint().get(bytes(data[:8])) if len(data) >= 8 else None


@lru_cache(maxsize=None)
def schema() -> dict:
    """type name -> lcm_schema.Struct (field types, array lengths, constants)."""
    return lcm_schema.load()


def constant_names(msg_type, prefix: str) -> dict:
    """value -> name of the constants NAME = value declared in the type's .lcm file whose
    names start with ``prefix`` (prefix removed): constant_names(controller_status_t,
    "PHASE_") == {0: "DS", 1: "LSS", 2: "RSS"}."""
    out = {}
    for k, v in vars(msg_type).items():
        if k.startswith(prefix) and isinstance(v, int) and not isinstance(v, bool):
            out.setdefault(v, k[len(prefix):])
    return out


def name_of(msg_type, prefix: str, value: int) -> str:
    """The constant's name for ``value`` ("HOLD"), or "?<value>" when none matches."""
    return constant_names(msg_type, prefix).get(value, f"?{value}")


def flag_names(value: int, msg_type=None, prefix: str = "FAULT_") -> list:
    """Names of the bits set in ``value`` (bit constants with ``prefix``; default the
    controller_status_t FAULT_* bits); a bit without a name shows as hex."""
    if msg_type is None:
        msg_type = message_types()["controller_status_t"]
    bits = {v: n for v, n in constant_names(msg_type, prefix).items() if v > 0 and v & (v - 1) == 0}
    value = int(value) & 0xFFFFFFFFFFFFFFFF
    out, b = [], 1
    while value:
        if value & b:
            out.append(bits.get(b, f"0x{b:x}"))
            value &= ~b
        b <<= 1
    return out


def mask_names(mask: int, names=DRIVE_NAMES) -> list:
    """The drives whose bit is set in a per-drive mask (bit i = drive i, drive order)."""
    mask = int(mask) & ((1 << len(names)) - 1) if names else 0
    return [n for i, n in enumerate(names) if mask >> i & 1]


# ------------------------------------------------------------------ decoding

@dataclass
class Decoded:
    """A decoding outcome: ``msg`` (None on failure) and ``error`` (None on success)."""
    msg: object = None
    error: str | None = None
    type: object = None

    @property
    def ok(self) -> bool:
        return self.error is None

    def __bool__(self) -> bool:
        return self.error is None


def _nonfinite_field(msg):
    for name in msg.__slots__:
        v = getattr(msg, name)
        vals = v if isinstance(v, (list, tuple)) else (v,)
        for x in vals:
            if isinstance(x, float) and not math.isfinite(x):
                return name
    return None


def safe_decode(msg_type, data, *, strict: bool = True, finite: bool = False) -> Decoded:
    """Decode ``data`` as ``msg_type`` without raising.  Errors: not bytes, too short for
    a fingerprint, wrong fingerprint (names the type it is, when it is one of ours),
    truncated or malformed body, and with ``strict`` bytes left over after the message
    (the daemon rejects wrong-length messages too); with ``finite``, a NaN or infinity."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        return Decoded(error=f"not bytes but {type(data).__name__}", type=msg_type)
    data = bytes(data)
    fp = msg_type._get_packed_fingerprint()
    if len(data) < 8:
        return Decoded(error=f"{len(data)} bytes, too short for an LCM fingerprint", type=msg_type)
    if data[:8] != fp:
        other = _by_fingerprint().get(data[:8])
        what = f" (a {other.__name__})" if other is not None else ""
        return Decoded(error=f"wrong fingerprint {data[:8].hex()}{what}, expected "
                             f"{fp.hex()} ({msg_type.__name__})", type=msg_type)
    buf = io.BytesIO(data)
    try:
        msg = msg_type.decode(buf)
    except Exception as e:  # struct.error, ValueError, UnicodeDecodeError, MemoryError, ...
        return Decoded(error=f"malformed {msg_type.__name__} ({len(data)} bytes): "
                             f"{type(e).__name__}: {e}", type=msg_type)
    # lcm-gen's decoder reads strings short without complaint (a truncated final string
    # decodes) and accepts booleans other than 0/1: the message must encode back to the
    # bytes it came from.
    used = buf.tell()
    try:
        again = msg.encode()
    except Exception as e:
        return Decoded(error=f"malformed {msg_type.__name__} ({len(data)} bytes): "
                             f"does not re-encode: {type(e).__name__}: {e}", type=msg_type)
    if again != data[:used]:
        return Decoded(error=f"malformed {msg_type.__name__} ({len(data)} bytes): truncated "
                             f"string, invalid UTF-8 or non-0/1 boolean", type=msg_type)
    left = len(data) - used
    if strict and left:
        return Decoded(error=f"{left} bytes after the end of the {msg_type.__name__}", type=msg_type)
    if finite:
        bad = _nonfinite_field(msg)
        if bad:
            return Decoded(error=f"non-finite value in {msg_type.__name__}.{bad}", type=msg_type)
    return Decoded(msg=msg, type=msg_type)


def decode_any(data, **kw) -> Decoded:
    """Decode a message of any coman.msgs type, chosen by its fingerprint."""
    cls = type_of_data(data) if isinstance(data, (bytes, bytearray, memoryview)) else None
    if cls is None:
        head = bytes(data[:8]).hex() if isinstance(data, (bytes, bytearray, memoryview)) else "?"
        return Decoded(error=f"unknown fingerprint {head}")
    return safe_decode(cls, data, **kw)


# ------------------------------------------------------------------ numpy

_DTYPES = {"int8_t": np.int8, "int16_t": np.int16, "int32_t": np.int32, "int64_t": np.int64,
           "byte": np.uint8, "float": np.float32, "double": np.float64, "boolean": np.bool_}


def to_numpy(msg) -> dict:
    """field -> value: numeric and boolean arrays as numpy arrays of the field's type
    (int8 -> int8, double -> float64, boolean -> bool, ...), string arrays as lists,
    scalars as Python numbers."""
    st = schema()[type(msg).__name__]
    out = {}
    for f in st.fields:
        v = getattr(msg, f.name)
        if f.dims and f.type != "string":
            out[f.name] = np.asarray(list(v), dtype=_DTYPES[f.type])
        elif f.dims:
            out[f.name] = [str(s) for s in v]
        else:
            out[f.name] = v
    return out


def _py_scalar(typ, v, where):
    if typ == "string":
        if not isinstance(v, str):
            raise ValueError(f"{where}: expected a string, got {type(v).__name__}")
        return v
    if typ == "boolean":
        return bool(v)
    if typ in ("float", "double"):
        return float(v)
    iv = int(v)
    if iv != v:
        raise ValueError(f"{where}: {v!r} is not an integer")
    lo, hi = lcm_schema.INT_RANGES[typ]
    if not lo <= iv <= hi:
        raise ValueError(f"{where}: {iv} outside the range of {typ} [{lo}, {hi}]")
    return iv


def from_numpy(msg_type, **fields):
    """A message of ``msg_type`` from keyword fields; numpy arrays (or sequences) become
    the lists lcm-gen's encoder wants, numbers are range-checked, variable-length arrays
    set their count field (given counts must agree), fixed-length arrays must have their
    length.  Fields not given keep lcm-gen's defaults (0, "", empty or zero arrays)."""
    st = schema()[msg_type.__name__]
    names = {f.name for f in st.fields}
    unknown = sorted(set(fields) - names)
    if unknown:
        raise ValueError(f"{msg_type.__name__} has no field(s) {', '.join(unknown)}")
    msg = msg_type()
    counts = st.count_fields()
    implied = {}
    for f in st.fields:
        if f.name not in fields or not f.dims:
            continue
        if len(f.dims) != 1:
            raise ValueError(f"{msg_type.__name__}.{f.name}: multi-dimensional arrays not supported")
        v = fields[f.name]
        seq = list(np.asarray(v).tolist()) if f.type != "string" else list(v)
        d = f.dims[0]
        if isinstance(d, int) and len(seq) != d:
            raise ValueError(f"{msg_type.__name__}.{f.name}: {len(seq)} values, expected {d}")
        if isinstance(d, str):
            if implied.setdefault(d, len(seq)) != len(seq):
                raise ValueError(f"{msg_type.__name__}: arrays of length {d} differ in length "
                                 f"({', '.join(counts[d])})")
        setattr(msg, f.name, [_py_scalar(f.type, x, f"{msg_type.__name__}.{f.name}") for x in seq])
    for f in st.fields:
        if f.name in fields and not f.dims:
            val = fields[f.name]
            if isinstance(val, np.generic):
                val = val.item()
            setattr(msg, f.name, _py_scalar(f.type, val, f"{msg_type.__name__}.{f.name}"))
    for d, n in implied.items():
        if d in fields and getattr(msg, d) != n:
            raise ValueError(f"{msg_type.__name__}.{d} = {getattr(msg, d)} but the arrays have {n}")
        _py_scalar(st.field(d).type, n, f"{msg_type.__name__}.{d}")
        setattr(msg, d, n)
    return msg


def joint_state(q, qdot, theta, theta_dot, tau=None, *, utime=None, seq=0, names=DRIVE_NAMES,
                stiffness=None):
    """A joint_state_t from arrays in the drive order; ``tau`` defaults to
    stiffness * (theta - q) when ``stiffness`` is given, else zeros."""
    q = np.asarray(q, dtype=float)
    if tau is None:
        tau = (np.asarray(stiffness, dtype=float) * (np.asarray(theta, float) - q)
               if stiffness is not None else np.zeros_like(q))
    return from_numpy(message_types()["joint_state_t"],
                      utime=now_utime() if utime is None else utime, seq=seq,
                      joint_name=list(names), q=q, qdot=qdot, theta=theta,
                      theta_dot=theta_dot, tau=tau)


def joint_state_arrays(msg) -> dict:
    """q, qdot, theta, theta_dot, tau as float64 arrays, and joint_name."""
    d = to_numpy(msg)
    return {k: d[k] for k in ("joint_name", "q", "qdot", "theta", "theta_dot", "tau")}


# --- Commands only from where they belong (docs/daemon.md) ------------------------------

def read_key(path) -> bytes:
    """An HMAC key file's bytes (the daemon's lcm.auth_key_file); InputError when too short."""
    from .errors import InputError
    key = Path(path).read_bytes()
    if len(key) < 16:
        raise InputError(f"{path}: {len(key)} bytes, expected a key of at least 16")
    return key


def signed(data: bytes, key: bytes | None) -> bytes:
    """An encoded command with its trailing 32-byte mac set: HMAC-SHA256 over the message
    with the mac zeroed (unchanged without a key: the mac stays zero)."""
    if not key:
        return data
    import hashlib
    import hmac
    body = bytes(data[:-32]) + bytes(32)
    return bytes(data[:-32]) + hmac.new(key, body, hashlib.sha256).digest()


def discover_run_id(lc, status_channel: str, timeout: float):
    """The run id of the daemon publishing controller_status_t on ``status_channel`` (None when
    no status arrives within ``timeout`` seconds)."""
    import time
    st = message_types()["controller_status_t"]
    found = []

    def on_status(_ch, data):
        d = safe_decode(st, data)
        if d.ok and d.msg.run_id:
            found.append(d.msg.run_id)

    sub = lc.subscribe(status_channel, on_status)
    deadline = time.monotonic() + timeout
    try:
        while not found and time.monotonic() < deadline:
            lc.handle_timeout(max(1, int(min(100, 1000 * (deadline - time.monotonic())))))
    finally:
        lc.unsubscribe(sub)
    return found[0] if found else None
