"""Fuzzing the command lines in-process: whatever the spec text or the trace, `hprl-ltl`
exits 0, 1 or 2 with the tool's own messages, never a traceback; and whatever names `check`
accepts, the module `compile` writes imports and runs."""

from __future__ import annotations

import builtins
import importlib.util
import json
import keyword
import tempfile
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner, Result

from hprl.cli import ltl_app
from hprl.ltl import SpecError, parse_spec

ROOT = Path(__file__).resolve().parents[1]
DRIVING = (ROOT / "specs" / "driving.ltl").read_text()
TRACE = (ROOT / "specs" / "example_trace.csv").read_text()
runner = CliRunner()

# pieces that make specs interesting to break (operators, keywords, numbers, reserved names)
PIECES = ["(", ")", "->", "<->", "Rbar", "U", "S", "X", "Y", "!", "&", "|", "==", "<", "+",
          "*", "/", "-", "1.5", "0", "1e309", "9007199254740993", "red", "speed", "light",
          "prop", "property", "signal", "const", "enum {", "}", ":", ":=", "\n", "#", ",",
          "abs(", "tuple", "self", "_x", "class", "None", "\t", "\x0c", "é", "\x00"]
OPS = ["X ", "! ", "G ", "Y ", "a U ", "a S ", "a & ", "a <-> ", "x + ", "- "]


def invoke(*args: str) -> Result:
    res = runner.invoke(ltl_app, list(args))
    assert res.exit_code in (0, 1, 2), (res.exit_code, res.output)
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    assert "Traceback" not in res.output
    return res


def check_text(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "fuzz.ltl"
        spec.write_bytes(data)
        res = invoke("check", str(spec))
        for line in res.stderr.splitlines():  # headlines name the file, then a snippet
            assert line.startswith((f"{spec}", "    ")), line


@given(st.data())
def test_fuzz_check_mutated_driving_spec(data: st.DataObject) -> None:
    text = DRIVING
    for _ in range(data.draw(st.integers(1, 5))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 16)))
        text = text[:i] + data.draw(st.sampled_from(["", *PIECES])) + text[j:]
    check_text(text.encode("utf-8"))


@given(st.lists(st.sampled_from(OPS), min_size=80, max_size=130), st.booleans())
def test_fuzz_check_deep_nesting(ops: list[str], parens: bool) -> None:
    body = "".join(f"{op}(" for op in ops) + "a" + ")" * len(ops) if parens else \
        "".join(ops) + "a"
    check_text(f"signal a : bool\nsignal x : float\nproperty deep : {body}\n".encode())


@given(st.binary(max_size=300))
def test_fuzz_check_random_bytes(data: bytes) -> None:
    check_text(data)


# ---- traces through `monitor`, the shipped spec --------------------------------------

CELLS = st.one_of(
    st.sampled_from(["", " ", "inf", "-inf", "nan", "1e309", "1_000", "0x1f", "true", "2",
                     "99999999999999999999", "-9223372036854775809", "red", "RED", "1.5",
                     '"', '""', "a,b", "\r", "é", "\x00", "9" * 5000]),
    st.text(max_size=12),
)


@settings(max_examples=100)
@given(st.data())
def test_fuzz_monitor_csv(data: st.DataObject) -> None:
    lines = TRACE.splitlines()
    for _ in range(data.draw(st.integers(1, 4))):
        row = data.draw(st.integers(0, len(lines) - 1))
        cells = lines[row].split(",")
        shape = data.draw(st.sampled_from(["cell", "drop", "extra", "blank", "dup"]))
        if shape == "cell":
            cells[data.draw(st.integers(0, len(cells) - 1))] = data.draw(CELLS)
        elif shape == "drop":
            cells.pop(data.draw(st.integers(0, len(cells) - 1)))
        elif shape == "extra":
            cells.append(data.draw(CELLS))
        elif shape == "dup":
            cells.append(cells[0])
        lines[row] = "" if shape == "blank" else ",".join(cells)
    encoding = data.draw(st.sampled_from(["utf-8", "latin-1", "utf-16", "cp1252"]))
    text = "\n".join(lines) + "\n"
    monitor_file("t.csv", text.encode(encoding, errors="replace"))


JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-(2**70), 2**70),
              st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(["red", "x"])),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner,
                                                                 max_size=3),
    max_leaves=8,
)


@settings(max_examples=100)
@given(st.data())
def test_fuzz_monitor_jsonl(data: st.DataObject) -> None:
    header = TRACE.splitlines()[0].split(",")
    good = {"light": "green", "speed": 12.0, "dist_lead": 40.0, "lat_gap": 2.0,
            "lane_change": False, "lane_change_away": False, "in_junction": False,
            "priority_ego": 0, "priority_other": 0, "target_gap": 20.0, "throttle": 0.5,
            "brake": 0.0, "steer": 0.0}
    assert set(good) == set(header)
    rows = [json.dumps(good).encode()] * 3
    i = data.draw(st.integers(0, 2))
    kind = data.draw(st.sampled_from(["value", "line", "bytes"]))
    if kind == "value":
        key = data.draw(st.sampled_from([*header, "nope"]))
        rows[i] = json.dumps({**good, key: data.draw(JSON_VALUES)}).encode()
    elif kind == "line":
        rows[i] = json.dumps(data.draw(JSON_VALUES)).encode()
    else:
        rows[i] = data.draw(st.binary(max_size=40))
    monitor_file("t.jsonl", b"\n".join(rows) + b"\n")


@given(st.binary(max_size=300), st.sampled_from(["t.csv", "t.jsonl", "t.parquet"]))
def test_fuzz_monitor_random_bytes(data: bytes, name: str) -> None:
    monitor_file(name, data)


def monitor_file(name: str, data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        trace = Path(tmp) / name
        trace.write_bytes(data)
        res = invoke("monitor", str(ROOT / "specs" / "driving.ltl"), str(trace))
        if res.exit_code == 2:
            assert res.stdout == "" and res.stderr.count("\n") == 1, res.output
            assert res.stderr.startswith(f"{trace}: "), res.stderr


# ---- compile: every name check accepts makes a module that imports -------------------

PLAIN = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,6}", fullmatch=True)
RESERVED_NAMES = sorted(
    set(dir(builtins)) | set(keyword.kwlist) | set(keyword.softkwlist)
    | {"VIOLATED", "SATISFIED", "PENDING", "SOURCE_SHA256", "SIGNALS", "PROPERTIES",
       "monitors", "self", "abs", "step", "reset", "state", "verdict", "row", "FORMULA",
       "ATOMS", "annotations", "_next", "_verdict", "__slots__", "__init__"})


@settings(max_examples=60)
@given(st.lists(PLAIN.filter(lambda n: n != "later"), min_size=6, max_size=6, unique=True))
def test_compiled_module_always_imports(names: list[str]) -> None:
    compiles_if_checked(names)


@pytest.mark.parametrize("role", range(6))
def test_reserved_names_are_refused_or_compile(role: int) -> None:
    """Every builtin, keyword and generated-module name in every role: refused by check,
    or (were the rule to let it through) compiled into a module that imports and works."""
    plain = ["s1", "n1", "m1", "p1", "q1", "c1"]
    for name in RESERVED_NAMES:
        if name not in plain:
            compiles_if_checked([name if i == role else n for i, n in enumerate(plain)])


def compiles_if_checked(names: list[str]) -> None:
    sig, num, member, prop, prop2, const = names
    text = (f"signal {sig} : bool\nsignal {num} : enum {{{member}, other_value}}\n"
            f"const {const} = 2\nprop {prop} := {sig} | {num} == {member}\n"
            f"property {prop2} : G({prop} -> X !{sig})\nproperty later : F {sig}\n")
    try:
        parse_spec(text, file="fuzz.ltl")
    except SpecError:
        return
    with tempfile.TemporaryDirectory() as tmp:
        res = invoke("compile", str(_write(Path(tmp), text)), "-o", tmp)
        assert res.exit_code == 0, res.output
        spec = importlib.util.spec_from_file_location("fuzz_monitor", Path(tmp) / "fuzz_monitor.py")
        assert spec and spec.loader
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        assert (module.VIOLATED, module.PENDING) == ("violated", "pending")
        assert list(module.PROPERTIES) == [prop2, "later"]
        monitor = module.monitors()[prop2]
        assert monitor.step_row({sig: True, num: member}) == "pending"
        assert monitor.step_row({sig: True, num: "other_value"}) == "violated"


def _write(folder: Path, text: str) -> Path:
    path = folder / "fuzz.ltl"
    path.write_text(text)
    return path
