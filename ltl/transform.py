"""Rewrites that keep meaning: negation normal form, simplification, classification.

Every rule here is checked against the reference semantics (`hprl.ltl.semantics`) on random
formulas and lassos by the property tests, so a wrong rule cannot hide.
"""

from __future__ import annotations

from enum import StrEnum
from functools import lru_cache

from .formula import (
    FALSE,
    FUTURE_OPS,
    TRUE,
    And,
    Formula,
    Not,
    Op,
    Or,
    make,
)

# The dual of each operator under negation: !(a op b) == (!a) dual (!b), except Rbar,
# whose dual swaps its operands: !(a Rbar b) == !(b W a) == (!b) M (!a).
_DUAL = {
    Op.AND: Op.OR, Op.OR: Op.AND,
    Op.X: Op.X, Op.F: Op.G, Op.G: Op.F,
    Op.U: Op.R, Op.R: Op.U, Op.W: Op.M, Op.M: Op.W,
    Op.Y: Op.Z, Op.Z: Op.Y, Op.O: Op.H, Op.H: Op.O,
    Op.S: Op.T, Op.T: Op.S,
}  # fmt: skip


@lru_cache(maxsize=1 << 16)
def nnf(f: Formula) -> Formula:
    """Negation normal form: `!` only on atoms; `->` and `<->` expanded.

    `Rbar` is kept as written; under a negation it becomes `M` with swapped operands.
    (Infinite-word semantics: `X` is its own dual. `Y` and `Z` are each other's dual.)
    Iterative (children first, each (subformula, polarity) once), so its stack does not
    grow with the formula's depth.
    """
    done: dict[tuple[Formula, bool], Formula] = {}
    stack = [(f, False, False)]
    while stack:
        g, neg, expanded = stack.pop()
        if (g, neg) in done:
            continue
        needs = _nnf_needs(g, neg)
        if not expanded:
            stack.append((g, neg, True))
            stack.extend((c, n, False) for c, n in needs if (c, n) not in done)
            continue
        done[(g, neg)] = _nnf_node(g, neg, [done[k] for k in needs])
    return done[(f, False)]


def _nnf_needs(f: Formula, neg: bool) -> list[tuple[Formula, bool]]:
    """The (subformula, negated?) pairs whose NNF builds the NNF of `f` (negated if `neg`)."""
    op = f.op
    if op is Op.NOT:
        return [(f.left, not neg)]
    if op is Op.IMPLIES:  # a -> b == !a | b
        return [(f.left, not neg), (f.right, neg)]
    if op is Op.EQUIV:  # a <-> b == (a & b) | (!a & !b)
        return [(f.left, False), (f.right, False), (f.left, True), (f.right, True)]
    return [(c, neg) for c in f.children]


def _nnf_node(f: Formula, neg: bool, kids: list[Formula]) -> Formula:
    op = f.op
    if op is Op.TRUE:
        return FALSE if neg else TRUE
    if op is Op.FALSE:
        return TRUE if neg else FALSE
    if op is Op.AP:
        return Not(f) if neg else f
    if op is Op.NOT:
        return kids[0]
    if op is Op.IMPLIES:
        return And(*kids) if neg else Or(*kids)
    if op is Op.EQUIV:
        a, b, not_a, not_b = kids
        return And(Or(not_a, not_b), Or(a, b)) if neg else Or(And(a, b), And(not_a, not_b))
    if op is Op.RBAR:
        return make(Op.M, kids[1], kids[0]) if neg else make(Op.RBAR, *kids)
    return make(_DUAL[op] if neg else op, *kids)


@lru_cache(maxsize=1 << 16)
def simplify(f: Formula) -> Formula:
    """Bottom-up rewriting with rules that hold on every infinite word (and at every
    position, so they are safe under past operators too). Not a decision procedure:
    it removes constants, double negations and idempotent nestings. Iterative."""
    out: dict[Formula, Formula] = {}
    for g in f.subformulas():  # children first
        out[g] = _rule(g.op, tuple(out[c] for c in g.children)) if g.children else g
    return out[f]


def _rule(op: Op, kids: tuple[Formula, ...]) -> Formula:
    a = kids[0]
    b = kids[1] if len(kids) > 1 else a
    if op is Op.NOT:
        if a is TRUE:
            return FALSE
        if a is FALSE:
            return TRUE
        if a.op is Op.NOT:
            return a.left
        return Not(a)
    if op is Op.AND:
        if FALSE in (a, b):
            return FALSE
        if a is TRUE or a is b:
            return b
        if b is TRUE:
            return a
        if _complementary(a, b):
            return FALSE
    elif op is Op.OR:
        if TRUE in (a, b):
            return TRUE
        if a is FALSE or a is b:
            return b
        if b is FALSE:
            return a
        if _complementary(a, b):
            return TRUE
    elif op is Op.IMPLIES:
        if a is FALSE or b is TRUE or a is b:
            return TRUE
        if a is TRUE:
            return b
        if b is FALSE:
            return _rule(Op.NOT, (a,))
    elif op is Op.EQUIV:
        if a is b:
            return TRUE
        if a is TRUE:
            return b
        if b is TRUE:
            return a
        if a is FALSE:
            return _rule(Op.NOT, (b,))
        if b is FALSE:
            return _rule(Op.NOT, (a,))
    elif op in (Op.X, Op.F, Op.G):
        if a in (TRUE, FALSE):
            return a
        if op is not Op.X and a.op is op:  # F F a == F a, G G a == G a
            return a
    elif op in (Op.O, Op.H):
        if a in (TRUE, FALSE):
            return a
        if a.op is op:
            return a
    elif op is Op.Y:
        if a is FALSE:
            return FALSE
    elif op is Op.Z:
        if a is TRUE:
            return TRUE
    elif op is Op.U:  # a U b
        if b in (TRUE, FALSE) or a is FALSE or a is b:
            return b
        if a is TRUE:
            return _rule(Op.F, (b,))
    elif op is Op.R:  # a R b
        if b in (TRUE, FALSE) or a is TRUE or a is b:
            return b
        if a is FALSE:
            return _rule(Op.G, (b,))
    elif op is Op.W:  # a W b
        if b is TRUE or a is TRUE:
            return TRUE
        if a is FALSE or a is b:
            return b
        if b is FALSE:
            return _rule(Op.G, (a,))
    elif op is Op.M:  # a M b == b U (a & b)
        if b is FALSE or a is FALSE:
            return FALSE
        if a is TRUE or a is b:
            return b
        if b is TRUE:
            return _rule(Op.F, (a,))
    elif op is Op.RBAR:  # a Rbar b == b W a
        if a is TRUE or b is TRUE:
            return TRUE
        if b is FALSE or a is b:
            return a
        if a is FALSE:
            return _rule(Op.G, (b,))
    elif op is Op.S:  # a S b
        if b is FALSE:
            return FALSE
        if b is TRUE or a is b or a is FALSE:
            return b
        if a is TRUE:
            return _rule(Op.O, (b,))
    elif op is Op.T:  # a T b == !(!a S !b)
        if b is TRUE:
            return TRUE
        if b is FALSE or a is b or a is TRUE:
            return b
        if a is FALSE:
            return _rule(Op.H, (b,))
    return make(op, *kids)


def _complementary(a: Formula, b: Formula) -> bool:
    return (a.op is Op.NOT and a.left is b) or (b.op is Op.NOT and b.left is a)


def normal_form(f: Formula) -> Formula:
    """What `hprl-ltl check` prints: simplified negation normal form."""
    return simplify(nnf(simplify(f)))


class FormulaClass(StrEnum):
    """Syntactic class of a property, checked in this order.

    - `past-only`: no future operator; its truth is decided by the first step.
    - `safety`: in NNF only `X G R W Rbar` over past-only subformulas (every violation has
      a finite bad prefix).
    - `co-safety`: in NNF only `X F U M` over past-only subformulas (every satisfaction has a
      finite good prefix).
    - `general`: anything else.
    A formula in both safety and co-safety fragments (e.g. `X a`) is reported as safety.
    """

    PAST_ONLY = "past-only"
    SAFETY = "safety"
    CO_SAFETY = "co-safety"
    GENERAL = "general"


_SAFETY_OPS = frozenset({Op.X, Op.G, Op.R, Op.W, Op.RBAR})
_CO_SAFETY_OPS = frozenset({Op.X, Op.F, Op.U, Op.M})


def classify(f: Formula) -> FormulaClass:
    """The syntactic class of `f` (see `FormulaClass`)."""
    if not f.has_future():
        return FormulaClass.PAST_ONLY
    future_ops = {g.op for g in _future_skeleton(nnf(f))}
    if future_ops <= _SAFETY_OPS:
        return FormulaClass.SAFETY
    if future_ops <= _CO_SAFETY_OPS:
        return FormulaClass.CO_SAFETY
    return FormulaClass.GENERAL


def _future_skeleton(f: Formula) -> list[Formula]:
    """Future-operator nodes of an NNF formula, not descending into past-only parts."""
    out: list[Formula] = []
    seen: set[Formula] = set()
    stack = [f]
    while stack:
        g = stack.pop()
        if g in seen or not g.has_future():
            continue
        seen.add(g)
        if g.op in FUTURE_OPS:
            out.append(g)
        stack.extend(g.children)
    return out
