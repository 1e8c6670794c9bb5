"""Every `--json` of the coman tools is JSON (RFC 8259): no bare NaN or Infinity, which
Python's json module writes by default and strict parsers refuse.  The cheap subcommands
are run and parsed strictly; analyze on a log of a robot standing still, whose X-CoM
"final / travel" ratio is undefined (travel 0)."""
import ast
import json
import subprocess
import sys
from pathlib import Path

import lcm
import numpy as np
import pytest

from coman.msgs import joint_state_t, voltage_command_t, walk_state_t

TOOLS = Path(__file__).resolve().parents[2] / "python" / "tools" / "coman"


def strict(text):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def standing_log(path, n=200):
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for k in range(1, n + 1):
        js = joint_state_t()
        js.utime, js.seq, js.num_joints = 1000 * k, k, 6
        js.joint_name = ["LA", "LK", "LH", "RH", "RK", "RA"]
        js.q = js.qdot = js.theta = js.theta_dot = js.tau = [0.0] * 6
        vc = voltage_command_t()
        vc.utime, vc.seq, vc.num_drives = 1000 * k, k, 6
        vc.volts, vc.saturated, vc.slew_limited = [0.0] * 6, [False] * 6, [False] * 6
        ws = walk_state_t()
        ws.utime, ws.seq, ws.mode = 1000 * k, k, 1           # hold: the CoM does not travel
        ws.com_z = 0.5
        for ch, m in (("COMAN_STATE", js), ("COMAN_VOLTAGE", vc), ("COMAN_WALK", ws)):
            log.write_event(1000 * k, ch, m.encode())
    log.close()
    return path


def run(*args):
    r = subprocess.run([sys.executable, "-m", "coman.cli", *map(str, args)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.mark.parametrize("args", [("model",), ("check",), ("bandwidth",)], ids=lambda a: a[0])
def test_cheap_subcommands_print_strict_json(args):
    assert isinstance(strict(run(*args, "--json")), dict)


def test_trajectory_json_is_strict(tmp_path):
    s = strict(run("trajectory", "--preset", "short", "--json", "--output", tmp_path / "t.csv"))
    assert s["written"]


def test_analyze_json_has_null_for_undefined_ratios(tmp_path):
    path = standing_log(tmp_path / "still.lcmlog")
    out = run("analyze", "--json", path)
    m = strict(out)
    assert m["xcom_error_mm"]["desired_travel_m"] == 0.0
    assert m["xcom_error_mm"]["final_over_travel_pct"] is None   # 0 / 0: undefined, not NaN
    assert "NaN" not in out and "Infinity" not in out


def test_strict_dumps_converts_non_finite_and_numpy():
    from coman import strict_json
    obj = {"a": float("nan"), "b": [float("inf"), -float("inf"), 1.5], "c": np.float64("nan"),
           "d": np.arange(3), "e": np.int64(7), "f": (np.float32(2.5), None), "g": np.array([np.nan, 1.0]),
           "h": np.bool_(True)}
    back = strict(strict_json.dumps(obj))
    assert back == {"a": None, "b": [None, None, 1.5], "c": None, "d": [0, 1, 2], "e": 7,
                    "f": [2.5, None], "g": [None, 1.0], "h": True}
    assert strict_json.dumps(float("nan")) == "null"


def test_every_json_option_prints_through_strict_json():
    """A tool with --json must not call json.dumps itself (it would let NaN through)."""
    offenders = []
    for f in sorted(TOOLS.glob("*.py")):
        src = f.read_text()
        if '"--json"' not in src:
            continue
        for node in ast.walk(ast.parse(src)):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr in ("dumps", "dump")
                    and isinstance(node.func.value, ast.Name) and node.func.value.id == "json"):
                offenders.append(f"{f.name}:{node.lineno}")
    assert not offenders, offenders
