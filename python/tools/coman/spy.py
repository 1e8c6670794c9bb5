"""lcm-spy with every COMAN message type decoded.  Starts Debian's lcm-spy (lcm.spy.Spy
from /usr/share/java/lcm.jar) with CLASSPATH = lcm.jar + coman_msgs.jar (the Java classes
generated from msgs/*.lcm at build time, installed in coman/share/) and --lcm-url from
config/daemon.yaml (lcm.url) unless given.

--check runs headless (no display): lcm-spy's own type discovery
(lcm.util.ClassDiscoverer over that CLASSPATH, and lcm.spy.LCMTypeDatabase, through the
small Java tool coman_lcm_check.jar built beside the jar) must find every type with the
fingerprint of the Python type, and a message of every type encoded by Python must decode
in Java, looked up by fingerprint as lcm-spy does, to the same field values.  Exit status
0 when every type passes, 1 when one does not, 2 when Java or the jars are missing."""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import struct
import subprocess
import sys
from pathlib import Path

from . import ConfigError, lcm_io, lcm_schema
from .cli_types import existing_file

HELP = "lcm-spy with the COMAN types on its class path (--check: verify them headless)"

DEBIAN_LCM_SPY = "/usr/bin/lcm-spy"
DEFAULT_LCM_JAR = "/usr/share/java/lcm.jar"
JCHART2D_JAR = "/usr/share/java/jchart2d.jar"   # lcm-spy's plots (Debian libjchart2d-java)


def add_arguments(p):
    p.add_argument("--config", type=existing_file, help="daemon configuration for the LCM URL (default config/daemon.yaml)")
    p.add_argument("--lcm-url", help="LCM URL (default lcm.url of the configuration)")
    p.add_argument("--check", action="store_true",
                   help="verify headless that lcm-spy decodes every type; no window")
    p.add_argument("--print-env", action="store_true",
                   help="print the CLASSPATH and command line instead of starting lcm-spy")
    p.add_argument("spy_args", nargs=argparse.REMAINDER,
                   help="further lcm-spy arguments (after --)")


# ------------------------------------------------------------------ where things are

def share_dir() -> Path:
    return Path(__file__).resolve().parent / "share"


def _jar(env_var: str, name: str) -> Path:
    p = Path(os.environ.get(env_var) or share_dir() / name)
    if not p.is_file():
        raise ConfigError(f"{p} not found (built by scripts/setup into the coman package; "
                          f"or set {env_var})")
    return p


def msgs_jar() -> Path:
    """coman_msgs.jar: $COMAN_MSGS_JAR, else the one installed in coman/share/."""
    return _jar("COMAN_MSGS_JAR", "coman_msgs.jar")


def check_jar() -> Path:
    return _jar("COMAN_LCM_CHECK_JAR", "coman_lcm_check.jar")


def lcm_jar() -> Path:
    p = Path(os.environ.get("LCM_JAR") or DEFAULT_LCM_JAR)
    if not p.is_file():
        raise ConfigError(f"{p} not found (Debian: apt-get install liblcm-java; or set LCM_JAR)")
    return p


def spy_classpath() -> list:
    """lcm.jar and coman_msgs.jar (and jchart2d.jar for lcm-spy's plots when installed)."""
    cp = [lcm_jar(), msgs_jar()]
    if Path(JCHART2D_JAR).is_file():
        cp.append(Path(JCHART2D_JAR))
    return [str(p) for p in cp]


def spy_env(base=None) -> dict:
    """The environment lcm-spy needs: CLASSPATH (lcm-spy's type discovery reads the
    CLASSPATH variable, not only -cp), and JDK_JAVA_OPTIONS with
    -XX:+IgnoreUnrecognizedVMOptions: Debian 12's /usr/bin/lcm-spy passes -Xincgc, which
    Java 9 and later refuse ("Unrecognized option: -Xincgc")."""
    env = dict(os.environ if base is None else base)
    env["CLASSPATH"] = os.pathsep.join(spy_classpath())
    opts = env.get("JDK_JAVA_OPTIONS", "")
    if "IgnoreUnrecognizedVMOptions" not in opts:
        env["JDK_JAVA_OPTIONS"] = ("-XX:+IgnoreUnrecognizedVMOptions " + opts).strip()
    return env


def spy_command(url: str, extra=()) -> list:
    prog = os.environ.get("COMAN_LCM_SPY") or DEBIAN_LCM_SPY
    if not Path(prog).is_file():
        raise ConfigError(f"{prog} not found (Debian: apt-get install liblcm-java liblcm-bin)")
    # One word per option: Debian's wrapper passes its arguments on unquoted ($*).
    return [prog, f"--lcm-url={url}", *extra]


# ------------------------------------------------------------------ samples

def sample_value(typ: str, seed: int):
    """A deterministic value of an LCM primitive type, exercising signs and widths."""
    if typ == "boolean":
        return seed % 2 == 1
    if typ in lcm_schema.INT_RANGES:
        lo, hi = lcm_schema.INT_RANGES[typ]
        span = hi - lo + 1
        return lo + (seed * 0x9E3779B97F4A7C15 + 0x7F4A7C15) % span
    if typ == "double":
        return (-1) ** seed * (seed + 1) * 1.2345678901234567 * 10.0 ** (seed % 9 - 4)
    if typ == "float":
        return (-1) ** seed * (seed + 1) * 0.375     # exact in float32
    if typ == "string":
        # ASCII: lcm-gen 1.3.1's Java reads strings byte by byte as Latin-1 (check() notes
        # what it does with UTF-8); quotes and backslashes exercise the JSON escaping.
        return "" if seed % 5 == 0 else f"f{seed} \"q\" \\ /x"
    raise ValueError(f"unknown LCM type {typ}")


def sample_message(cls, st: lcm_schema.Struct, seed: int = 1):
    """A message of ``cls`` with every field set (variable arrays of 2..5 elements)."""
    counts = st.count_fields()
    lengths = {c: 2 + (seed + i) % 4 for i, c in enumerate(sorted(counts))}
    msg = cls()
    for k, f in enumerate(st.fields):
        s = seed * 1000 + k * 37
        if f.name in counts:
            setattr(msg, f.name, lengths[f.name])
        elif not f.dims:
            setattr(msg, f.name, sample_value(f.type, s))
        elif len(f.dims) == 1:
            d = f.dims[0]
            n = d if isinstance(d, int) else lengths[d]
            setattr(msg, f.name, [sample_value(f.type, s + i) for i in range(n)])
        else:
            raise ValueError(f"{st.name}.{f.name}: multi-dimensional arrays not supported by the check")
    return msg


def _norm(typ: str, v, java: bool):
    """A value as the Python side holds it, for comparison."""
    if isinstance(v, (list, tuple)):
        return [_norm(typ, x, java) for x in v]
    if typ in ("double", "float"):
        if isinstance(v, str):
            v = float.fromhex(v) if v.lower().startswith(("0x", "-0x")) else float(v)
        if typ == "float":
            v = struct.unpack(">f", struct.pack(">f", v))[0]
        return v
    if typ == "byte" and java:
        return int(v) & 0xFF
    if typ == "boolean":
        return bool(v)
    if typ == "string":
        return str(v)
    return int(v)


def _same(a, b) -> bool:
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return type(a) is type(b) and a == b


# ------------------------------------------------------------------ the check

def run_java_check(samples_hex: list, java: str = "java", timeout: float = 60.0) -> list:
    """Run coman_lcm_check.jar under lcm-spy's CLASSPATH; its JSON lines as dicts."""
    cmd = [java, "-Djava.awt.headless=true",
           "-cp", os.pathsep.join([str(lcm_jar()), str(check_jar())]), "coman.tools.LcmSpyCheck"]
    env = spy_env()
    env.pop("JDK_JAVA_OPTIONS", None)
    env.pop("DISPLAY", None)
    r = subprocess.run(cmd, input="\n".join(samples_hex) + "\n", capture_output=True,
                       text=True, env=env, timeout=timeout)
    rows = []
    for line in r.stdout.splitlines():
        if line.startswith('{"kind"'):
            rows.append(json.loads(line))
    if r.returncode != 0 or not rows or rows[-1].get("kind") != "done":
        raise RuntimeError(f"{' '.join(cmd)} failed (exit {r.returncode}):\n{r.stderr[-2000:]}")
    return rows


def check(out=None, java: str | None = None) -> int:
    out = out or sys.stdout
    java = java or shutil.which("java")
    if not java:
        print("coman spy --check: java not found (Debian: default-jdk-headless)", file=out)
        return 2
    try:
        classpath = spy_classpath()
        check_jar()
    except ConfigError as e:
        print(f"coman spy --check: {e}", file=out)
        return 2
    types = lcm_io.message_types()
    schema = lcm_io.schema()
    problems = []
    if set(schema) != set(types):
        problems.append(f"msgs/*.lcm types {sorted(schema)} differ from coman.msgs {sorted(types)}")

    names = sorted(types)
    samples = {}
    for i, name in enumerate(names):
        cls = types[name]
        msg = sample_message(cls, schema[name], seed=i + 1)
        data = msg.encode()
        back = lcm_io.safe_decode(cls, data)
        if not back.ok:
            problems.append(f"{name}: Python does not decode its own message: {back.error}")
        samples[name] = (msg, data)
    unknown = b"\x00\x01\x02\x03\x04\x05\x06\x07" + b"\x00" * 16
    utf8 = None
    if "gains_ack_t" in types:
        utf8 = types["gains_ack_t"]()
        utf8.reason = "\u00fc\u2713"
    hexes = [samples[n][1].hex() for n in names] + [unknown.hex()] + (
        [utf8.encode().hex()] if utf8 else [])
    try:
        rows = run_java_check(hexes, java=java)
    except (RuntimeError, subprocess.TimeoutExpired, OSError) as e:
        print(f"coman spy --check: {e}", file=out)
        return 2

    found = {r["class"]: r["fingerprint"] for r in rows if r["kind"] == "type"}
    decoded = {r["index"]: r for r in rows if r["kind"] in ("decoded", "error")}
    print(f"lcm-spy type check, CLASSPATH={os.pathsep.join(classpath)}", file=out)
    print(f"  {'type':<22} {'fingerprint':<17} {'in jar':<7} decoded by fingerprint in Java", file=out)
    ok_count = 0
    for i, name in enumerate(names):
        cls, st = types[name], schema.get(name)
        fp = cls._get_packed_fingerprint().hex()
        full = f"{st.package}.{name}" if st and st.package else name
        jar_fp = found.get(full)
        in_jar = "yes" if jar_fp == fp else ("no" if jar_fp is None else f"fp {jar_fp}")
        verdict = ""
        r = decoded.get(i)
        if jar_fp != fp:
            verdict = "not found by lcm-spy's type database" if jar_fp is None else \
                f"fingerprint differs (jar {jar_fp}, Python {fp})"
        elif r is None or r["kind"] == "error":
            verdict = f"Java failed: {r['error'] if r else 'no answer'}"
        elif r["class"] != full:
            verdict = f"decoded as {r['class']}"
        elif r.get("remaining"):
            verdict = f"{r['remaining']} bytes left over"
        else:
            msg = samples[name][0]
            jf = r["fields"]
            bad = []
            if set(jf) != {f.name for f in st.fields}:
                bad.append(f"fields {sorted(jf)}")
            for f in st.fields:
                if f.name not in jf:
                    continue
                want = _norm(f.type, getattr(msg, f.name), java=False)
                got = _norm(f.type, jf[f.name], java=True)
                if not _same(want, got):
                    bad.append(f"{f.name}: Python {want!r} Java {got!r}")
            verdict = ("differs: " + "; ".join(bad)) if bad else f"same values ({len(st.fields)} fields)"
        ok = verdict.startswith("same values")
        ok_count += ok
        if not ok:
            problems.append(f"{name}: {verdict}")
        print(f"  {name:<22} {fp:<17} {in_jar:<7} {verdict}", file=out)
    extra = sorted(set(found) - {f"{schema[n].package}.{n}" if n in schema else n for n in names})
    if extra:
        problems.append(f"types in the jar without a Python type: {', '.join(extra)}")
    garbage = decoded.get(len(names))
    if garbage is None or garbage["kind"] != "error":
        problems.append("a message with an unknown fingerprint was not refused by the type database")
    probe = decoded.get(len(names) + 1)
    if utf8 is not None and probe is not None and probe["kind"] == "decoded":
        got = probe["fields"].get("reason")
        if got != utf8.reason:
            print(f"note: a non-ASCII string (UTF-8 {utf8.reason!r}) decodes in Java as {got!r}: "
                  f"this lcm-spy shows string bytes as Latin-1", file=out)
    if problems:
        print(f"{ok_count} of {len(names)} types pass; problems:", file=out)
        for p in problems:
            print(f"  - {p}", file=out)
        return 1
    print(f"all {len(names)} types: found by lcm-spy's type database with the Python fingerprint, "
          f"Python-encoded message decoded in Java to the same values", file=out)
    return 0


def run(args) -> int:
    if args.check:
        return check()
    url = args.lcm_url or lcm_io.load_config(args.config).url
    extra = list(args.spy_args)
    if extra[:1] == ["--"]:
        extra = extra[1:]
    cmd = spy_command(url, extra)
    env = spy_env()
    if args.print_env:
        print(f"CLASSPATH={env['CLASSPATH']}")
        print(f"JDK_JAVA_OPTIONS={env['JDK_JAVA_OPTIONS']}")
        print(" ".join(cmd))
        return 0
    sys.stdout.flush()
    os.execve(cmd[0], cmd, env)
    return 0  # not reached
