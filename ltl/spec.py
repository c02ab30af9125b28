"""Spec files in, `Spec` values out: `load_spec` (a path), `parse_spec_bytes` (bytes as
read), `parse_spec` (text) and `formula_spec` (the command lines' bare `-f` formulas).

A spec is checked as a whole (`checker.py`): every syntax error (one per statement),
unknown name, type error and duplicate is reported, each with file, line, column and a
caret. The value it gives is `model.Spec`; this module re-exports the model's names.
"""

from __future__ import annotations

import dataclasses
import hashlib
import re
from collections.abc import Sequence
from pathlib import Path
from types import MappingProxyType

from .checker import Checker
from .errors import Diagnostic, SpecError, quoted
from .formula import Cmp, expr_names
from .model import Const, Property, Proposition, SafeControl, Signal, SignalType, Spec, TypeKind
from .names import name_problem
from .parser import parse_formula

__all__ = ["Const", "Property", "Proposition", "SafeControl", "Signal", "SignalType", "Spec",
           "TypeKind", "formula_spec", "load_spec", "parse_spec", "parse_spec_bytes"]


def load_spec(path: str | Path) -> Spec:
    """Read and check a spec file; raises `SpecError` naming the file on any problem."""
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        raise SpecError([Diagnostic(f"cannot read spec: {err.strerror}", name, 0, 0)]) from None
    return parse_spec_bytes(data, file=name)


def parse_spec_bytes(data: bytes, *, file: str) -> Spec:
    """Check a spec's bytes as read (from a file, or stdin): UTF-8, a byte order mark
    allowed; raises `SpecError`."""
    try:
        text = data.decode("utf-8-sig")  # a byte order mark (some editors write one) is no text
    except UnicodeDecodeError as err:
        line = data[: err.start].count(b"\n") + 1
        raise SpecError([Diagnostic("spec is not UTF-8 text", file, line, 1)]) from None
    return parse_spec(text, file=file)


def formula_spec(formulas: Sequence[str], *, file: str = "-f") -> Spec:
    """The spec of bare formulas (the command lines' `-f`): formula i is property `f<i>`,
    its atoms boolean signals and the names in its comparisons float signals. Raises
    `SpecError`, line i for formula i."""
    errors: list[Diagnostic] = []
    kinds: dict[str, str] = {}
    for i, text in enumerate(formulas, 1):
        try:
            f = parse_formula(text, file=file)
        except SpecError as err:
            errors.extend(dataclasses.replace(d, line=i) for d in err.diagnostics)
            continue
        for atom in f.atoms():
            names = [(n, "float") for n in expr_names(atom.atom.left)] + [
                (n, "float") for n in expr_names(atom.atom.right)] if isinstance(
                atom.atom, Cmp) else [(str(atom.atom), "bool")]
            for name, kind in names:
                problem = name_problem(name)
                if kinds.setdefault(name, kind) != kind:
                    problem = "is used both as a truth value and as a number"
                if problem:
                    at = re.search(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])", text)
                    errors.append(Diagnostic(f"{quoted(name)} cannot be an atom here: it "
                                             f"{problem}", file, i, at.start() + 1 if at else 1,
                                             text, len(name)))
    if errors:
        raise SpecError(errors)
    decls = "".join(f"signal {n} : {k}\n" for n, k in kinds.items())
    lines = [" ".join(re.sub(r"#[^\n]*", "", t).split()) for t in formulas]
    heads = [f"property f{i} : " for i in range(1, len(lines) + 1)]
    try:
        return parse_spec(decls + "".join(f"{h}{t}\n" for h, t in zip(heads, lines,
                                                                       strict=True)), file=file)
    except SpecError as err:  # a property-wide limit (atoms): placed on its formula
        i = len(kinds)
        raise SpecError([dataclasses.replace(
            d, line=d.line - i, column=max(1, d.column - len(heads[d.line - i - 1])),
            source_line=lines[d.line - i - 1]) for d in err.diagnostics]) from None


def parse_spec(text: str, *, file: str = "<spec>") -> Spec:
    """Check spec text; raises `SpecError` with every problem found."""
    if not isinstance(text, str):
        raise TypeError(f"parse_spec takes the spec's text (str), not {type(text).__name__}")
    checker = Checker(file, text)
    statements = checker.parse_statements()
    checker.check(statements)
    if checker.errors:
        raise SpecError(checker.errors)
    return Spec(
        file=file,
        source=text,
        signals=MappingProxyType(checker.signals),
        consts=MappingProxyType(checker.consts),
        props=MappingProxyType(checker.props),
        properties=MappingProxyType(checker.properties),
        sha256=hashlib.sha256(text.encode("utf-8")).hexdigest(),
        safe=MappingProxyType(checker.safe),
    )
