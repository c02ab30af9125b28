"""hprl: hierarchical program-triggered RL with LTL safety shields.

The public API: formulas and specs (`hprl.ltl`), exact runtime monitors (`hprl.monitors`).
The manoeuvre agents live in `hprl.agents` (imported on demand: they pull in torch and
highway-env).
"""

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
from hprl.monitors import Monitor, SpecMonitor, Verdict, compile_monitor

__version__ = "0.1.0"

__all__ = [
    "Formula",
    "FormulaClass",
    "HprlError",
    "Lasso",
    "Monitor",
    "Spec",
    "SpecError",
    "SpecMonitor",
    "Verdict",
    "__version__",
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
