"""Spec files: the shipped driving spec, every kind of error with its position, and a fuzz
test that the checker raises nothing but `SpecError`."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hprl.ltl import (
    Lasso,
    SpecError,
    classify,
    holds,
    load_spec,
    normal_form,
    parse_formula,
    parse_spec,
)
from hprl.ltl.parser import MAX_NESTING
from hprl.ltl.spec import SignalType
from hprl.monitors.tableau import core

ROOT = Path(__file__).resolve().parents[1]
DRIVING = ROOT / "specs" / "driving.ltl"

# Section 4.3 of the paper, with its proposition names spelt in ASCII
PAPER = {
    "red_light": "G((!T_red & X T_red) -> X(!T_red Rbar e_stop))",
    "lon_distance": "G(D_lon & !X D_lon -> X((D_lon | L_e) Rbar e_stop_lon))",
    "lat_distance": "G(D_lat & !X D_lat -> X((D_lat | L_ev) Rbar e_stop_lat))",
    "junction_priority": "G(J_ev & (priority_other > priority_ego) -> !J_ev Rbar e_stop)",
    "lane_clearance": "G(L_e & !C_eps -> C_eps Rbar e_stop)",
}


def test_driving_spec_has_the_papers_five_properties() -> None:
    spec = load_spec(DRIVING)
    assert list(spec.properties) == list(PAPER)
    for name, text in PAPER.items():
        assert spec.properties[name].formula is parse_formula(text)
        assert spec.properties[name].doc  # each property carries its comment
    assert spec.signals["light"].type == SignalType("enum", ("red", "yellow", "green"))
    assert spec.signals["brake"].is_control and not spec.signals["speed"].is_control
    assert spec.consts["SAFE_GAP_LON"].value == 15.0
    assert str(spec.props["e_stop"].formula) == "e_stop_lon & e_stop_lat"
    assert len(spec.sha256) == 64


def test_shipped_copy_is_the_packaged_default() -> None:
    from hprl.defaults import default_spec_path

    assert default_spec_path().read_text() == DRIVING.read_text()


HEADER = """\
signal light : enum {red, yellow, green}
signal speed : float
signal flag : bool
signal n : int
control brake : float
const K = 2.5
"""
ERRORS = [
    ("prop p := spede > 3", "unknown name 'spede'; did you mean 'speed'?", 1, 11),
    ("prop p := light == blue", "unknown name 'blue'", 1, 20),
    ("prop p := light < red", "enum values can only be compared with == or !=", 1, 11),
    ("prop p := light == 3.0", "comparing an enum value with a number", 1, 11),
    ("prop p := speed + flag > 1", "a truth value used as a number", 1, 19),
    ("prop p := flag == flag", "truth values cannot be compared with '=='; did you mean '<->'?",
     1, 11),
    ("prop p := flag != flag", "compared with '!='; did you mean '!(... <-> ...)'?", 1, 11),
    ("prop p := flag < flag", "truth values cannot be compared with '<'", 1, 11),
    # other tools' spellings (ltl/errors.py SLIPS): the slip itself, and hprl's spelling
    ("property p : G(flag => X flag)", "unexpected '=>'; did you mean '->'?", 1, 21),
    ("property p : G(flag ==> X flag)", "unexpected '==>'; did you mean '->'?", 1, 21),
    ("property p : G(flag <=> X flag)", "unexpected '<=>'; did you mean '<->'?", 1, 21),
    ("prop p := speed =< 3", "unexpected '=<'; did you mean '<='?", 1, 17),
    ("prop p := speed = 3", "unexpected '='; did you mean '=='?", 1, 17),
    ("prop p := ~flag", "unexpected '~'; did you mean '!'?", 1, 11),
    ("prop p := flag /\\ flag", "unexpected '/\\\\'; did you mean '&'?", 1, 16),
    ("prop p := flag \\/ flag", "unexpected '\\\\/'; did you mean '|'?", 1, 16),
    ("prop p := not flag", "unexpected 'not'; did you mean '!'?", 1, 11),
    ("prop p := flag and flag", "unexpected 'and'; did you mean '&'?", 1, 16),
    ("prop p := flag or flag", "unexpected 'or'; did you mean '|'?", 1, 16),
    ("property p : flag implies flag", "unexpected 'implies'; did you mean '->'?", 1, 19),
    ("property p : flag iff flag", "unexpected 'iff'; did you mean '<->'?", 1, 19),
    ("property p : always(flag)", "unexpected 'always'; did you mean 'G'?", 1, 14),
    ("property p : eventually flag", "unexpected 'eventually'; did you mean 'F'?", 1, 14),
    ("property p : next flag", "unexpected 'next'; did you mean 'X'?", 1, 14),
    ("property p : flag until flag", "unexpected 'until'; did you mean 'U'?", 1, 19),
    ("prop p = flag", "unexpected '='; did you mean ':='?", 1, 8),
    ("property p := G flag", "unexpected ':='; did you mean ':'?", 1, 12),
    ("const C := 3", "unexpected ':='; did you mean '='?", 1, 9),
    ("property p : G speed", "a number used as operand of 'G'", 1, 16),
    ("prop p := X flag", "cannot use temporal operators", 1, 11),
    ("prop speed := flag", "duplicate name 'speed' (first declared on line 2)", 1, 6),
    ("prop p := q\nprop q := flag", "'q' is used before its declaration on line 8", 1, 11),
    ("property p : G true", "property uses no declared", 1, 14),
    ("property p : G flag\nproperty p : F flag", "duplicate name 'p'", 2, 10),
    ("signal class : bool", "'class' cannot be used as a name: it is a Python keyword", 1, 8),
    ("signal match : bool", "'match' cannot be used as a name: it is a Python keyword", 1, 8),
    ("signal _x : bool", "'_x' cannot be used as a name: it starts with '_'", 1, 8),
    ("property tuple : G flag", "'tuple' cannot be used as a name: it is a Python builtin", 1, 10),
    ("prop print := flag", "'print' cannot be used as a name: it is a Python builtin", 1, 6),
    ("const range = 3", "'range' cannot be used as a name: it is a Python builtin", 1, 7),
    ("property VIOLATED : G flag", "it is a name of the generated monitor module", 1, 10),
    ("property self : G flag", "it is a name of the generated monitor module", 1, 10),
    ("signal SIGNALS : bool", "it is a name of the generated monitor module", 1, 8),
    ("signal e : enum {ok, None}", "'None' cannot be used as a name: it is a Python", 1, 22),
    ("signal e : enum {class}", "'class' cannot be used as a name", 1, 18),
    ("signal e : enum {__import__}", "'__import__' cannot be used as a name: it starts", 1, 18),
    ("signal e : enum {ok, dict}", "'dict' cannot be used as a name: it is a Python b", 1, 22),
    ("const C = 1e308 * 10", "const overflows", 1, 11),
    ("const C = 1e309", "number '1e309' is out of range", 1, 11),
    ("const C = 9007199254740993", "integer '9007199254740993' is beyond 2**53", 1, 11),
    ("const C = 4503599627370496 * 4", "integer const beyond 2**53", 1, 11),
    ("const C = 9007199254740992 + 1", "integer const beyond 2**53", 1, 11),
    ("const C = 1.5 * " + " * ".join(["9007199254740992"] * 20), "const overflows", 1, 11),
    ("prop p := n > 9007199254740993", "is beyond 2**53", 1, 15),
    ("prop p := n > " + "9" * 5000, "is beyond 2**53", 1, 15),
    ("signal s : enum {a, a}", "duplicate enum value 'a'", 1, 21),
    ("signal red : bool", "duplicate name 'red'", 1, 8),
    ("const C = speed", "a const may only use numbers and other consts", 1, 11),
    ("const C = 1 / 0", "division by zero", 1, 11),
    ("signal x : double", "unexpected 'double'; expected 'enum', a type", 1, 12),
    ("property p : G(flag ->)", "unexpected ')'", 1, 23),
    ("property p : G(flag", "unexpected end of input; expected ')'", 1, 20),
    ("sgnal x : bool", "unexpected 'sgnal'", 1, 1),
    ("signal b : bool [0, 1]", "a range needs an int or float signal, not bool", 1, 17),
    ("signal x : float [2, 1]", "empty range: 2 > 1", 1, 18),
    ("signal x : float [0, speed]", "a const may only use numbers and other consts", 1, 22),
    ("signal x : float [0, 1e309]", "number '1e309' is out of range", 1, 22),
    ("safe nope : brake = 1.0", "safe 'nope': no property of that name above", 1, 6),
    ("property p : G flag\nsafe p : speed = 1.0", "'speed' is not a declared control", 2, 10),
    ("property p : G flag\nsafe p : brake = 1.0, brake = 0.0", "at most once", 2, 23),
    ("property p : G flag\nsafe p : brake = 1.0\nsafe p : brake = 0.5",
     "a second safe control for 'p' (first on line", 3, 6),
    ("signal safe : bool", "unexpected 'safe'", 1, 8),
    ("property p : G(" + " | ".join(f"speed > {i}" for i in range(65)) + ")",
     "property reads 65 atoms (propositions, boolean signals, comparisons); a monitor takes "
     "at most 64", 1, 14),
]


@pytest.mark.parametrize(("body", "message", "line", "column"), ERRORS)
def test_error_kinds(body: str, message: str, line: int, column: int) -> None:
    offset = HEADER.count("\n")
    with pytest.raises(SpecError) as info:
        parse_spec(HEADER + body, file="s.ltl")
    diag = info.value.first
    assert message in diag.message
    assert (diag.file, diag.line, diag.column) == ("s.ltl", line + offset, column)


# one mistake, reported once: uses of a declaration that has an error add no errors
CAUSE_ONCE = [
    ("prop T_red := light == blue\nprop stop := T_red & flag\nproperty p : G(T_red -> X stop)",
     [(1, "unknown name 'blue'")]),
    ("const C = 1 / 0\nprop q := speed < C\nproperty p : G q", [(1, "division by zero")]),
    ("signal e : enum {a, a}\nprop q := e == a\nproperty p : G q", [(1, "duplicate enum value")]),
    ("prop q := flag &\nproperty p : G q", [(1, "unexpected end of input")]),
    ("prop q := X flag\nproperty p : G q", [(1, "cannot use temporal operators")]),
]


@pytest.mark.parametrize(("body", "expected"), CAUSE_ONCE)
def test_one_cause_one_error(body: str, expected: list[tuple[int, str]]) -> None:
    offset = HEADER.count("\n")
    with pytest.raises(SpecError) as info:
        parse_spec(HEADER + body)
    got = [(d.line - offset, d.message) for d in info.value.diagnostics]
    assert len(got) == len(expected), got
    for (line, message), (want_line, want) in zip(got, expected, strict=True):
        assert line == want_line and want in message, got


def test_every_error_is_reported_with_carets() -> None:
    text = (
        "signal speed : float\n"
        "prop p := spede > 3\n"
        "sigal x : bool\n"
        "property q : G(speed)\n"
        "property r : G(p ->)\n"
    )
    with pytest.raises(SpecError) as info:
        parse_spec(text, file="bad.ltl")
    err = info.value
    assert [(d.line, d.column) for d in err.diagnostics] == [(2, 11), (3, 1), (4, 16), (5, 20)]
    assert str(err).splitlines()[:3] == [
        "bad.ltl:2:11: error: unknown name 'spede'; did you mean 'speed'?",
        "    prop p := spede > 3",
        "              ^^^^^",
    ]


def test_integer_consts_are_exact() -> None:
    spec = parse_spec(HEADER + "const A = 9007199254740992\nconst B = A - 1 + 1\n"
                      "const D = A / 2\nconst E = -A * 1\n")
    assert spec.consts["A"].value == spec.consts["B"].value == 2**53 == -spec.consts["E"].value
    assert spec.consts["A"].is_int and spec.consts["B"].is_int and not spec.consts["D"].is_int
    assert spec.consts["D"].value == 2**52


def test_byte_order_mark_is_not_text(tmp_path: Path) -> None:
    path = tmp_path / "bom.ltl"
    path.write_bytes(b"\xef\xbb\xbf" + DRIVING.read_bytes())
    assert list(load_spec(path).properties) == list(PAPER)


def test_unreadable_and_non_utf8_files(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="cannot read spec"):
        load_spec(tmp_path / "missing.ltl")
    bad = tmp_path / "bad.ltl"
    bad.write_bytes(b"signal x : bool\n\xff\xfe\n")
    with pytest.raises(SpecError) as info:
        load_spec(bad)
    assert (info.value.line, "not UTF-8") == (2, "not UTF-8")


def _check_only_spec_errors(text: str) -> None:
    try:
        parse_spec(text)
    except SpecError as err:
        for d in err.diagnostics:
            assert d.line >= 0 and d.column >= 0 and d.message
            assert d.headline().startswith("<spec>")


@given(st.text(max_size=200))
def test_fuzz_random_text(text: str) -> None:
    _check_only_spec_errors(text)


@given(st.binary(max_size=200))
def test_fuzz_random_bytes(data: bytes) -> None:
    _check_only_spec_errors(data.decode("latin-1"))


TOKENS = [
    "(",
    ")",
    "->",
    "Rbar",
    "U",
    "X",
    "!",
    "&",
    "|",
    "==",
    "<",
    "1.5",
    "red",
    "speed",
    "prop",
    "property",
    ":",
    ":=",
    "\n",
    "#",
    "{",
    ",",
    "-",
    "abs(",
    "G",
    "R\u0304",
]


@given(st.data())
def test_fuzz_mutated_driving_spec(data: st.DataObject) -> None:
    text = DRIVING.read_text()
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 12)))
        insert = data.draw(st.sampled_from(["", *TOKENS]))
        text = text[:i] + insert + text[j:]
    _check_only_spec_errors(text)


# formulas exactly `n` operators deep, over HEADER's `flag` (bool) and `speed` (float)
DEEP = {
    "X": lambda n: "X " * n + "flag",
    "!( )": lambda n: "!(" * n + "flag" + ")" * n,
    "&": lambda n: " & ".join(["flag"] * (n + 1)),
    "U": lambda n: " U ".join(["flag"] * (n + 1)),
    "S": lambda n: " S ".join(["flag"] * (n + 1)),
    "Rbar": lambda n: " Rbar ".join(["flag"] * (n + 1)),
    "->": lambda n: " -> ".join(["flag"] * (n + 1)),
    "+": lambda n: " + ".join(["speed"] * n) + " > 1",
    "/": lambda n: " / ".join(["speed"] * n) + " > 1",
    "-": lambda n: "speed > " + "-" * (n - 1) + "1",
    "abs": lambda n: "abs(" * (n - 1) + "speed" + ")" * (n - 1) + " > 1",
}


def _with_headroom(frames: int, run: Callable[[], object]) -> None:
    """Run with only `frames` stack frames to spare: every pass copes at the limit with
    most of Python's recursion limit left to its caller."""
    depth, frame = 0, sys._getframe()
    while frame.f_back is not None:
        depth, frame = depth + 1, frame.f_back
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(depth + frames)
    try:
        run()
    finally:
        sys.setrecursionlimit(old)


@pytest.mark.parametrize("kind", DEEP)
def test_nesting_limit_in_formulas(kind: str) -> None:
    text = DEEP[kind](MAX_NESTING)
    f = parse_formula(text)

    def every_pass() -> None:
        assert parse_formula(str(f)) is f
        normal_form(f)
        classify(f)
        core(f)
        holds(f, Lasso([], [{"flag": True, "speed > 1": True, str(f.atoms()[0]): True}]))

    _with_headroom(500, every_pass)
    with pytest.raises(SpecError) as info:
        parse_formula(DEEP[kind](MAX_NESTING + 1), file="f")
    assert "nested too deeply: more than 100 operators" in info.value.first.message
    assert (info.value.file, info.value.line) == ("f", 1)


@pytest.mark.parametrize("kind", DEEP)
def test_nesting_limit_in_spec_files(kind: str) -> None:
    offset = HEADER.count("\n")
    spec = parse_spec(HEADER + f"property p : {DEEP[kind](MAX_NESTING)}\n")
    f = spec.properties["p"].formula
    _with_headroom(500, lambda: (str(f), normal_form(f), classify(f), core(f)))
    with pytest.raises(SpecError) as info:
        parse_spec(HEADER + f"property p :\n  {DEEP[kind](MAX_NESTING + 1)}\n", file="s.ltl")
    assert [d.line for d in info.value.diagnostics] == [offset + 2]
    assert "nested too deeply" in info.value.first.message


def test_nesting_counts_propositions_as_written_out() -> None:
    half = MAX_NESTING // 2
    props = f"prop p := {DEEP['&'](half)}\nprop q := {DEEP['&'](half - 1)} & p\n"
    spec = parse_spec(HEADER + props + "property ok : q\n")  # 49 + 1 + 50 = 100
    assert spec.properties["ok"].formula is parse_formula("q")
    with pytest.raises(SpecError) as info:
        parse_spec(HEADER + props + "property bad : X q\n", file="s.ltl")
    diag = info.value.first
    assert (diag.line, diag.column) == (HEADER.count("\n") + 3, 18)
    assert "counting the propositions used" in diag.message
    with pytest.raises(SpecError, match="nested too deeply"):
        parse_spec(HEADER + f"const C = {' + '.join(['1'] * (MAX_NESTING + 2))}\n")


def test_huge_nesting_is_one_located_error() -> None:
    with pytest.raises(SpecError) as info:
        parse_formula("X(" * 20_000 + "a" + ")" * 20_000)
    assert (info.value.line, info.value.column) == (1, 2 * MAX_NESTING + 1)


def test_checking_is_linear_in_the_number_of_properties() -> None:
    """20,000 properties check in seconds: 10 times the properties, about 10 times the time
    (it was quadratic: the file was re-split and re-lexed for every statement). CPU time
    of this process, so that other work on the machine does not move the ratio."""

    def seconds(n: int) -> float:
        text = HEADER + "".join(f"# doc {i}\nproperty p{i} : G(flag -> X speed > {i}.5)\n"
                                for i in range(n))
        start = time.process_time()
        spec = parse_spec(text)
        elapsed = time.process_time() - start
        assert len(spec.properties) == n and spec.properties[f"p{n - 1}"].doc == f"doc {n - 1}"
        return elapsed

    small, big = seconds(2_000), seconds(20_000)
    assert big < 20 * small and big < 60, (small, big)


def test_snippets_stay_one_line_and_short() -> None:
    text = "signal a : bool\nproperty p :\x0c G(a & \x1b[31m" + "x" * 10_000 + ")\n"
    with pytest.raises(SpecError) as info:
        parse_spec(text, file="s.ltl")
    rendered = info.value.render()
    assert len(rendered.splitlines()) == 3
    headline, snippet, caret = rendered.split("\n")
    assert headline.isprintable() and snippet.isprintable()
    assert len(snippet) < 120 and len(caret) < 120
