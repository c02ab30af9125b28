"""Exact LTL3 runtime monitors for LTL with past and `Rbar`.

`compile_monitor(formula)` gives a `Monitor` over a minimal deterministic `Automaton`
with guard-labelled edges (Bauer–Leucker–Schallhart, with past handled exactly), or over
an `OnTheFly` machine when the whole automaton would exceed the state limit;
`SpecMonitor(spec)` steps every property of a spec on rows of signal values;
`hprl.monitors.trace` checks whole traces.
"""

from .automaton import MAX_ATOMS, Automaton, AutomatonError, DecisionDiagram, Verdict
from .construction import (
    DEFAULT_MAX_STATES,
    AtomLimitError,
    OnTheFly,
    StateLimitError,
    build_automaton,
)
from .guards import Cube, Guard
from .monitor import Monitor, SpecMonitor, automaton_of, compile_monitor, machine_of
from .signals import SignalError

__all__ = [
    "DEFAULT_MAX_STATES",
    "MAX_ATOMS",
    "AtomLimitError",
    "Automaton",
    "AutomatonError",
    "Cube",
    "DecisionDiagram",
    "Guard",
    "Monitor",
    "OnTheFly",
    "SignalError",
    "SpecMonitor",
    "StateLimitError",
    "Verdict",
    "automaton_of",
    "build_automaton",
    "compile_monitor",
    "machine_of",
]
