"""Formulas as values: immutable, hash-consed, printable, comparable (after Spot).

A `Formula` is one node kind with an operator tag and children; there is no class per
operator. Construction goes through the module-level constructors (`And`, `U`, `Rbar`, ...)
which intern every node, so structurally equal formulas are the same object and equality
and hashing are O(1). `str(f)` prints text that `parse_formula` reads back to `f`.

Atoms are either a bare name (a proposition or boolean signal) or an inline comparison
between arithmetic expressions (`dist_lead < SAFE_GAP`). Arithmetic expressions are small
frozen dataclasses (`Num`, `Var`, `Neg`, `BinOp`, `Abs`); a comparison is `Cmp`.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Iterator
from dataclasses import dataclass
from enum import StrEnum
from typing import ClassVar

# ---------------------------------------------------------------------------------------
# Arithmetic expressions (inside comparison atoms and proposition definitions)


@dataclass(frozen=True, slots=True)
class Num:
    """A numeric literal; `is_int` keeps `10` and `10.0` apart for typing and printing."""

    value: float
    is_int: bool = False

    def __post_init__(self) -> None:
        # negative literals are `Neg(Num(...))`, so that printing round-trips
        if not (self.value >= 0 and self.value != float("inf")):
            raise ValueError(f"numeric literal must be finite and non-negative, got {self.value}")

    def __str__(self) -> str:
        if self.is_int:
            return str(int(self.value))
        return repr(float(self.value))


@dataclass(frozen=True, slots=True)
class Var:
    """A name inside an arithmetic expression: a signal, a const or an enum member."""

    name: str

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True, slots=True)
class Neg:
    """Unary minus."""

    arg: Expr

    def __str__(self) -> str:
        return f"-{_wrap_expr(self.arg, 3)}"


@dataclass(frozen=True, slots=True)
class BinOp:
    """`+ - * /` between two expressions."""

    op: str
    left: Expr
    right: Expr

    def __str__(self) -> str:
        prec = _EXPR_PREC[self.op]
        # left-associative: the right operand needs parentheses at equal precedence
        return f"{_wrap_expr(self.left, prec)} {self.op} {_wrap_expr(self.right, prec + 1)}"


@dataclass(frozen=True, slots=True)
class Abs:
    """`abs(e)`."""

    arg: Expr

    def __str__(self) -> str:
        return f"abs({self.arg})"


Expr = Num | Var | Neg | BinOp | Abs

_EXPR_PREC = {"+": 1, "-": 1, "*": 2, "/": 2}


def _expr_prec(e: Expr) -> int:
    if isinstance(e, BinOp):
        return _EXPR_PREC[e.op]
    if isinstance(e, Neg):
        return 3
    return 4


def _wrap_expr(e: Expr, min_prec: int) -> str:
    text = str(e)
    return f"({text})" if _expr_prec(e) < min_prec else text


@dataclass(frozen=True, slots=True)
class Cmp:
    """A comparison atom `left op right` with op in `< <= == != >= >`."""

    op: str
    left: Expr
    right: Expr

    OPS: ClassVar[tuple[str, ...]] = ("<", "<=", "==", "!=", ">=", ">")

    def __str__(self) -> str:
        return f"{self.left} {self.op} {self.right}"


def expr_names(e: Expr) -> Iterator[str]:
    """Every name an expression mentions, in order of appearance."""
    if isinstance(e, Var):
        yield e.name
    elif isinstance(e, Neg | Abs):
        yield from expr_names(e.arg)
    elif isinstance(e, BinOp):
        yield from expr_names(e.left)
        yield from expr_names(e.right)


# ---------------------------------------------------------------------------------------
# Formulas


class Op(StrEnum):
    """Operator tags. The value is the canonical ASCII spelling."""

    TRUE = "true"
    FALSE = "false"
    AP = "ap"
    NOT = "!"
    AND = "&"
    OR = "|"
    IMPLIES = "->"
    EQUIV = "<->"
    X = "X"
    F = "F"
    G = "G"
    U = "U"
    R = "R"
    W = "W"
    M = "M"
    RBAR = "Rbar"
    Y = "Y"
    Z = "Z"
    O = "O"  # noqa: E741 - the operator's name
    H = "H"
    S = "S"
    T = "T"


UNARY_OPS = frozenset({Op.NOT, Op.X, Op.F, Op.G, Op.Y, Op.Z, Op.O, Op.H})
BOOL_BINARY_OPS = frozenset({Op.AND, Op.OR, Op.IMPLIES, Op.EQUIV})
TEMPORAL_BINARY_OPS = frozenset({Op.U, Op.R, Op.W, Op.M, Op.RBAR, Op.S, Op.T})
BINARY_OPS = BOOL_BINARY_OPS | TEMPORAL_BINARY_OPS
PAST_OPS = frozenset({Op.Y, Op.Z, Op.O, Op.H, Op.S, Op.T})
FUTURE_OPS = frozenset({Op.X, Op.F, Op.G, Op.U, Op.R, Op.W, Op.M, Op.RBAR})

Atom = str | Cmp

# Printing levels, loosest (0) to tightest (4); see docs/syntax.md.
_LEVEL = {Op.IMPLIES: 0, Op.EQUIV: 0, Op.OR: 1, Op.AND: 2}
_TEMPORAL_LEVEL = 3
_UNARY_LEVEL = 4


class Formula:
    """An LTL formula with past operators. Build with the constructors, never directly."""

    __slots__ = ("__weakref__", "_hash", "atom", "children", "op")

    _table: ClassVar[weakref.WeakValueDictionary[tuple[object, ...], Formula]] = (
        weakref.WeakValueDictionary()
    )
    _lock: ClassVar[threading.Lock] = threading.Lock()

    op: Op
    children: tuple[Formula, ...]
    atom: Atom | None
    _hash: int

    def __new__(
        cls, op: Op, children: tuple[Formula, ...] = (), atom: Atom | None = None
    ) -> Formula:
        key = (op, children, atom)
        with cls._lock:
            node = cls._table.get(key)
            if node is None:
                node = object.__new__(cls)
                object.__setattr__(node, "op", op)
                object.__setattr__(node, "children", children)
                object.__setattr__(node, "atom", atom)
                object.__setattr__(node, "_hash", hash(key))
                cls._table[key] = node
        return node

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("Formula is immutable")

    def __reduce__(self) -> tuple[object, ...]:
        # unpickling must go through the intern table again
        return (Formula, (self.op, self.children, self.atom))

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        return self is other

    def __lt__(self, other: Formula) -> bool:
        """A total order (by printed text) so sets of formulas sort deterministically."""
        return (str(self), self.op.value) < (str(other), other.op.value)

    def __repr__(self) -> str:
        return f"Formula({str(self)!r})"

    def __str__(self) -> str:
        text = _print(self)
        assert text is not None
        return text

    def text(self, limit: int) -> str | None:
        """`str(self)` when it is at most `limit` characters long, else None (cheaply:
        `nnf` of nested `<->` shares subformulas, and its text grows exponentially)."""
        return _print(self, limit)

    # -- structure ------------------------------------------------------------------

    @property
    def left(self) -> Formula:
        return self.children[0]

    @property
    def right(self) -> Formula:
        return self.children[1]

    def subformulas(self) -> Iterator[Formula]:
        """All distinct subformulas, children before parents (post-order)."""
        seen: set[Formula] = set()
        stack: list[tuple[Formula, bool]] = [(self, False)]
        while stack:
            node, expanded = stack.pop()
            if node in seen:
                continue
            if expanded:
                seen.add(node)
                yield node
            else:
                stack.append((node, True))
                stack.extend((c, False) for c in reversed(node.children) if c not in seen)

    def atoms(self) -> list[Formula]:
        """The atomic propositions, sorted by their printed text."""
        return sorted({f for f in self.subformulas() if f.op is Op.AP})

    def size(self) -> int:
        """Number of nodes of the formula tree (shared subformulas counted once)."""
        return sum(1 for _ in self.subformulas())

    def has_past(self) -> bool:
        return any(f.op in PAST_OPS for f in self.subformulas())

    def has_future(self) -> bool:
        return any(f.op in FUTURE_OPS for f in self.subformulas())

    def is_temporal(self) -> bool:
        return self.has_past() or self.has_future()

    def past_depth(self) -> int:
        """Maximal nesting of past operators (drives the lasso unrolling of the oracle)."""
        depth: dict[Formula, int] = {}
        for f in self.subformulas():
            inner = max((depth[c] for c in f.children), default=0)
            depth[f] = inner + (1 if f.op in PAST_OPS else 0)
        return depth[self]

    @property
    def atom_key(self) -> str:
        """The name under which an atom is read from a valuation (its printed text)."""
        if self.op is not Op.AP:
            raise ValueError(f"{self} is not an atom")
        return str(self.atom)


# ---------------------------------------------------------------------------------------
# Constructors: the only way to build formulas. No simplification happens here, so the
# tree is exactly what was written; `hprl.ltl.transform.simplify` rewrites.

TRUE = Formula(Op.TRUE)
FALSE = Formula(Op.FALSE)


def Ap(atom: Atom) -> Formula:
    """An atomic proposition: a name or a comparison."""
    if isinstance(atom, str) and not atom:
        raise ValueError("empty atom name")
    return Formula(Op.AP, (), atom)


def Not(a: Formula) -> Formula:
    return Formula(Op.NOT, (a,))


def And(a: Formula, b: Formula) -> Formula:
    return Formula(Op.AND, (a, b))


def Or(a: Formula, b: Formula) -> Formula:
    return Formula(Op.OR, (a, b))


def Implies(a: Formula, b: Formula) -> Formula:
    return Formula(Op.IMPLIES, (a, b))


def Equiv(a: Formula, b: Formula) -> Formula:
    return Formula(Op.EQUIV, (a, b))


def X(a: Formula) -> Formula:
    return Formula(Op.X, (a,))


def F(a: Formula) -> Formula:
    return Formula(Op.F, (a,))


def G(a: Formula) -> Formula:
    return Formula(Op.G, (a,))


def U(a: Formula, b: Formula) -> Formula:
    return Formula(Op.U, (a, b))


def R(a: Formula, b: Formula) -> Formula:
    return Formula(Op.R, (a, b))


def W(a: Formula, b: Formula) -> Formula:
    return Formula(Op.W, (a, b))


def M(a: Formula, b: Formula) -> Formula:
    return Formula(Op.M, (a, b))


def Rbar(a: Formula, b: Formula) -> Formula:
    """The paper's modified release: `a Rbar b` == `b W a`."""
    return Formula(Op.RBAR, (a, b))


def Y(a: Formula) -> Formula:
    return Formula(Op.Y, (a,))


def Z(a: Formula) -> Formula:
    return Formula(Op.Z, (a,))


def O(a: Formula) -> Formula:  # noqa: E743 - the operator's name
    return Formula(Op.O, (a,))


def H(a: Formula) -> Formula:
    return Formula(Op.H, (a,))


def S(a: Formula, b: Formula) -> Formula:
    return Formula(Op.S, (a, b))


def T(a: Formula, b: Formula) -> Formula:
    return Formula(Op.T, (a, b))


def make(op: Op, *children: Formula) -> Formula:
    """Rebuild a node of kind `op` over new children (used by rewriters)."""
    if op in (Op.TRUE, Op.FALSE, Op.AP):
        raise ValueError("leaves are built with TRUE, FALSE or Ap")
    arity = 1 if op in UNARY_OPS else 2
    if len(children) != arity:
        raise ValueError(f"{op.value} takes {arity} operand(s)")
    return Formula(op, tuple(children))


# ---------------------------------------------------------------------------------------
# Printer. Binary operators are right-associative at every level (as the grammar), so a
# left operand at the same level is parenthesised and a right operand is not.


def _level(f: Formula) -> int:
    if f.op in _LEVEL:
        return _LEVEL[f.op]
    if f.op in TEMPORAL_BINARY_OPS:
        return _TEMPORAL_LEVEL
    if f.op in UNARY_OPS:
        return _UNARY_LEVEL
    return _UNARY_LEVEL + 1  # atoms and constants


def _print(f: Formula, limit: int | None = None) -> str | None:
    """Children first over the distinct subformulas, so the stack stays flat. With a
    `limit`, None as soon as a subformula's text is longer (the whole text is at least as
    long), so a formula that shares subformulas never prints exponentially long text."""
    text: dict[Formula, str] = {}
    for g in f.subformulas():
        text[g] = _print_node(g, text)
        if limit is not None and len(text[g]) > limit:
            return None
    return text[f]


def _print_node(f: Formula, text: dict[Formula, str]) -> str:
    if f.op is Op.TRUE:
        return "true"
    if f.op is Op.FALSE:
        return "false"
    if f.op is Op.AP:
        return str(f.atom)
    if f.op in UNARY_OPS:
        # a comparison operand gets parentheses for the reader: `!(x < 3)`, not `!x < 3`
        arg = f.left
        inner = f"({arg.atom})" if isinstance(arg.atom, Cmp) else _wrap(arg, _UNARY_LEVEL, text)
        space = "" if f.op is Op.NOT or inner.startswith("(") else " "
        return f"{f.op.value}{space}{inner}"
    level = _level(f)
    left = _wrap(f.left, level + 1, text)
    right = _wrap(f.right, level, text)
    return f"{left} {f.op.value} {right}"


def _wrap(f: Formula, min_level: int, text: dict[Formula, str]) -> str:
    return f"({text[f]})" if _level(f) < min_level else text[f]
