"""The Python LCM types generated at build time (coman.msgs) and coman.lcm_io: round trips,
safe decoding of malformed input, numpy conversion, the daemon.yaml channel table, and the
constant names."""
import struct

import numpy as np
import pytest

import coman
from coman import lcm_io, lcm_schema, spy
from coman.msgs import (controller_status_t, force_torque_t, gains_ack_t, gains_update_t,
                        joint_reference_t, joint_state_t, operator_command_t,
                        voltage_command_t)

ALL = list(lcm_io.message_types().values())   # every type generated from msgs/*.lcm


def test_every_lcm_file_is_generated(repo):
    repo_types = lcm_schema.load(repo / "msgs")
    assert set(repo_types) == set(lcm_io.message_types())
    assert {controller_status_t, force_torque_t, gains_ack_t, gains_update_t, joint_reference_t,
            joint_state_t, operator_command_t, voltage_command_t} <= set(ALL)
    # The .lcm files installed beside the modules are the repo's (the schema in use).
    assert lcm_schema.default_msgs_dir() != repo / "msgs"
    for name, st in lcm_io.schema().items():
        assert st.fields == repo_types[name].fields, name
        assert st.package == "coman"
        # Every generated class has exactly the .lcm fields, utime and a sequence first.
        cls = lcm_io.message_types()[name]
        assert list(cls.__slots__) == [f.name for f in st.fields]
        assert st.fields[0].name == "utime" and st.fields[0].type == "int64_t"
        assert st.fields[1].name in ("seq", "request_seq")


@pytest.mark.parametrize("cls", ALL, ids=lambda c: c.__name__)
def test_round_trip_every_type(cls):
    st = lcm_io.schema()[cls.__name__]
    for seed in (1, 2, 3):
        msg = spy.sample_message(cls, st, seed)
        data = msg.encode()
        assert data[:8] == cls._get_packed_fingerprint()
        d = lcm_io.safe_decode(cls, data)
        assert d.ok, d.error
        assert d.msg.encode() == data
        for f in st.fields:
            a, b = getattr(msg, f.name), getattr(d.msg, f.name)
            assert list(a) == list(b) if f.dims else a == b, f.name
        # Decoded boolean arrays are lists (lcm-gen 1.3.1 gives a one-shot map; fixed up).
        for f in st.fields:
            if f.dims:
                assert isinstance(getattr(d.msg, f.name), (list, tuple)), f.name


def lcm_type_hash(st):
    """The LCM type fingerprint computed from a .lcm definition (the LCM type
    specification's hash: member names, primitive types and array dimensions, in 64-bit
    two's complement arithmetic, then rotated left by one bit; no nested types in msgs/)."""
    mask = (1 << 64) - 1

    def signed(v):
        v &= mask
        return v - (1 << 64) if v >> 63 else v

    def char(v, c):            # one step: shift in a byte (C char: signed)
        c = c - 256 if c > 127 else c
        return signed(((v << 8) ^ (v >> 55)) + c)

    def string(v, text):       # length first, then the bytes
        for c in [len(text), *text.encode()]:
            v = char(v, c)
        return v

    v = 0x12345678
    for f in st.fields:
        v = string(v, f.name)
        v = string(v, f.type)  # every member here is primitive: its type is hashed
        v = char(v, len(f.dims))
        for d in f.dims:       # a fixed size (mode 0) or the name of the count field (1)
            v = char(v, 1 if isinstance(d, str) else 0)
            v = string(v, str(d))
    u = v & mask
    return ((u << 1) & mask) | (u >> 63)


def test_fingerprints_distinct():
    fps = {cls._get_packed_fingerprint() for cls in ALL}
    assert len(fps) == len(ALL)
    # lcm_io.fingerprint is the hash of the type's definition, as it leads every message.
    for name, st in lcm_io.schema().items():
        cls = lcm_io.message_types()[name]
        assert lcm_io.fingerprint(cls) == lcm_type_hash(st), name
        assert struct.unpack(">Q", cls().encode()[:8])[0] == lcm_io.fingerprint(cls), name


def test_constants_from_the_lcm_files():
    assert lcm_io.constant_names(controller_status_t, "PHASE_") == {0: "DS", 1: "LSS", 2: "RSS"}
    assert lcm_io.constant_names(controller_status_t, "CONTROLLER_") == {0: "A", 1: "B", 2: "C"}
    modes = lcm_io.constant_names(operator_command_t, "MODE_")
    assert modes[1] == "HOLD" and modes[6] == "DAMP" and len(modes) == 7
    assert lcm_io.name_of(operator_command_t, "MODE_", 42) == "?42"
    f = controller_status_t
    assert lcm_io.flag_names(0) == []
    assert lcm_io.flag_names(f.FAULT_WATCHDOG | f.FAULT_FALL) == ["WATCHDOG", "FALL"]
    assert lcm_io.flag_names(1 << 20) == ["0x100000"]
    assert lcm_io.mask_names(0b100001) == ["LA", "RA"]
    assert lcm_io.mask_names(-1) == list(lcm_io.DRIVE_NAMES)   # int8 -1: every drive
    # The schema's constants agree with the generated classes.
    for name, st in lcm_io.schema().items():
        cls = lcm_io.message_types()[name]
        for k, (_, v) in st.constants.items():
            assert getattr(cls, k) == v


def _status(seq=1):
    return lcm_io.from_numpy(controller_status_t, utime=123, seq=seq, phase=1, mode=2,
                             fault_flags=controller_status_t.FAULT_ESTOP)


def test_safe_decode_reports_instead_of_raising():
    data = _status().encode()
    assert lcm_io.safe_decode(controller_status_t, data)
    cases = {
        "empty": b"",
        "short": data[:5],
        "truncated": data[:-3],
        "trailing": data + b"\0",
        "garbage": bytes(range(64)),
        "wrong type": gains_ack_t().encode(),
        "not bytes": "abc",
    }
    for what, bad in cases.items():
        d = lcm_io.safe_decode(controller_status_t, bad)
        assert not d and d.msg is None and d.error, what
    assert "gains_ack_t" in lcm_io.safe_decode(controller_status_t, gains_ack_t().encode()).error
    assert "after the end" in lcm_io.safe_decode(controller_status_t, data + b"\0").error
    assert lcm_io.safe_decode(controller_status_t, data + b"\0", strict=False)

    # A truncated final string decodes without complaint in lcm-gen's code; not here.
    ack = gains_ack_t()
    ack.reason = "K_m1 must be positive"
    raw = ack.encode()
    gains_ack_t.decode(raw[:-4])          # lcm-gen: no error
    assert not lcm_io.safe_decode(gains_ack_t, raw[:-4])
    # A count that does not match the data.
    js = lcm_io.joint_state(np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), utime=1)
    raw = bytearray(js.encode())
    raw[8 + 16] = 100                      # num_joints
    assert not lcm_io.safe_decode(joint_state_t, bytes(raw))
    raw[8 + 16] = 0xFF                     # -1
    assert not lcm_io.safe_decode(joint_state_t, bytes(raw))
    # Non-finite values only when asked.
    s = _status()
    s.cop_x = float("nan")
    assert lcm_io.safe_decode(controller_status_t, s.encode())
    assert "cop_x" in lcm_io.safe_decode(controller_status_t, s.encode(), finite=True).error


def test_decode_any_by_fingerprint():
    d = lcm_io.decode_any(_status(7).encode())
    assert d and d.type is controller_status_t and d.msg.seq == 7
    assert "unknown fingerprint" in lcm_io.decode_any(b"\1" * 20).error
    assert lcm_io.type_of_data(gains_update_t().encode()) is gains_update_t


def test_numpy_conversion():
    rng = np.random.default_rng(0)
    q, qd, th, thd = (rng.standard_normal(6) for _ in range(4))
    js = lcm_io.joint_state(q, qd, th, thd, stiffness=np.full(6, 300.0), utime=5, seq=9)
    assert js.num_joints == 6 and list(js.joint_name) == list(lcm_io.DRIVE_NAMES)
    back = lcm_io.joint_state_arrays(joint_state_t.decode(js.encode()))
    np.testing.assert_array_equal(back["q"], q)
    np.testing.assert_array_equal(back["theta_dot"], thd)
    np.testing.assert_allclose(back["tau"], 300.0 * (th - q))
    assert back["q"].dtype == np.float64

    vc = lcm_io.from_numpy(voltage_command_t, volts=np.linspace(-24, 24, 6),
                           saturated=np.array([1, 0, 0, 0, 0, 1], bool),
                           slew_limited=np.zeros(6, bool), mode=np.int8(3))
    assert vc.num_drives == 6
    d = lcm_io.to_numpy(voltage_command_t.decode(vc.encode()))
    assert d["saturated"].dtype == np.bool_ and d["saturated"].tolist() == [True] + [False] * 4 + [True]
    assert d["volts"][0] == -24.0 and d["mode"] == 3

    ft = lcm_io.from_numpy(force_torque_t, left=np.arange(6.0), right=-np.arange(6.0))
    assert lcm_io.to_numpy(force_torque_t.decode(ft.encode()))["right"][5] == -5.0

    with pytest.raises(ValueError, match="expected 6"):
        lcm_io.from_numpy(force_torque_t, left=np.zeros(5))
    with pytest.raises(ValueError, match="differ in length"):
        lcm_io.from_numpy(voltage_command_t, volts=np.zeros(6), saturated=[True])
    with pytest.raises(ValueError, match="outside the range"):
        lcm_io.from_numpy(controller_status_t, phase=300)
    with pytest.raises(ValueError, match="no field"):
        lcm_io.from_numpy(controller_status_t, phaze=1)
    with pytest.raises(ValueError, match="num_drives"):
        lcm_io.from_numpy(voltage_command_t, num_drives=5, volts=np.zeros(6),
                          saturated=np.zeros(6), slew_limited=np.zeros(6))


def test_daemon_yaml_channels(tmp_path):
    cfg = lcm_io.load_config()
    assert cfg.path == coman.data_path("config", "daemon.yaml")
    assert cfg.url.startswith("udpm://") and "ttl=0" in cfg.url
    assert cfg.channel("status") == "COMAN_STATUS" and cfg.channel("gains_ack") == "COMAN_GAINS_ACK"
    assert cfg.type_of("state") is joint_state_t and cfg.type_of("robot_command") is voltage_command_t
    assert cfg.channel_types()["COMAN_GAINS"] is gains_update_t
    # Every configured channel has a known type.
    assert set(cfg.channels) <= set(lcm_io.CHANNEL_TYPES)

    p = tmp_path / "d.yaml"
    p.write_text("lcm:\n  url: memq://\n  channels: {state: S, status: T, gains: G, gains_ack: A}\n")
    c = lcm_io.load_config(p)
    assert c.url == "memq://" and c.channel("status") == "T" and c.status_rate_hz == 50.0
    for text, key in [("hal: sim\n", "lcm"), ("lcm: {channels: {state: S}}\n", "lcm.url"),
                      ("lcm: {url: x}\n", "lcm.channels"),
                      ("lcm: {url: x, channels: {state: S, status: T, gains: G}}\n", "gains_ack"),
                      ("lcm: {url: x, status_rate_hz: -1, channels: {state: S, status: T, gains: G, gains_ack: A}}\n",
                       "status_rate_hz")]:
        p.write_text(text)
        with pytest.raises(coman.ConfigError, match=key):
            lcm_io.load_config(p)
    with pytest.raises(coman.ConfigError, match="cannot read"):
        lcm_io.load_config(tmp_path / "missing.yaml")


def test_schema_parser_errors():
    with pytest.raises(lcm_schema.SchemaError, match="not primitive"):
        lcm_schema.parse_text("package p; struct a_t { int64_t utime; b_t x; }")
    with pytest.raises(lcm_schema.SchemaError, match="not an integer"):
        lcm_schema.parse_text("package p; struct a_t { double n; double x[n]; }")
    (s,) = lcm_schema.parse_text("""package p; /* c */ struct a_t { int16_t n; // comment
        string names[n]; const double G = 9.81; const int8_t A = -1, B = 0x10; }""")
    assert s.fields[1].dims == ("n",) and s.constants == {"G": ("double", 9.81), "A": ("int8_t", -1),
                                                          "B": ("int8_t", 16)}


def test_java_float_text_parsing():
    # The values coman_lcm_check.jar prints (Double.toHexString) parse exactly.
    for x in (1.2345678901234567e-4, -0.0, 5e-324, 1e308):
        assert spy._norm("double", x.hex(), java=True) == x
    assert spy._norm("float", "0x1.99999ap-4", java=True) == struct.unpack(">f", struct.pack(">f", 0.1))[0]
    assert spy._norm("byte", -1, java=True) == 255
