"""What a shield's atoms read, and which of their combinations can happen (z3).

An atom of a property (a proposition, a boolean signal, a comparison) is an *observation
atom* when it reads only observed signals (and consts), a *control atom* when it reads only
controls. The environment picks the observation letter, the shield the control letter; an
atom that mixes both cannot be assigned to either player and is refused for shielding (it
stays fine for monitoring).

Not every letter can happen: `e_stop` is `e_stop_lon && e_stop_lat`, so a control letter
with `e_stop` true and `e_stop_lon` false is impossible, and `light == red` excludes
`light == green`. The feasible letters of each player, and for each feasible control letter
a *witness* (control values that make exactly those atoms true), come from z3 over the
proposition definitions: the `ltl.interpret` walk with a z3 back end.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import z3

from hprl.ltl.errors import HprlError
from hprl.ltl.formula import Abs, BinOp, Cmp, Expr, Formula, Neg, Op, expr_names
from hprl.ltl.interpret import Interpreter
from hprl.ltl.spec import Signal, Spec
from hprl.monitors.signals import signals_used

MAX_PLAYER_ATOMS = 16  # feasible letters are enumerated: 2^16 at most per player


class ShieldError(HprlError, ValueError):
    """A spec a shield cannot be built for; the message says why (and for what)."""


@dataclass(frozen=True)
class AtomSplit:
    """Each atom key of the shielded properties, by player."""

    observation: tuple[str, ...]
    control: tuple[str, ...]
    formulas: Mapping[str, Formula]  # atom key -> the atom


def _arithmetic(spec: Spec, atom: Formula) -> str | None:
    """The first arithmetic on a signal in `atom` or the propositions it reads (`x + 1.0`,
    `x - x`), as written; None when every comparison is of a signal or constant with a
    signal or constant (a negation or `abs` of one included: IEEE does those exactly)."""

    def computed(e: Expr) -> Expr | None:
        if isinstance(e, BinOp):
            return e if any(n in spec.signals for n in expr_names(e)) else None
        return computed(e.arg) if isinstance(e, Neg | Abs) else None

    todo, seen = [atom], set()
    while todo:
        for a in todo.pop().atoms():
            if isinstance(a.atom, Cmp):
                found = computed(a.atom.left) or computed(a.atom.right)
                if found is not None:
                    return str(found)
            elif isinstance(a.atom, str) and a.atom in spec.props and a.atom not in seen:
                seen.add(a.atom)
                todo.append(spec.props[a.atom].formula)
    return None


def split_atoms(spec: Spec, properties: list[str]) -> AtomSplit:
    formulas: dict[str, Formula] = {}
    for name in properties:
        for a in spec.properties[name].formula.atoms():
            formulas.setdefault(a.atom_key, a)
    obs: list[str] = []
    ctrl: list[str] = []
    for key, atom in sorted(formulas.items()):
        read = signals_used(spec, [atom])
        kinds = {spec.signals[n].is_control for n in read}
        owner = next(p for p in properties if any(
            a.atom_key == key for a in spec.properties[p].formula.atoms()))
        if kinds == {True, False}:
            raise ShieldError(
                f"property {owner!r}: atom {key!r} reads observations "
                f"({', '.join(sorted(n for n in read if not spec.signals[n].is_control))}) and "
                f"controls ({', '.join(sorted(n for n in read if spec.signals[n].is_control))})"
                ": a shield needs every atom to be the environment's or the controller's "
                "(monitoring it is fine)")
        computed = _arithmetic(spec, atom)
        if computed is not None:
            raise ShieldError(
                f"property {owner!r}: atom {key!r} computes {computed}: a shield's proof and "
                "synthesis take floats as reals, Python rounds each operation, so a shield "
                "takes only comparisons of signals and constants (monitoring it is fine)")
        (ctrl if kinds == {True} else obs).append(key)
    for player, keys in (("observation", obs), ("control", ctrl)):
        if len(keys) > MAX_PLAYER_ATOMS:
            raise ShieldError(f"{len(keys)} {player} atoms: a shield takes at most "
                              f"{MAX_PLAYER_ATOMS} per player")
    return AtomSplit(tuple(obs), tuple(ctrl), formulas)


class _Z3:
    """The z3 back end of `ltl.interpret`: signals as z3 constants of their type (floats
    are reals: NaN and infinities are not values of a signal), enum members as indices,
    declared ranges as constraints (`domain`)."""

    def __init__(self, spec: Spec, ctx: Any) -> None:
        self.spec = spec
        self.ctx = ctx
        self.vars: dict[str, Any] = {}
        self.domain: list[Any] = []
        for name, sig in spec.signals.items():
            kind = sig.type.kind
            if kind == "bool":
                v = z3.Bool(name, ctx)
            elif kind == "float":
                v = z3.Real(name, ctx)
            else:
                v = z3.Int(name, ctx)
            self.vars[name] = v
            self.domain += self.domain_of(name, v)
        self._member = {m: i for s in spec.signals.values() for i, m in enumerate(s.type.members)}

    def domain_of(self, name: str, v: Any) -> list[Any]:
        """What a value `v` of signal `name` satisfies: an enum index in range, a number
        inside the declared range."""
        sig = self.spec.signals[name]
        if sig.type.kind == "enum":
            return [v >= 0, v < len(sig.type.members)]
        if sig.typed_bounds is None:
            return []
        lo, hi = (self.number(b) for b in sig.typed_bounds)
        return [v >= lo, v <= hi]

    def number(self, value: int | float) -> Any:
        return (z3.IntVal(value, self.ctx) if isinstance(value, int)
                else z3.RealVal(Fraction(value), self.ctx))

    def signal(self, name: str) -> Any:
        return self.vars[name]

    def member(self, name: str) -> Any:
        return z3.IntVal(self._member[name], self.ctx)

    def negate(self, a: Any) -> Any:
        return -a

    def absolute(self, a: Any) -> Any:
        return z3.If(a >= 0, a, -a)

    def arith(self, op: str, a: Any, b: Any, e: BinOp) -> Any:
        return a + b if op == "+" else a - b if op == "-" else a * b if op == "*" else a / b

    def compare(self, op: str, a: Any, b: Any) -> Any:
        return {"<": a < b, "<=": a <= b, "==": a == b, "!=": a != b, ">=": a >= b,
                ">": a > b}[op]

    def truth(self, value: bool) -> Any:
        return z3.BoolVal(value, self.ctx)

    def logic(self, op: Op, args: list[Any]) -> Any:
        if op is Op.NOT:
            return z3.Not(args[0])
        a, b = args
        if op is Op.AND:
            return z3.And(a, b)
        if op is Op.OR:
            return z3.Or(a, b)
        if op is Op.IMPLIES:
            return z3.Implies(a, b)
        return a == b  # EQUIV


@dataclass(frozen=True)
class Feasible:
    """The letters (bitmasks over `atoms`) some values of the player's signals realise,
    each with such values: `witness[letter]` maps signal name -> value."""

    atoms: tuple[str, ...]
    letters: tuple[int, ...]
    witness: Mapping[int, Mapping[str, object]]


def feasible_letters(spec: Spec, atoms: tuple[str, ...],
                     formulas: Mapping[str, Formula]) -> Feasible:
    """Every realisable letter of these atoms, with a witness (z3 AllSAT, blocking each
    letter found). A fresh z3 context each time: the same spec gives the same witnesses,
    so the generated shield is reproducible byte for byte."""
    ctx = z3.Context()
    back = _Z3(spec, ctx)
    walk = Interpreter(back, spec.signals, spec.consts, spec.props)
    truth = [z3.Bool(f"atom{i}", ctx) for i in range(len(atoms))]
    solver = z3.Solver(ctx=ctx)
    solver.add(*back.domain)
    for t, key in zip(truth, atoms, strict=True):
        solver.add(t == walk.formula(formulas[key]))
    read = signals_used(spec, [formulas[key] for key in atoms])
    letters: list[int] = []
    witness: dict[int, dict[str, object]] = {}
    while solver.check() == z3.sat:
        model = solver.model()
        letter = sum(1 << i for i, t in enumerate(truth)
                     if z3.is_true(model.eval(t, model_completion=True)))
        letters.append(letter)
        witness[letter] = {n: _value(spec.signals[n], model.eval(back.vars[n],
                                                                 model_completion=True))
                           for n in read}
        solver.add(z3.Or([t != model.eval(t, model_completion=True) for t in truth])
                   if truth else z3.BoolVal(False, ctx))
    return Feasible(atoms, tuple(sorted(letters)), witness)


def _value(sig: Signal, v: Any) -> object:
    kind = sig.type.kind
    if kind == "bool":
        return z3.is_true(v)
    if kind == "int":
        return v.as_long()
    if kind == "enum":
        return sig.type.members[v.as_long()]
    frac = v.as_fraction()
    return float(frac)


def satisfiable(spec: Spec, formulas: Mapping[str, Formula], values: Mapping[str, float],
                literals: tuple[tuple[str, bool], ...]) -> bool:
    """Whether some signal values inside their domains, with `values` fixed, make every
    atom literal `(key, polarity)` hold (z3)."""
    ctx = z3.Context()
    back = _Z3(spec, ctx)
    walk = Interpreter(back, spec.signals, spec.consts, spec.props)
    solver = z3.Solver(ctx=ctx)
    solver.add(*back.domain)
    solver.add(*(back.vars[n] == back.number(v) for n, v in values.items()))
    for key, pol in literals:
        atom = walk.formula(formulas[key])
        solver.add(atom if pol else z3.Not(atom))
    return bool(solver.check() == z3.sat)
