"""Online monitors: one formula (`Monitor`) or every property of a spec (`SpecMonitor`)."""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache

from hprl.ltl.formula import Formula
from hprl.ltl.parser import parse_formula
from hprl.ltl.spec import Spec

from .automaton import Automaton, Verdict, build_automaton
from .signals import AtomEvaluator, SignalError, check_row, letters, signals_used


@lru_cache(maxsize=256)
def automaton_of(f: Formula) -> Automaton:
    """The (cached) minimal monitor automaton of a formula."""
    return build_automaton(f)


def compile_monitor(formula: Formula | str) -> Monitor:
    """A fresh monitor of a formula (or its text; identifiers are boolean atoms)."""
    f = parse_formula(formula) if isinstance(formula, str) else formula
    return Monitor(automaton_of(f))


class Monitor:
    """Steps one automaton; `verdict` is the LTL3 verdict of the prefix read so far."""

    __slots__ = ("_flat", "_keys", "_shift", "_state", "_verdicts", "automaton")

    def __init__(self, automaton: Automaton) -> None:
        self.automaton = automaton
        self._keys = automaton.atoms
        self._shift = len(automaton.atoms)
        # one flat tuple indexed by (state << n) | letter: the fastest lookup in CPython
        self._flat = tuple(t for row in automaton.transitions for t in row)
        self._verdicts = automaton.verdicts
        self._state = automaton.initial

    def step(self, valuation: Mapping[str, object]) -> Verdict:
        """Read one letter: each atom's truth, by atom_key."""
        letter = 0
        bit = 1
        try:
            for key in self._keys:
                if valuation[key]:
                    letter |= bit
                bit <<= 1
        except KeyError:
            missing = [k for k in self._keys if k not in valuation]
            raise KeyError(f"valuation has no value for atom(s) {missing}") from None
        self._state = s = self._flat[(self._state << self._shift) | letter]
        return self._verdicts[s]

    def step_letter(self, letter: int) -> Verdict:
        """Read one letter given as a bitmask over `automaton.atoms`."""
        self._state = s = self._flat[(self._state << self._shift) | letter]
        return self._verdicts[s]

    def reset(self) -> None:
        self._state = self.automaton.initial

    @property
    def state(self) -> int:
        return self._state

    @property
    def verdict(self) -> Verdict:
        return self._verdicts[self._state]

    @property
    def num_states(self) -> int:
        return self.automaton.num_states

    def to_dot(self, name: str = "monitor") -> str:
        return self.automaton.to_dot(name)


class SpecMonitor:
    """Every property of a spec, stepped together on rows of signal values.

    A row maps signal names to values of their declared types (enum values as strings);
    propositions and comparisons are evaluated from it and the spec's consts.
    """

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.monitors = {name: Monitor(automaton_of(p.formula))
                         for name, p in spec.properties.items()}
        self.needed = signals_used(spec, [p.formula for p in spec.properties.values()])
        self._atoms = tuple(sorted({a for m in self.monitors.values() for a in m.automaton.atoms}))
        self._evaluator = AtomEvaluator(spec)

    def step(self, row: Mapping[str, object]) -> dict[str, Verdict]:
        """Check the row (raises `SignalError` naming the bad signal), then step all."""
        check_row(self.spec, self.needed, row)
        values = dict(zip(self._atoms, self._evaluator.values(self._atoms, row), strict=True))
        return {name: m.step_letter(letters([values[a] for a in m.automaton.atoms]))
                for name, m in self.monitors.items()}

    def reset(self) -> None:
        for m in self.monitors.values():
            m.reset()

    @property
    def verdicts(self) -> dict[str, Verdict]:
        return {name: m.verdict for name, m in self.monitors.items()}


__all__ = ["Monitor", "SignalError", "SpecMonitor", "Verdict", "compile_monitor"]
