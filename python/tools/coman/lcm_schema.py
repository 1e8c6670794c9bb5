"""The LCM type definitions (msgs/*.lcm) as data: fields with their types and array
dimensions, and constants.

lcm-gen's Python classes know their fields' names but not their types, nor which field
holds an array's length; the tools need both (numpy conversion, `coman spy --check`).
This is a small parser for the LCM language as msgs/ uses it: one package, structs of
primitive members, fixed or variable-length arrays, constants.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

PRIMITIVES = ("int8_t", "int16_t", "int32_t", "int64_t", "byte", "float", "double",
              "string", "boolean")
INT_RANGES = {"int8_t": (-2**7, 2**7 - 1), "int16_t": (-2**15, 2**15 - 1),
              "int32_t": (-2**31, 2**31 - 1), "int64_t": (-2**63, 2**63 - 1), "byte": (0, 255)}


@dataclass(frozen=True)
class Field:
    type: str
    name: str
    dims: tuple = ()          # each an int (fixed) or the name of the count field

    @property
    def is_array(self) -> bool:
        return bool(self.dims)


@dataclass
class Struct:
    package: str
    name: str
    fields: list = field(default_factory=list)
    constants: dict = field(default_factory=dict)   # name -> (type, value)
    source: str = ""

    @property
    def full_name(self) -> str:
        return f"{self.package}.{self.name}" if self.package else self.name

    def field(self, name) -> Field:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"{self.name} has no field {name!r}")

    def count_fields(self) -> dict:
        """count field name -> names of the arrays whose length it is."""
        out = {}
        for f in self.fields:
            for d in f.dims:
                if isinstance(d, str):
                    out.setdefault(d, []).append(f.name)
        return out


class SchemaError(ValueError):
    pass


_TOKEN = re.compile(r"\s*(?:([A-Za-z_][A-Za-z0-9_.]*)|(-?0[xX][0-9a-fA-F]+|-?[0-9][0-9.eE+-]*)|(.))")


def _strip_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def _tokens(text: str):
    pos = 0
    out = []
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            break
        out.append(m.group(0).strip())
        pos = m.end()
    return [t for t in out if t]


def _number(tok: str, typ: str):
    if typ in ("float", "double"):
        return float(tok)
    return int(tok, 0)


def parse_text(text: str, source: str = "") -> list:
    """Every struct in one .lcm source text."""
    toks = _tokens(_strip_comments(text))
    i, package, structs = 0, "", []

    def expect(t):
        nonlocal i
        if i >= len(toks) or toks[i] != t:
            got = toks[i] if i < len(toks) else "end of file"
            raise SchemaError(f"{source}: expected {t!r}, got {got!r}")
        i += 1

    while i < len(toks):
        t = toks[i]
        if t == "package":
            package = toks[i + 1]
            i += 2
            expect(";")
        elif t == "struct":
            s = Struct(package=package, name=toks[i + 1], source=source)
            i += 2
            expect("{")
            while toks[i] != "}":
                if toks[i] == "const":
                    typ = toks[i + 1]
                    i += 2
                    while True:
                        name = toks[i]
                        i += 1
                        expect("=")
                        s.constants[name] = (typ, _number(toks[i], typ))
                        i += 1
                        if toks[i] == ",":
                            i += 1
                            continue
                        expect(";")
                        break
                    continue
                typ, name = toks[i], toks[i + 1]
                if typ not in PRIMITIVES:
                    raise SchemaError(f"{source}: {s.name}.{name}: type {typ} is not primitive")
                i += 2
                dims = []
                while toks[i] == "[":
                    d = toks[i + 1]
                    dims.append(int(d) if d[0].isdigit() else d)
                    i += 2
                    expect("]")
                expect(";")
                s.fields.append(Field(typ, name, tuple(dims)))
            i += 1
            for f in s.fields:
                for d in f.dims:
                    if isinstance(d, str):
                        cf = s.field(d)
                        if cf.type not in INT_RANGES or cf.type == "byte" or cf.dims:
                            raise SchemaError(f"{source}: {s.name}.{f.name}: length {d} is not an integer scalar")
            structs.append(s)
        else:
            raise SchemaError(f"{source}: unexpected {t!r}")
    return structs


def default_msgs_dir() -> Path:
    """The .lcm files installed beside the generated modules (coman/msgs/*.lcm, the ones
    they were generated from)."""
    return Path(__file__).resolve().parent / "msgs"


def load(msgs_dir=None) -> dict:
    """type name -> Struct for every msgs/*.lcm."""
    d = Path(msgs_dir) if msgs_dir else default_msgs_dir()
    out = {}
    for p in sorted(d.glob("*.lcm")):
        for s in parse_text(p.read_text(), str(p)):
            out[s.name] = s
    if not out:
        raise SchemaError(f"no LCM types in {d}")
    return out
