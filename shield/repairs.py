"""The shield's repair candidates: the proposal with the fewest controls changed.

A repair keeps every control of the proposal but those in some set `S`, which it sets to
the values of a `safe` control or of a feasible control letter's z3 witness. Candidates
are tried fewest changed controls first (ties: a `safe` control first, then by the values
set, a fixed order), so the first one that keeps the monitors winning changes as few
controls as any such candidate can. A candidate that no input can reach and pass (every
proposal for which it passes is passed by the proposal itself or by an earlier one,
decided by z3 over the situations of the game) would be dead code, and is left out, as
is one whose every control sent a later candidate sends too; the chain ends with the
first candidate that every situation it is reached in passes.
"""

from __future__ import annotations

from collections.abc import Mapping
from fractions import Fraction
from itertools import combinations
from typing import Any

import z3

from hprl.ltl.interpret import Interpreter
from hprl.ltl.spec import Spec

from .atoms import _Z3, ShieldError
from .game import Game

Values = dict[str, object]  # control name -> the value a candidate sets
MAX_CANDIDATES = 4096  # each is z3-checked against every situation of the game


def repairs(spec: Spec, game: Game) -> list[Values]:
    """The candidates in the order the repair tries them; the last one passes whenever it
    is reached (the generated module returns it unconditionally)."""
    search = _Search(spec, game)
    if not search.situations:  # the proposal always passes: the chain is never reached
        return [dict(game.ctrl.witness[game.ctrl.letters[0]])]
    return search.prune(search.chain(_candidates(spec, game)))


class _Search:
    """The candidates' tests in z3, per situation of the game (a set of control letters
    that keep the monitors winning): the proposal is the controls' z3 constants."""

    def __init__(self, spec: Spec, game: Game) -> None:
        self.spec = spec
        self.ctx = z3.Context()
        self.back = _Z3(spec, self.ctx)
        walk = Interpreter(self.back, spec.signals, spec.consts, spec.props)
        self.atoms = [walk.formula(atom) for atom in _control_atoms(spec, game)]
        self.situations = _situations(game)

    def value(self, values: Values, name: str) -> Any:
        """Control `name` of the proposal with `values` set (z3)."""
        if name in values:
            return _constant(self.back, self.spec, name, values[name])
        return self.back.vars[name]

    def passes(self, values: Values, good: frozenset[int]) -> Any:
        """`good` holds the letter of the proposal with `values` set (z3)."""
        subs = [(self.back.vars[n], self.value(values, n)) for n in values]
        now = [z3.substitute(a, *subs) if subs else a for a in self.atoms]
        return z3.Or([z3.And([t if letter >> i & 1 else z3.Not(t) for i, t in enumerate(now)])
                      for letter in sorted(good)], self.ctx)

    def solver(self, *facts: Any) -> Any:
        solver = z3.Solver(ctx=self.ctx)
        solver.add(*self.back.domain, *facts)
        return solver

    def chain(self, candidates: list[Values]) -> list[Values]:
        """Each candidate that some proposal reaches and passes, up to the first that
        passes wherever it is reached."""
        chain: list[Values] = []
        for values in candidates:
            reached, live = [], False
            for good in self.situations:
                solver = self.solver(z3.Not(self.passes({}, good)),
                                     *(z3.Not(self.passes(v, good)) for v in chain))
                if solver.check() == z3.sat:  # a proposal the chain so far does not repair
                    reached.append((solver, good))
                    live = live or solver.check(self.passes(values, good)) == z3.sat
            if live:
                chain.append(values)
                if all(s.check(z3.Not(self.passes(values, good))) == z3.unsat
                       for s, good in reached):
                    return chain
        raise AssertionError("a winning state's repair chain must end in a control that passes")

    def sent(self, chain: list[Values], good: frozenset[int]) -> list[Any]:
        """Per control, what the repair sends with `chain` (z3)."""
        out = []
        for name in self.spec.controls:
            term = self.value(chain[-1], name)
            for values in reversed(chain[:-1]):
                term = z3.If(self.passes(values, good), self.value(values, name), term)
            out.append(z3.If(self.passes({}, good), self.back.vars[name], term))
        return out

    def prune(self, chain: list[Values]) -> list[Values]:
        """`chain` without the candidates whose every control sent a later one sends too
        (so each one left changes what the shield sends for some input, and a mutant that
        drops or changes it is visible)."""
        k = 0
        while k < len(chain) - 1:
            trial = chain[:k] + chain[k + 1:]
            if all(self.solver(z3.Or([a != b for a, b in zip(
                    self.sent(chain, good), self.sent(trial, good), strict=True)],
                    self.ctx)).check() == z3.unsat for good in self.situations):
                chain, k = trial, 0  # an earlier one may have been needed only before it
            else:
                k += 1
        return chain


def _control_atoms(spec: Spec, game: Game) -> list[Any]:
    """The control atoms' formulas, in the order of the control letters' bits."""
    formulas = {a.atom_key: a for p in spec.properties.values() for a in p.formula.atoms()}
    return [formulas[k] for k in game.ctrl.atoms]


def _situations(game: Game) -> list[frozenset[int]]:
    """Per winning state and feasible observation, the control letters whose successor is
    winning: the distinct such sets that do not hold every letter (those need no repair)."""
    found: set[frozenset[int]] = set()
    for state in sorted(game.winning):
        wins = game.wins(game.successors(state))  # [obs index, ctrl index]
        for row in wins:
            good = frozenset(x for x, ok in zip(game.ctrl.letters, row, strict=True) if ok)
            if len(good) < len(game.ctrl.letters):
                found.add(good)
    return sorted(found, key=sorted)


def _candidates(spec: Spec, game: Game) -> list[Values]:
    """Every `safe` control and every subset of every feasible letter's witness, fewest
    controls first, then `safe` before witness, then by the values; no repeats."""
    count = sum(2 ** len(game.ctrl.witness[x]) - 1 for x in game.ctrl.letters)
    if count > MAX_CANDIDATES:
        raise ShieldError(f"{spec.file}: the repair would choose among {count} candidate "
                          f"controls ({len(game.ctrl.letters)} control letters, each over "
                          f"its controls' subsets); a shield takes at most {MAX_CANDIDATES}")
    keyed: list[tuple[int, int, list[tuple[str, str]], Values]] = []
    for p in game.properties:
        if p in spec.safe:
            values: Values = dict(spec.safe[p].values)
            keyed.append((len(values), 0, _key(values), values))
    for letter in game.ctrl.letters:
        witness = game.ctrl.witness[letter]
        for k in range(1, len(witness) + 1):
            for names in combinations(sorted(witness), k):
                subset: Values = {n: witness[n] for n in names}
                keyed.append((k, 1, _key(subset), subset))
    keyed.sort(key=lambda c: (c[0], c[1], c[2]))
    out: list[Values] = []
    for *_, values in keyed:
        if values not in out:
            out.append(values)
    return out


def _key(values: Mapping[str, object]) -> list[tuple[str, str]]:
    return sorted((n, repr(v)) for n, v in values.items())


def _constant(back: _Z3, spec: Spec, name: str, value: object) -> Any:
    """`value` of control `name` as a z3 constant."""
    sig = spec.signals[name]
    if sig.type.kind == "bool":
        return z3.BoolVal(bool(value), back.ctx)
    if sig.type.kind == "enum":
        return z3.IntVal(sig.type.members.index(str(value)), back.ctx)
    if sig.type.kind == "int":
        return z3.IntVal(int(value), back.ctx)  # type: ignore[call-overload]
    return z3.RealVal(Fraction(float(value)), back.ctx)  # type: ignore[arg-type]
