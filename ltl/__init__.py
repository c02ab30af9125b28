"""LTL with past operators and the paper's modified release `Rbar`, and the spec language.

Formulas are values (`hprl.ltl.formula`); `parse_formula` and `parse_spec`/`load_spec`
read text (grammar: `hprl.lark`); `hprl.ltl.semantics` is the reference semantics on
lassos; `hprl.ltl.transform` holds NNF, simplification and classification.
"""

from .errors import Diagnostic, HprlError, SpecError
from .formula import Cmp, Formula, Op
from .parser import parse_formula
from .semantics import Lasso, holds
from .spec import Const, Property, Proposition, Signal, SignalType, Spec, load_spec, parse_spec
from .transform import FormulaClass, classify, nnf, normal_form, simplify

__all__ = [
    "Cmp",
    "Const",
    "Diagnostic",
    "Formula",
    "FormulaClass",
    "HprlError",
    "Lasso",
    "Op",
    "Property",
    "Proposition",
    "Signal",
    "SignalType",
    "Spec",
    "SpecError",
    "classify",
    "holds",
    "load_spec",
    "nnf",
    "normal_form",
    "parse_formula",
    "parse_spec",
    "simplify",
]
