"""From signal values to letters: type checks and proposition evaluation for a spec.

A property's atoms are proposition names, boolean signals and comparisons; their values
on one step come from the signals and consts. The same evaluator runs on one row of
Python scalars (online) or on whole numpy columns (offline), so both paths agree by
construction; only the checks differ in how they report the first bad row.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from hprl.ltl.errors import quoted
from hprl.ltl.formula import Abs, BinOp, Cmp, Expr, Formula, Neg, Num, Op, Var, expr_names
from hprl.ltl.spec import Signal, Spec

_CMP = {
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
    ">=": lambda a, b: a >= b,
    ">": lambda a, b: a > b,
}


class SignalError(ValueError):
    """A row or column that does not fit the spec's declared signals."""


def signals_used(spec: Spec, formulas: list[Formula]) -> list[str]:
    """The signals the formulas read (through propositions), in declaration order."""
    used: set[str] = set()
    seen: set[str] = set()

    def visit(f: Formula) -> None:
        for a in f.atoms():
            atom = a.atom
            if isinstance(atom, Cmp):
                used.update(n for n in (*expr_names(atom.left), *expr_names(atom.right))
                            if n in spec.signals)
            elif atom is None:
                continue
            elif atom in spec.props and atom not in seen:
                seen.add(atom)
                visit(spec.props[atom].formula)
            elif atom in spec.signals:
                used.add(atom)

    for f in formulas:
        visit(f)
    return [name for name in spec.signals if name in used]


_INT64 = (-(2**63), 2**63 - 1)


def check_value(signal: Signal, value: object) -> str | None:
    """Why `value` is not a valid value of `signal`, or None. Ints are int64 (the offline
    columns' type), floats finite or infinite but not NaN (docs/traces.md)."""
    kind = signal.type.kind
    if kind == "bool":
        ok = isinstance(value, bool | np.bool_)
    elif kind == "int":
        ok = isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
        if ok and not _INT64[0] <= int(value) <= _INT64[1]:  # type: ignore[call-overload]
            return f"integer {_shown(value)} is out of the int64 range"
    elif kind == "float":
        ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(
            value, bool | np.bool_)
        if ok:
            try:
                number = float(value)  # type: ignore[arg-type]
            except OverflowError:
                return f"{_shown(value)} is out of the float range"
            if math.isnan(number):
                return "NaN is not a value"
    else:
        if isinstance(value, str) and value in signal.type.members:
            return None
        return f"{_shown(value)} is not one of {{{', '.join(signal.type.members)}}}"
    return None if ok else f"expected {kind}, got {type(value).__name__} {_shown(value)}"


def _shown(value: object) -> str:
    """A short printable form: long strings and ints are cut in the middle (`str` of an
    int beyond 4300 digits even raises)."""
    if isinstance(value, int) and value.bit_length() > 14_000:
        return f"an integer of about {int(value.bit_length() * math.log10(2))} digits"
    return quoted(value) if isinstance(value, str) else quoted(str(value))[1:-1]


def check_row(spec: Spec, needed: list[str], row: Mapping[str, object]) -> None:
    """Raise `SignalError` for an unknown name, a missing signal or a mistyped value."""
    for name, value in row.items():
        if name not in spec.signals:
            raise SignalError(f"unknown signal {name!r}")
        problem = check_value(spec.signals[name], value)
        if problem:
            raise SignalError(f"signal {name!r}: {problem}")
    for name in needed:
        if name not in row:
            raise SignalError(f"missing signal {name!r}")


class AtomEvaluator:
    """Evaluates a spec's atoms (by atom_key) on one env: bools for a row of scalars,
    bool arrays for numpy columns."""

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.by_key: dict[str, Formula] = {}
        for prop in spec.properties.values():
            self.by_key.update({a.atom_key: a for a in prop.formula.atoms()})
        self.env: Mapping[str, Any] = {}
        self.vector = False

    def values(self, atoms: tuple[str, ...], env: Mapping[str, Any]) -> list[Any]:
        self.env = env
        self.vector = any(isinstance(v, np.ndarray) for v in env.values())
        return [self.formula(self.by_key[k]) if k in self.by_key else self.name(k) for k in atoms]

    def name(self, name: str) -> Any:
        if name in self.spec.props:
            return self.formula(self.spec.props[name].formula)
        return self.env[name]

    def formula(self, f: Formula) -> Any:
        op = f.op
        if op is Op.TRUE or op is Op.FALSE:
            return self._const(op is Op.TRUE)
        if op is Op.AP:
            atom = f.atom
            if isinstance(atom, Cmp):
                return _CMP[atom.op](self.expr(atom.left), self.expr(atom.right))
            assert isinstance(atom, str)
            return self.name(atom)
        a = self.formula(f.left)
        if op is Op.NOT:
            return np.logical_not(a) if self.vector else not a
        b = self.formula(f.right)
        if op is Op.AND:
            return a & b
        if op is Op.OR:
            return a | b
        if op is Op.IMPLIES:
            return (np.logical_not(a) if self.vector else not a) | b
        if op is Op.EQUIV:
            return a == b
        raise ValueError(f"temporal operator {op.value} in a proposition")

    def _const(self, value: bool) -> Any:
        if not self.vector:
            return value
        n = len(next(iter(self.env.values())))
        return np.full(n, value)

    def expr(self, e: Expr) -> Any:
        if isinstance(e, Num):
            return int(e.value) if e.is_int else e.value
        if isinstance(e, Var):
            if e.name in self.spec.signals:
                return self.env[e.name]
            if e.name in self.spec.consts:
                return self.spec.consts[e.name].value
            return e.name  # an enum member: compared as its string
        if isinstance(e, Neg):
            return -self.expr(e.arg)
        if isinstance(e, Abs):
            return abs(self.expr(e.arg))
        assert isinstance(e, BinOp)
        a, b = self.expr(e.left), self.expr(e.right)
        if e.op == "+":
            return a + b
        if e.op == "-":
            return a - b
        if e.op == "*":
            return a * b
        zero = np.flatnonzero(np.asarray(b) == 0)
        if zero.size:
            # columns (offline) name the first offending step; a single row has none
            where = f"step {zero[0]}: " if isinstance(b, np.ndarray) else ""
            raise SignalError(f"{where}division by zero in {e}")
        return a / b


def letters(values: list[Any]) -> Any:
    """Pack atom values (bit i = atom i) into one letter: an int or an int64 array."""
    if values and isinstance(values[0], np.ndarray):
        out = np.zeros(len(values[0]), dtype=np.int64)
        for i, v in enumerate(values):
            out |= np.asarray(v, dtype=np.int64) << i
        return out
    return sum(1 << i for i, v in enumerate(values) if v)
