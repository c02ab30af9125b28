"""One walk over a spec's atoms and expressions, several back ends.

A property's atoms are proposition names, boolean signals and comparisons; evaluating one
(on a step's values, on numpy columns), printing it as Python for a generated monitor or
a Nagini contract, or computing a const exactly is the same walk: propositions are
inlined, consts become their checked values, enum members their names. Only what a
number, a signal or an operator *is* differs, and that is the back end's business.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Generic, Protocol, TypeVar

from .formula import Abs, BinOp, Cmp, Expr, Formula, Neg, Num, Op, Var

T = TypeVar("T")


class ExprBackend(Protocol[T]):
    """What walking an expression needs (T: a value, an array, a source string...)."""

    def number(self, value: int | float) -> T: ...
    def signal(self, name: str) -> T: ...
    def member(self, name: str) -> T: ...
    def negate(self, a: T) -> T: ...
    def absolute(self, a: T) -> T: ...
    def arith(self, op: str, a: T, b: T, e: BinOp) -> T: ...


class Backend(ExprBackend[T], Protocol[T]):
    """What walking a proposition needs besides."""

    def compare(self, op: str, a: T, b: T) -> T: ...
    def truth(self, value: bool) -> T: ...
    def logic(self, op: Op, args: list[T]) -> T: ...


class ConstLike(Protocol):
    @property
    def value(self) -> int | float: ...
    @property
    def is_int(self) -> bool: ...


class PropLike(Protocol):
    @property
    def formula(self) -> Formula: ...


_LOGIC = frozenset({Op.NOT, Op.AND, Op.OR, Op.IMPLIES, Op.EQUIV})


class ExprWalk(Generic[T]):
    """Walks expressions: numbers, signals, consts (as their values), enum members."""

    def __init__(self, backend: ExprBackend[T], signals: Mapping[str, object],
                 consts: Mapping[str, ConstLike]) -> None:
        self.backend = backend
        self.signals = signals
        self.consts = consts

    def expr(self, e: Expr) -> T:
        b = self.backend
        if isinstance(e, Num):
            return b.number(int(e.value) if e.is_int else e.value)
        if isinstance(e, Var):
            if e.name in self.signals:
                return b.signal(e.name)
            if e.name in self.consts:
                c = self.consts[e.name]
                return b.number(int(c.value) if c.is_int else c.value)
            return b.member(e.name)
        if isinstance(e, Neg):
            return b.negate(self.expr(e.arg))
        if isinstance(e, Abs):
            return b.absolute(self.expr(e.arg))
        assert isinstance(e, BinOp)
        return b.arith(e.op, self.expr(e.left), self.expr(e.right), e)


class Interpreter(ExprWalk[T]):
    """Walks formulas without temporal operators too, propositions inlined."""

    def __init__(self, backend: Backend[T], signals: Mapping[str, object],
                 consts: Mapping[str, ConstLike], props: Mapping[str, PropLike]) -> None:
        super().__init__(backend, signals, consts)
        self.logic_backend = backend
        self.props = props

    def formula(self, f: Formula) -> T:
        b = self.logic_backend
        op = f.op
        if op is Op.TRUE or op is Op.FALSE:
            return b.truth(op is Op.TRUE)
        if op is Op.AP:
            atom = f.atom
            if isinstance(atom, Cmp):
                return b.compare(atom.op, self.expr(atom.left), self.expr(atom.right))
            assert isinstance(atom, str)
            if atom in self.props:
                return self.formula(self.props[atom].formula)
            return b.signal(atom)
        if op not in _LOGIC:
            raise ValueError(f"temporal operator {op.value} in a proposition")
        return b.logic(op, [self.formula(c) for c in f.children])
