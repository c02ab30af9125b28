"""NNF, simplification and classification keep meaning (checked on the oracle)."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hprl.ltl import FormulaClass, Lasso, classify, nnf, normal_form, parse_formula, simplify
from hprl.ltl.formula import Formula, Op
from hprl.ltl.semantics import holds_at

from ltl_strategies import formulas, lassos


@given(formulas(), lassos(), st.integers(0, 6))
def test_nnf_preserves_meaning(f: Formula, lasso: Lasso, p: int) -> None:
    assert holds_at(nnf(f), lasso, p) == holds_at(f, lasso, p)


@given(formulas())
def test_nnf_shape(f: Formula) -> None:
    for g in nnf(f).subformulas():
        assert g.op not in (Op.IMPLIES, Op.EQUIV)
        if g.op is Op.NOT:
            assert g.left.op is Op.AP


@given(formulas(), lassos(), st.integers(0, 6))
def test_simplify_preserves_meaning(f: Formula, lasso: Lasso, p: int) -> None:
    assert holds_at(simplify(f), lasso, p) == holds_at(f, lasso, p)
    assert holds_at(normal_form(f), lasso, p) == holds_at(f, lasso, p)


@given(formulas())
def test_simplify_never_grows(f: Formula) -> None:
    assert simplify(f).size() <= f.size()


SIMPLIFIED = [
    ("a & true", "a"),
    ("a | !a", "true"),
    ("!!a", "a"),
    ("F F a", "F a"),
    ("G G a", "G a"),
    ("false Rbar b", "G b"),
    ("a Rbar false", "a"),
    ("true U b", "F b"),
    ("Y false", "false"),
    ("Y true", "Y true"),  # false at step 0: not a constant
    ("Z false", "Z false"),
    ("true S b", "O b"),
]


@pytest.mark.parametrize(("text", "expected"), SIMPLIFIED)
def test_simplify_corpus(text: str, expected: str) -> None:
    assert simplify(parse_formula(text)) is parse_formula(expected)


NNF = [
    ("!(a Rbar b)", "!b M !a"),
    ("!(a U b)", "!a R !b"),
    ("!Y a", "Z !a"),
    ("!(a S b)", "!a T !b"),
    ("a -> b", "!a | b"),
    ("!G(a -> X b)", "F(a & X !b)"),
]


@pytest.mark.parametrize(("text", "expected"), NNF)
def test_nnf_corpus(text: str, expected: str) -> None:
    assert nnf(parse_formula(text)) is parse_formula(expected)


CLASSES = [
    ("G a", FormulaClass.SAFETY),
    ("X a", FormulaClass.SAFETY),
    ("a W b", FormulaClass.SAFETY),
    ("a Rbar b", FormulaClass.SAFETY),
    ("G((!T_red & X T_red) -> X(!T_red Rbar e_stop))", FormulaClass.SAFETY),
    ("G(a -> O b)", FormulaClass.SAFETY),
    ("F a", FormulaClass.CO_SAFETY),
    ("!G a", FormulaClass.CO_SAFETY),
    ("a U b", FormulaClass.CO_SAFETY),
    ("!(a Rbar b)", FormulaClass.CO_SAFETY),
    ("G F a", FormulaClass.GENERAL),
    ("a U G b", FormulaClass.GENERAL),
    ("a S b", FormulaClass.PAST_ONLY),
    ("H(a -> Y b)", FormulaClass.PAST_ONLY),
    ("a", FormulaClass.PAST_ONLY),
]


@pytest.mark.parametrize(("text", "expected"), CLASSES)
def test_classify(text: str, expected: FormulaClass) -> None:
    assert classify(parse_formula(text)) is expected


def test_every_rewrite_rule_keeps_meaning() -> None:
    """Each rule of the table (`hprl.ltl.transform._RULES`) on every pair of small operands
    where it applies (constants, an atom, its negation, another atom), on every lasso of
    prefix <= 1 and loop <= 2 letters over both atoms, at positions 0 to 2."""
    from itertools import product

    from hprl.ltl.formula import FALSE, TRUE, UNARY_OPS, Ap, Not, make
    from hprl.ltl.transform import _RULES

    p, q = Ap("p"), Ap("q")
    letters = [{"p": x, "q": y} for x in (False, True) for y in (False, True)]
    words = [Lasso(u, v) for n in (0, 1) for m in (1, 2)
             for u in product(letters, repeat=n) for v in product(letters, repeat=m)]
    pool = (TRUE, FALSE, p, Not(p), q)
    for op in _RULES:
        for a, b in product(pool, repeat=2):
            f = make(op, a) if op in UNARY_OPS else make(op, a, b)
            g = simplify(f)
            if g is f:
                continue
            for word, i in product(words, range(3)):
                assert holds_at(g, word, i) == holds_at(f, word, i), (f, g, word, i)
