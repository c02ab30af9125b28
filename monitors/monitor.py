"""Online monitors: one formula (`Monitor`) or every property of a spec (`SpecMonitor`).

A monitor steps the product of its parts' machines where the formula is a conjunction
whose verdict is exactly that of a product (`hprl.monitors.product`); a part, or the
whole formula, is its minimal automaton when the construction fits `max_states`, else an
`OnTheFly` machine that builds states as the trace reaches them. The verdicts are the
same exact LTL3 verdicts whichever way is taken.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache

from hprl.ltl.formula import Formula
from hprl.ltl.parser import parse_formula
from hprl.ltl.spec import Spec

from .automaton import DENSE_ATOMS, Automaton, Verdict, check_letter, encode, pack
from .construction import DEFAULT_MAX_STATES, OnTheFly, StateLimitError, build_automaton
from .product import Machine, Product, components, shared_split
from .signals import AtomEvaluator, SignalError, check_row, signals_used


@lru_cache(maxsize=256)
def _explicit(f: Formula, max_states: int) -> Automaton | StateLimitError:
    try:
        return build_automaton(f, max_states)
    except StateLimitError as err:  # cached too: a big formula is not retried
        return err


def automaton_of(f: Formula, max_states: int = DEFAULT_MAX_STATES) -> Automaton:
    """The (cached) minimal monitor automaton of a formula; `StateLimitError` when it
    needs more than `max_states` states."""
    out = _explicit(f, max_states)
    if isinstance(out, StateLimitError):
        raise StateLimitError(str(out))
    return out


def product_parts(f: Formula, max_states: int = DEFAULT_MAX_STATES) -> list[Formula]:
    """The parts whose monitors' product is exactly the monitor of `f`: its atom-disjoint
    components, each split into its conjuncts where they have a common constant witness;
    `[f]` when nothing splits."""
    out: list[Formula] = []
    for part in components(f):
        out += shared_split(part, max_states) or [part]
    return out


def machine_of(f: Formula, max_states: int = DEFAULT_MAX_STATES) -> Machine:
    """What a monitor of `f` steps: the product of its parts' machines (`product_parts`),
    each — or `f` itself, when nothing splits — the minimal automaton if the construction
    fits `max_states`, else a fresh on-the-fly machine."""
    parts = product_parts(f, max_states)
    if len(parts) > 1:
        return Product(f, [_single(p, max_states) for p in parts])
    return _single(f, max_states)


def _single(f: Formula, max_states: int) -> Automaton | OnTheFly:
    out = _explicit(f, max_states)
    return OnTheFly(f) if isinstance(out, StateLimitError) else out


def _formula(formula: object) -> Formula:
    if isinstance(formula, Formula):
        return formula
    if isinstance(formula, str):
        return parse_formula(formula)
    raise TypeError(f"expected a Formula or its text, got {type(formula).__name__}")


def compile_monitor(formula: Formula | str, max_states: int = DEFAULT_MAX_STATES) -> Monitor:
    """A fresh monitor of a formula (or its text; identifiers are boolean atoms)."""
    return Monitor(machine_of(_formula(formula), max_states))


class Monitor:
    """Steps one machine; `verdict` is the LTL3 verdict of the prefix read so far."""

    __slots__ = ("_flat", "_shift", "_size", "_state", "_successor", "_verdicts", "atoms",
                 "machine")

    def __init__(self, machine: Machine) -> None:
        self.machine = machine
        self.atoms = machine.atoms
        self._shift = len(self.atoms)
        self._size = 1 << self._shift
        self._verdicts = machine.verdicts
        self._successor = machine.successor
        # small alphabets: one flat tuple indexed by (state << n) | letter, the fastest
        # lookup in CPython; otherwise the per-state decision diagram or on-the-fly cache
        self._flat: tuple[int, ...] | None = None
        if isinstance(machine, Automaton) and self._shift <= DENSE_ATOMS:
            self._flat = tuple(t for row in machine.transitions for t in row)
        self._state = machine.initial

    @property
    def automaton(self) -> Automaton:
        """The explicit minimal automaton (`StateLimitError` when it exceeds the limit)."""
        m = self.machine
        if isinstance(m, Automaton):
            return m
        if isinstance(m, OnTheFly):
            raise StateLimitError(f"{m.formula}: monitored on the fly, its whole automaton "
                                  "exceeds the state limit")
        return automaton_of(m.formula)

    def step(self, valuation: Mapping[str, object]) -> Verdict:
        """Read one letter: each atom's truth (a bool), by atom_key."""
        letter = 0
        bit = 1
        try:
            for key in self.atoms:
                value = valuation[key]
                if value is True:
                    letter |= bit
                elif value is not False:
                    letter = encode(self.atoms, valuation)  # a numpy bool, or an error
                    break
                bit <<= 1
        except (KeyError, TypeError):
            encode(self.atoms, valuation)  # raises the SignalError that names the problem
            raise
        return self._advance(letter)

    def step_letter(self, letter: int) -> Verdict:
        """Read one letter given as a bitmask over `atoms`."""
        if not (type(letter) is int and 0 <= letter < self._size):
            letter = check_letter(self.atoms, letter)
        return self._advance(letter)

    def _advance(self, letter: int) -> Verdict:
        if self._flat is not None:
            self._state = s = self._flat[(self._state << self._shift) | letter]
        else:
            self._state = s = self._successor(self._state, letter)
        return self._verdicts[s]

    def reset(self) -> None:
        self._state = self.machine.initial

    @property
    def state(self) -> int:
        return self._state

    @property
    def verdict(self) -> Verdict:
        return self._verdicts[self._state]

    @property
    def num_states(self) -> int:
        """States of the automaton (for an on-the-fly monitor: built so far)."""
        return self.machine.num_states

    def to_dot(self, name: str = "monitor") -> str:
        return self.automaton.to_dot(name)

    def __repr__(self) -> str:
        kind = {Automaton: "minimal", OnTheFly: "on the fly", Product: "product"}[
            type(self.machine)]
        return (f"<Monitor {self.formula!r}: {kind}, {self.num_states} states, "
                f"state {self._state} {self.verdict.value}>")

    @property
    def formula(self) -> str:
        return str(self.machine.formula)


class SpecMonitor:
    """Every property of a spec, stepped together on rows of signal values.

    A row maps signal names to values of their declared types (enum values as strings);
    propositions and comparisons are evaluated from it and the spec's consts.
    """

    def __init__(self, spec: Spec, max_states: int = DEFAULT_MAX_STATES) -> None:
        self.spec = spec
        self.monitors = {name: Monitor(machine_of(p.formula, max_states))
                         for name, p in spec.properties.items()}
        self.needed = signals_used(spec, [p.formula for p in spec.properties.values()])
        self._atoms = tuple(sorted({a for m in self.monitors.values() for a in m.atoms}))
        self._evaluator = AtomEvaluator(spec)

    def step(self, row: Mapping[str, object]) -> dict[str, Verdict]:
        """Check the row (raises `SignalError` naming the bad signal), then step all."""
        check_row(self.spec, self.needed, row)
        values = dict(zip(self._atoms, self._evaluator.values(self._atoms, row), strict=True))
        return {name: m.step_letter(pack([values[a] for a in m.atoms]))
                for name, m in self.monitors.items()}

    def reset(self) -> None:
        for m in self.monitors.values():
            m.reset()

    @property
    def verdicts(self) -> dict[str, Verdict]:
        return {name: m.verdict for name, m in self.monitors.items()}

    def __repr__(self) -> str:
        return f"<SpecMonitor {self.spec.file}: {len(self.monitors)} properties>"


__all__ = ["Monitor", "SignalError", "SpecMonitor", "Verdict", "compile_monitor"]
