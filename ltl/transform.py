"""Rewrites that keep meaning: negation normal form, simplification, classification.

Every rule here is checked against the reference semantics (`hprl.ltl.semantics`) on random
formulas and lassos by the property tests, so a wrong rule cannot hide.
"""

from __future__ import annotations

from collections.abc import Callable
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


#: The rewrite rules of `simplify`, per operator: tried in order, the first whose condition
#: holds (any of those joined by `or`) gives the result. `a` and `b` are the simplified
#: operands (`b` is `a` for a unary operator). Conditions: `a=true`, `a=b` (the same
#: formula), `a=!b` (one is the negation of the other), `a=!_` (a is a negation), `a=op _`
#: (a has this rule's operator: F F a == F a). Results: a constant, an operand, `a.left`
#: (under a's negation), or an operator applied to an operand (itself simplified).
_RULES: dict[Op, tuple[str, ...]] = {
    Op.NOT: ("a=true -> false", "a=false -> true", "a=!_ -> a.left"),
    Op.AND: ("a=false or b=false -> false", "a=true or a=b -> b", "b=true -> a",
             "a=!b -> false"),
    Op.OR: ("a=true or b=true -> true", "a=false or a=b -> b", "b=false -> a",
            "a=!b -> true"),
    Op.IMPLIES: ("a=false or b=true or a=b -> true", "a=true -> b", "b=false -> !a"),
    Op.EQUIV: ("a=b -> true", "a=true -> b", "b=true -> a", "a=false -> !b",
               "b=false -> !a"),
    Op.X: ("a=true or a=false -> a",),
    Op.F: ("a=true or a=false -> a", "a=op _ -> a"),
    Op.G: ("a=true or a=false -> a", "a=op _ -> a"),
    Op.O: ("a=true or a=false -> a", "a=op _ -> a"),
    Op.H: ("a=true or a=false -> a", "a=op _ -> a"),
    Op.Y: ("a=false -> false",),
    Op.Z: ("a=true -> true",),
    Op.U: ("b=true or b=false or a=false or a=b -> b", "a=true -> F b"),
    Op.R: ("b=true or b=false or a=true or a=b -> b", "a=false -> G b"),
    Op.W: ("b=true or a=true -> true", "a=false or a=b -> b", "b=false -> G a"),
    Op.M: ("b=false or a=false -> false", "a=true or a=b -> b", "b=true -> F a"),  # b U (a & b)
    Op.RBAR: ("a=true or b=true -> true", "b=false or a=b -> a", "a=false -> G b"),  # b W a
    Op.S: ("b=false -> false", "b=true or a=b or a=false -> b", "a=true -> O b"),
    Op.T: ("b=true -> true", "b=false or a=b or a=true -> b", "a=false -> H b"),  # !(!a S !b)
}  # fmt: skip

Condition = Callable[[Op, Formula, Formula], bool]
Result = Callable[[Formula, Formula], Formula]

_CONDITIONS: dict[str, Condition] = {
    "a=true": lambda op, a, b: a is TRUE,
    "a=false": lambda op, a, b: a is FALSE,
    "b=true": lambda op, a, b: b is TRUE,
    "b=false": lambda op, a, b: b is FALSE,
    "a=b": lambda op, a, b: a is b,
    "a=!b": lambda op, a, b: _complementary(a, b),
    "a=!_": lambda op, a, b: a.op is Op.NOT,
    "a=op _": lambda op, a, b: a.op is op,
}
def _apply(op: Op, operand: str) -> Result:
    """The result `op a` (or `op b`), simplified again."""
    if operand == "a":
        return lambda a, b: _rule(op, (a,))
    return lambda a, b: _rule(op, (b,))


_RESULTS: dict[str, Result] = {
    "true": lambda a, b: TRUE,
    "false": lambda a, b: FALSE,
    "a": lambda a, b: a,
    "b": lambda a, b: b,
    "a.left": lambda a, b: a.left,
    "!a": _apply(Op.NOT, "a"), "!b": _apply(Op.NOT, "b"),
    "F a": _apply(Op.F, "a"), "F b": _apply(Op.F, "b"),
    "G a": _apply(Op.G, "a"), "G b": _apply(Op.G, "b"),
    "O b": _apply(Op.O, "b"), "H b": _apply(Op.H, "b"),
}  # fmt: skip


def _compiled(rule: str) -> tuple[tuple[Condition, ...], Result]:
    when, then = rule.split(" -> ")
    return tuple(_CONDITIONS[c] for c in when.split(" or ")), _RESULTS[then]


_COMPILED = {op: tuple(_compiled(r) for r in rules) for op, rules in _RULES.items()}


def _rule(op: Op, kids: tuple[Formula, ...]) -> Formula:
    """One node of `simplify`: the first rule of `_RULES` that applies, else the node."""
    a = kids[0]
    b = kids[1] if len(kids) > 1 else a
    for conditions, result in _COMPILED.get(op, ()):
        if any(holds(op, a, b) for holds in conditions):
            return result(a, b)
    return make(op, *kids)


def _complementary(a: Formula, b: Formula) -> bool:
    return (a.op is Op.NOT and a.left is b) or (b.op is Op.NOT and b.left is a)


def normal_form(f: Formula) -> Formula:
    """What `hprl-ltl check --nnf` prints: simplified negation normal form."""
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
