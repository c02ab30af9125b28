"""hprl: hierarchical program-triggered RL with LTL safety shields.

The public API: formulas and specs (`hprl.ltl`), exact runtime monitors (`hprl.monitors`),
the offline trace checker (`check_trace`, `TraceError`: pyarrow) and the shield (`Shield`,
`ShieldError`: z3), the last two loaded on first use. The manoeuvre agents live in
`hprl.agents` (imported on demand: they pull in torch and highway-env).
"""

from importlib import import_module
from typing import TYPE_CHECKING

from hprl.ltl import (
    Formula,
    FormulaClass,
    HprlError,
    Lasso,
    Spec,
    SpecError,
    classify,
    holds,
    load_spec,
    nnf,
    normal_form,
    parse_formula,
    parse_spec,
    simplify,
)
from hprl.monitors import Monitor, SignalError, SpecMonitor, Verdict, compile_monitor

__version__ = "0.1.0"

__all__ = [
    "Formula",
    "FormulaClass",
    "HprlError",
    "Lasso",
    "Monitor",
    "Shield",
    "ShieldError",
    "SignalError",
    "Spec",
    "SpecError",
    "SpecMonitor",
    "TraceError",
    "Verdict",
    "__version__",
    "check_trace",
    "classify",
    "compile_monitor",
    "holds",
    "load_spec",
    "nnf",
    "normal_form",
    "parse_formula",
    "parse_spec",
    "simplify",
]

if TYPE_CHECKING:
    from hprl.monitors.trace import TraceError, check_trace
    from hprl.shield import Shield, ShieldError

#: Loaded on first use: the trace checker needs pyarrow, the shield z3.
_LAZY = {"TraceError": "hprl.monitors.trace", "check_trace": "hprl.monitors.trace",
         "Shield": "hprl.shield", "ShieldError": "hprl.shield"}


def __getattr__(name: str) -> object:
    if name not in _LAZY:
        raise AttributeError(f"module 'hprl' has no attribute {name!r}")
    return getattr(import_module(_LAZY[name]), name)


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
