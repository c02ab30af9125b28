"""From signal values to letters: type checks and proposition evaluation for a spec.

A property's atoms are proposition names, boolean signals and comparisons; their values
on one step come from the signals and consts. The same evaluator runs on one row of
Python scalars (online) or on whole numpy columns (offline), so both paths agree by
construction; only the checks differ in how they report the first bad row.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from hprl.ltl.errors import HprlError, quoted
from hprl.ltl.formula import BinOp, Cmp, Formula, Op, expr_names
from hprl.ltl.interpret import Interpreter
from hprl.ltl.spec import Signal, Spec

_CMP = {
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
    ">=": lambda a, b: a >= b,
    ">": lambda a, b: a > b,
}


class SignalError(HprlError, ValueError):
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
    columns' type), floats finite or infinite but not NaN (docs/traces.md), and inside the
    signal's declared range if it has one."""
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
    if not ok:
        return f"expected {kind}, got {type(value).__name__} {_shown(value)}"
    bounds = signal.bounds
    if bounds is not None and not bounds[0] <= value <= bounds[1]:  # type: ignore[operator]
        return f"{_shown(value)} is outside its declared range [{bounds[0]}, {bounds[1]}]"
    return None


def plainly_valid(signal: Signal) -> Callable[[object], bool]:
    """A fast test that accepts the plain Python values `check_value` accepts for
    `signal` (a `bool`, an `int` in int64, a `float` that is not NaN, a member's name;
    inside the declared range): where it says False, ask `check_value` why (it may still
    accept a numpy value or an int for a float). A control loop checks every value of
    every step; this keeps the check off its cost."""
    kind, bounds = signal.type.kind, signal.bounds
    lo, hi = bounds if bounds is not None else (-math.inf, math.inf)
    if kind == "bool":
        return lambda v: type(v) is bool and lo <= v <= hi
    if kind == "int":
        lo, hi = max(lo, _INT64[0]), min(hi, _INT64[1])
        return lambda v: type(v) is int and lo <= v <= hi
    if kind == "float":
        return lambda v: type(v) is float and lo <= v <= hi  # NaN fails both comparisons
    members = frozenset(signal.type.members)
    return lambda v: type(v) is str and v in members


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


class _Values:
    """The value back end: Python scalars for one row, numpy arrays for columns."""

    def __init__(self) -> None:
        self.env: Mapping[str, Any] = {}
        self.vector = False

    def number(self, value: int | float) -> Any:
        return value

    def signal(self, name: str) -> Any:
        return self.env[name]

    def member(self, name: str) -> Any:
        return name  # an enum member: compared as its string

    def negate(self, a: Any) -> Any:
        return -a

    def absolute(self, a: Any) -> Any:
        return abs(a)

    def arith(self, op: str, a: Any, b: Any, e: BinOp) -> Any:
        if op == "+":
            return a + b
        if op == "-":
            return a - b
        if op == "*":
            return a * b
        zero = np.flatnonzero(np.asarray(b) == 0)
        if zero.size:
            # columns (offline) name the first offending step; a single row has none
            where = f"step {zero[0]}: " if isinstance(b, np.ndarray) else ""
            raise SignalError(f"{where}division by zero in {e}")
        return a / b

    def compare(self, op: str, a: Any, b: Any) -> Any:
        return _CMP[op](a, b)

    def truth(self, value: bool) -> Any:
        if not self.vector:
            return value
        return np.full(len(next(iter(self.env.values()))), value)

    def logic(self, op: Op, args: list[Any]) -> Any:
        if op is Op.NOT:
            return self._not(args[0])
        a, b = args
        if op is Op.AND:
            return a & b
        if op is Op.OR:
            return a | b
        if op is Op.IMPLIES:
            return self._not(a) | b
        return a == b  # EQUIV

    def _not(self, a: Any) -> Any:
        return np.logical_not(a) if self.vector else not a


class AtomEvaluator:
    """Evaluates a spec's atoms (by atom_key) on one env: bools for a row of scalars,
    bool arrays for numpy columns (`ltl.interpret` with the value back end)."""

    def __init__(self, spec: Spec) -> None:
        self.by_key: dict[str, Formula] = {}
        for prop in spec.properties.values():
            self.by_key.update({a.atom_key: a for a in prop.formula.atoms()})
        self._values = _Values()
        self._walk = Interpreter(self._values, spec.signals, spec.consts, spec.props)

    def values(self, atoms: tuple[str, ...], env: Mapping[str, Any]) -> list[Any]:
        self._values.env = env
        self._values.vector = any(isinstance(v, np.ndarray) for v in env.values())
        return [self._walk.formula(self.by_key[k]) for k in atoms]
