"""Exact LTL3 runtime monitors for LTL with past and `Rbar`.

`compile_monitor(formula)` gives a `Monitor` over a minimal deterministic `Automaton`
(Bauer–Leucker–Schallhart, with past handled exactly); `SpecMonitor(spec)` steps every
property of a spec on rows of signal values; `hprl.monitors.trace` checks whole traces.
"""

from .automaton import Automaton, Verdict, build_automaton
from .monitor import Monitor, SpecMonitor, automaton_of, compile_monitor
from .signals import SignalError

__all__ = [
    "Automaton",
    "Monitor",
    "SignalError",
    "SpecMonitor",
    "Verdict",
    "automaton_of",
    "build_automaton",
    "compile_monitor",
]
