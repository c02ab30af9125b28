"""The reference semantics, checked against hand-computed truth values and against laws
that characterise each operator independently of how the oracle computes it."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hprl.ltl import Lasso, holds, parse_formula
from hprl.ltl.formula import Formula
from hprl.ltl.semantics import holds_at, truth_values

from ltl_strategies import formulas, lassos


def word(*letters: str) -> list[dict[str, bool]]:
    return [{x: x in s for x in "abc"} for s in letters]


# positions: 0:{} 1:{a} 2:{b} 3:{a,b} 4:{} then 2, 3, 4, 2, ... forever
W = Lasso(word("", "a"), word("b", "ab", ""))

HAND = [
    ("a", [0, 1, 0, 1, 0]),
    ("X a", [1, 0, 1, 0, 0]),
    ("a U b", [0, 1, 1, 1, 0]),
    ("a R b", [0, 0, 1, 1, 0]),  # b must also hold where a releases it
    ("a Rbar b", [0, 1, 1, 1, 0]),  # ... Rbar does not require that
    ("b W a", [0, 1, 1, 1, 0]),
    ("a M b", [0, 0, 1, 1, 0]),
    ("G F b", [1, 1, 1, 1, 1]),
    ("F G b", [0, 0, 0, 0, 0]),
    ("Y a", [0, 0, 1, 0, 1]),
    ("Z a", [1, 0, 1, 0, 1]),
    ("Y true", [0, 1, 1, 1, 1]),
    ("O a", [0, 1, 1, 1, 1]),
    ("H !b", [1, 1, 0, 0, 0]),
    ("a S b", [0, 0, 1, 1, 0]),
    ("a T b", [0, 0, 0, 1, 0]),
    ("b T a", [0, 0, 0, 1, 0]),
]


@pytest.mark.parametrize(("text", "expected"), HAND)
def test_hand_computed(text: str, expected: list[int]) -> None:
    assert truth_values(parse_formula(text), W) == [bool(x) for x in expected]


def test_past_at_later_iterations_of_the_loop() -> None:
    # O b becomes true at 2 and stays; H !b is false from 2 on, in every later iteration
    ob, hnb = parse_formula("O b"), parse_formula("H !b")
    assert all(holds_at(ob, W, p) for p in range(2, 40))
    assert not any(holds_at(hnb, W, p) for p in range(2, 40))
    # `a S b` on the loop {b}{a,b}{} : true at 2, 3, false at 4, every iteration
    s = parse_formula("a S b")
    assert [holds_at(s, W, p) for p in range(2, 11)] == [True, True, False] * 3


def test_rbar_is_not_release() -> None:
    # a first holds at 1 while b does not: Rbar holds, R does not
    w = Lasso(word("b", "a"), word(""))
    assert holds(parse_formula("a Rbar b"), w)
    assert not holds(parse_formula("a R b"), w)


LAWS = [
    # fixpoint (expansion) laws: they pin down each operator up to least/greatest choice
    ("a U b", "b | (a & X(a U b))"),
    ("a R b", "b & (a | X(a R b))"),
    ("a W b", "b | (a & X(a W b))"),
    ("a M b", "b & (a | X(a M b))"),
    ("a Rbar b", "a | (b & X(a Rbar b))"),
    ("a S b", "b | (a & Y(a S b))"),
    ("a T b", "b & (a | Z(a T b))"),
    ("O a", "a | Y O a"),
    ("H a", "a & Z H a"),
    # the least / greatest choice, by the standard definitions
    ("a W b", "(a U b) | G a"),
    ("a M b", "b U (a & b)"),
    ("a R b", "!(!a U !b)"),
    ("a Rbar b", "b W a"),
    ("F a", "true U a"),
    ("G a", "!F !a"),
    ("O a", "true S a"),
    ("H a", "!O !a"),
    ("a T b", "!(!a S !b)"),
    ("Z a", "!Y !a"),
    ("X !a", "!X a"),
]


@pytest.mark.parametrize(("left", "right"), LAWS)
@given(lasso=lassos(), position=st.integers(0, 8))
def test_laws(left: str, right: str, lasso: Lasso, position: int) -> None:
    f, g = parse_formula(left), parse_formula(right)
    assert holds_at(f, lasso, position) == holds_at(g, lasso, position)


def test_step_zero() -> None:
    w = Lasso([], word("a"))
    assert not holds(parse_formula("Y a"), w)
    assert holds(parse_formula("Z false"), w)
    assert holds(parse_formula("X Y a"), w)


@given(formulas(), lassos(), st.integers(0, 10))
def test_loop_shift_invariance_of_future_formulas(f: Formula, lasso: Lasso, k: int) -> None:
    """Past-free formulas hold at p iff at p + |v| (beyond the prefix)."""
    if f.has_past():
        return
    p = len(lasso.prefix) + k
    assert holds_at(f, lasso, p) == holds_at(f, lasso, p + len(lasso.loop))


@given(formulas(), lassos())
def test_same_word_two_lassos(f: Formula, lasso: Lasso) -> None:
    """Unrolling the loop once more describes the same word, so the same truth value."""
    longer = Lasso([*lasso.prefix, *lasso.loop], [*lasso.loop[1:], lasso.loop[0]])
    assert holds(f, lasso) == holds(f, longer)


def test_missing_atom_is_an_error() -> None:
    with pytest.raises(ValueError, match="no value for atom 'c'"):
        holds(parse_formula("a U c"), Lasso([], [{"a": True}]))
