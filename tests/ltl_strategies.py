"""Hypothesis strategies for formulas, expressions and lassos (shared by the LTL tests)."""

from __future__ import annotations

from hypothesis import strategies as st

from hprl.ltl import formula as fm
from hprl.ltl.formula import Formula, Op
from hprl.ltl.semantics import Lasso

ATOMS = ("a", "b", "c")
UNARY = sorted(fm.UNARY_OPS, key=lambda o: o.value)
BINARY = sorted(fm.BINARY_OPS, key=lambda o: o.value)
FUTURE_ONLY_UNARY = [o for o in UNARY if o not in fm.PAST_OPS]
FUTURE_ONLY_BINARY = [o for o in BINARY if o not in fm.PAST_OPS]


def formulas(*, past: bool = True, max_leaves: int = 12) -> st.SearchStrategy[Formula]:
    """Random formulas over a, b, c with every operator (past ones optional)."""
    leaves = st.sampled_from([fm.Ap(a) for a in ATOMS] + [fm.TRUE, fm.FALSE])
    unary = UNARY if past else FUTURE_ONLY_UNARY
    binary = BINARY if past else FUTURE_ONLY_BINARY

    def extend(children: st.SearchStrategy[Formula]) -> st.SearchStrategy[Formula]:
        return st.one_of(
            st.builds(lambda op, a: fm.make(op, a), st.sampled_from(unary), children),
            st.builds(
                lambda op, a, b: fm.make(op, a, b), st.sampled_from(binary), children, children
            ),
        )

    return st.recursive(leaves, extend, max_leaves=max_leaves)


NAMES = st.sampled_from(["x", "y", "dist", "SAFE_GAP", "v_2"])
NUMBERS = st.builds(
    lambda v, is_int: fm.Num(float(int(v)) if is_int else v, is_int),
    st.floats(min_value=0, max_value=1e6, allow_nan=False, allow_infinity=False),
    st.booleans(),
)


def exprs() -> st.SearchStrategy[fm.Expr]:
    leaves: st.SearchStrategy[fm.Expr] = st.one_of(st.builds(fm.Var, NAMES), NUMBERS)
    return st.recursive(
        leaves,
        lambda kids: st.one_of(
            st.builds(fm.Neg, kids),
            st.builds(fm.Abs, kids),
            st.builds(fm.BinOp, st.sampled_from(["+", "-", "*", "/"]), kids, kids),
        ),
        max_leaves=6,
    )


def formulas_with_comparisons() -> st.SearchStrategy[Formula]:
    """Formulas whose atoms include inline comparisons (for printer round trips)."""
    cmp_atoms = st.builds(
        lambda op, a, b: fm.Ap(fm.Cmp(op, a, b)), st.sampled_from(fm.Cmp.OPS), exprs(), exprs()
    )
    leaves = st.one_of(st.sampled_from([fm.Ap(a) for a in ATOMS] + [fm.TRUE]), cmp_atoms)
    return st.recursive(
        leaves,
        lambda kids: st.one_of(
            st.builds(lambda op, a: fm.make(op, a), st.sampled_from(UNARY), kids),
            st.builds(lambda op, a, b: fm.make(op, a, b), st.sampled_from(BINARY), kids, kids),
        ),
        max_leaves=10,
    )


LETTERS = st.builds(
    lambda bits: {a: bool(bits >> i & 1) for i, a in enumerate(ATOMS)}, st.integers(0, 7)
)


def lassos(max_prefix: int = 3, max_loop: int = 3) -> st.SearchStrategy[Lasso]:
    return st.builds(
        Lasso,
        st.lists(LETTERS, max_size=max_prefix),
        st.lists(LETTERS, min_size=1, max_size=max_loop),
    )


__all__ = ["Op", "formulas", "formulas_with_comparisons", "lassos"]
