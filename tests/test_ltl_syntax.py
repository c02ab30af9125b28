"""Parser and printer: a corpus of formulas with their expected trees, error messages with
carets, and property tests that printing and parsing are inverse."""

from __future__ import annotations

import copy
import pickle

import pytest
from hypothesis import given

from hprl.ltl import SpecError, parse_formula
from hprl.ltl.formula import (
    FALSE,
    TRUE,
    Abs,
    And,
    Ap,
    BinOp,
    Cmp,
    Equiv,
    F,
    G,
    H,
    Implies,
    Neg,
    Not,
    Num,
    O,
    Or,
    R,
    Rbar,
    S,
    T,
    U,
    Var,
    W,
    X,
    Y,
    Z,
)

from ltl_strategies import formulas, formulas_with_comparisons

a, b, c, d = (Ap(n) for n in "abcd")

CORPUS = [
    # precedence: unary > binary temporal > & > | > -> <->
    ("a & b | c", Or(And(a, b), c)),
    ("a | b & c", Or(a, And(b, c))),
    ("a -> b -> c", Implies(a, Implies(b, c))),
    ("a -> b <-> c", Implies(a, Equiv(b, c))),
    ("a <-> b -> c", Equiv(a, Implies(b, c))),
    ("a U b U c", U(a, U(b, c))),
    ("(a U b) U c", U(U(a, b), c)),
    ("!a U b", U(Not(a), b)),
    ("G a U b", U(G(a), b)),
    ("a U b & c", And(U(a, b), c)),
    ("a & b U c", And(a, U(b, c))),
    ("a S b T c", S(a, T(b, c))),
    ("a R b W c", R(a, W(b, c))),
    ("X X a", X(X(a))),
    ("G F a", G(F(a))),
    ("!!a", Not(Not(a))),
    ("Y Z O H a", Y(Z(O(H(a))))),
    ("a Rbar b", Rbar(a, b)),
    ("a R\u0304 b", Rbar(a, b)),
    ("a Rbar b Rbar c", Rbar(a, Rbar(b, c))),
    ("true U false", U(TRUE, FALSE)),
    # unicode and C-style spellings
    ("□(a → ◇b)", G(Implies(a, F(b)))),
    ("○a ∧ ¬b ∨ c ↔ d", Equiv(Or(And(X(a), Not(b)), c), d)),
    ("a && b || c", Or(And(a, b), c)),
    # names that start like operators are names
    ("Xa & T_red & Rbar_x", And(Ap("Xa"), And(Ap("T_red"), Ap("Rbar_x")))),
    ("G(Fa)", G(Ap("Fa"))),
    # comparisons are atoms and bind tighter than every formula operator
    ("X brake >= 0.5", X(Ap(Cmp(">=", Var("brake"), Num(0.5))))),
    (
        "G(dist_lead < SAFE_GAP -> X brake >= 0.5)",
        G(
            Implies(
                Ap(Cmp("<", Var("dist_lead"), Var("SAFE_GAP"))),
                X(Ap(Cmp(">=", Var("brake"), Num(0.5)))),
            )
        ),
    ),
    ("!x < 3", Not(Ap(Cmp("<", Var("x"), Num(3, True))))),
    (
        "-x + 1 < 2 * (y - 3)",
        Ap(
            Cmp(
                "<",
                BinOp("+", Neg(Var("x")), Num(1, True)),
                BinOp("*", Num(2, True), BinOp("-", Var("y"), Num(3, True))),
            )
        ),
    ),
    (
        "a - b - c > 0",
        Ap(Cmp(">", BinOp("-", BinOp("-", Var("a"), Var("b")), Var("c")), Num(0, True))),
    ),
    ("abs(x - y) <= 1e-3", Ap(Cmp("<=", Abs(BinOp("-", Var("x"), Var("y"))), Num(0.001)))),
    ("(x) == 2.", Ap(Cmp("==", Var("x"), Num(2.0)))),
    # comments and line breaks are white space
    ("G(a # the first\n -> b)", G(Implies(a, b))),
]


@pytest.mark.parametrize(("text", "expected"), CORPUS, ids=[t for t, _ in CORPUS])
def test_corpus_parses_to_expected_tree(text: str, expected: object) -> None:
    assert parse_formula(text) is expected


@pytest.mark.parametrize(("text", "expected"), CORPUS, ids=[t for t, _ in CORPUS])
def test_corpus_prints_back(text: str, expected: object) -> None:
    f = parse_formula(text)
    assert parse_formula(str(f)) is f


PRINTED = [
    (
        "G((!T_red & X T_red) -> X(!T_red Rbar e_stop))",
        "G(!T_red & X T_red -> X(!T_red Rbar e_stop))",
    ),
    ("(a U b) U c", "(a U b) U c"),
    ("a U (b U c)", "a U b U c"),
    ("(a & b) & c", "(a & b) & c"),
    ("!(x < 3)", "!(x < 3)"),
    ("X(brake >= 0.5)", "X(brake >= 0.5)"),
    ("□◇a", "G F a"),
    ("-(a - b) * c > a - (b - c)", "-(a - b) * c > a - (b - c)"),
]


@pytest.mark.parametrize(("text", "printed"), PRINTED)
def test_printer_output(text: str, printed: str) -> None:
    assert str(parse_formula(text)) == printed


ERRORS = [
    ("a U", 1, 4, "unexpected end of input"),
    ("G(a", 1, 4, "expected ')'"),
    ("a $ b", 1, 3, "unexpected character '$'"),
    ("a < b < c", 1, 7, "unexpected '<'"),
    ("x + 1", 1, 1, "a number used as a formula"),
    ("(a & b) < 3", 1, 1, "truth values cannot be compared with '<'"),
    ("G(a ->\n  signal)", 2, 3, "'signal' is a reserved word"),
    ("1e999 < x", 1, 1, "out of range"),
    ("a U U b", 1, 5, "unexpected 'U'"),
    ("", 1, 1, "unexpected end of input"),
]


@pytest.mark.parametrize(("text", "line", "column", "message"), ERRORS)
def test_error_positions(text: str, line: int, column: int, message: str) -> None:
    with pytest.raises(SpecError) as info:
        parse_formula(text, file="f.ltl")
    err = info.value
    assert (err.file, err.line, err.column) == ("f.ltl", line, column)
    assert message in err.first.message
    assert err.first.headline().startswith(f"f.ltl:{line}:{column}: error: ")


def test_error_caret_under_the_offending_token() -> None:
    with pytest.raises(SpecError) as info:
        parse_formula("G(a -> X brake + 1)")
    assert str(info.value) == (
        "<formula>:1:10: error: a number used as operand of 'X'; compare it to get a truth value\n"
        "    G(a -> X brake + 1)\n"
        "             ^^^^^^^^^"
    )


@given(formulas())
def test_round_trip_random(f: object) -> None:
    assert parse_formula(str(f)) is f


@given(formulas_with_comparisons())
def test_round_trip_random_with_comparisons(f: object) -> None:
    assert parse_formula(str(f)) is f


def test_formulas_are_values() -> None:
    f = parse_formula("G(a -> X b)")
    assert f is parse_formula("G (a->X(b))")
    assert f == G(Implies(a, X(b))) and hash(f) == hash(G(Implies(a, X(b))))
    assert f != parse_formula("G(a -> X c)")
    with pytest.raises(AttributeError):
        f.op = None  # type: ignore[misc, assignment]
    assert pickle.loads(pickle.dumps(f)) is f
    assert copy.deepcopy(f) is f
    assert sorted([b, a, c]) == [a, b, c]
    assert len({f, parse_formula("G(a -> X b)")}) == 1
    assert [str(g) for g in f.subformulas()] == ["a", "b", "X b", "a -> X b", "G(a -> X b)"]
    assert Z(a).past_depth() == 1 and S(Y(a), O(H(b))).past_depth() == 3
