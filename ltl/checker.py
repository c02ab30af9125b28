"""Checking a spec's text as a whole: each statement parsed alone, then names resolved in
declaration order, types and ranges checked and consts evaluated exactly, every problem
collected as a `Diagnostic`.

Statements start at a line whose first word is `signal`, `control`, `const`, `prop`,
`property` or `safe`; that is what lets one bad statement be reported without hiding the
next."""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import lark
from lark import Token, Tree

from .errors import Diagnostic, quoted
from .formula import Ap, BinOp, Var, expr_names
from .interpret import ExprWalk
from .model import Const, Property, Proposition, SafeControl, Signal, SignalType, TypeKind
from .names import name_problem
from .parser import ERROR, MAX_ATOMS, MAX_EXACT_INT, Builder, Typed, _parser, syntax_error

_NAMED_START = re.compile(r"^[ \t]*(?:signal|control|const|prop)[ \t]+([A-Za-z_][A-Za-z0-9_]*)")
_STATEMENT_START = re.compile(
    r"^[ \t]*(signal|control|const|prop|property|safe)(?![A-Za-z0-9_])")



@dataclass
class Checker:
    """One spec text's check: `parse_statements`, then `check`; the tables it fills are
    the `Spec`'s, `errors` what is wrong (`spec.parse_spec` drives it)."""

    file: str
    text: str
    errors: list[Diagnostic] = field(default_factory=list)
    signals: dict[str, Signal] = field(default_factory=dict)
    consts: dict[str, Const] = field(default_factory=dict)
    props: dict[str, Proposition] = field(default_factory=dict)
    properties: dict[str, Property] = field(default_factory=dict)
    safe: dict[str, SafeControl] = field(default_factory=dict)
    members: dict[str, int] = field(default_factory=dict)  # enum member -> first line
    declared_at: dict[str, int] = field(default_factory=dict)  # every declared name -> line
    all_declared: dict[str, int] = field(default_factory=dict)  # including those below
    prop_depth: dict[str, int] = field(default_factory=dict)  # nesting, written out
    broken: set[str] = field(default_factory=set)  # declared, but with an error
    property_lines: dict[str, int] = field(default_factory=dict)
    lines: list[str] = field(default_factory=list)  # the text's lines, with their ends

    def __post_init__(self) -> None:
        # lines end at "\n" only, as lark counts them (str.splitlines also splits at \f ...)
        self.lines = self.text.split("\n")
        self.lines = [ln + "\n" for ln in self.lines[:-1]] + ([self.lines[-1]] * bool(
            self.lines[-1]))

    # -- syntax: one statement at a time -------------------------------------------------

    def parse_statements(self) -> list[Tree[Token]]:
        lines = self.lines
        starts = [i for i, ln in enumerate(lines) if _STATEMENT_START.match(ln)]
        preamble = lines[: starts[0]] if starts else lines
        if not starts or any(ln.strip() and not ln.lstrip().startswith("#") for ln in preamble):
            starts = [0, *starts]
        bounds = list(zip(starts, [*starts[1:], len(lines)], strict=True))
        trees: list[Tree[Token]] = []
        for begin, end in bounds:
            trees.extend(self._parse_chunk(lines, begin, end))
        return trees

    def _parse_chunk(self, lines: list[str], begin: int, end: int) -> list[Tree[Token]]:
        """Parse lines `begin .. end` alone (linear in the file, not quadratic), then move
        the positions to those of the whole file."""
        parser = _parser("spec")
        chunk = "".join(lines[begin:end])
        try:
            tree = parser.parse(chunk)
        except lark.exceptions.LarkError as err:
            diag = syntax_error(parser, err, self.file, chunk)
            diag = dataclasses.replace(diag, line=diag.line + begin)
            self.errors.append(diag)
            named = _NAMED_START.match(lines[begin]) if begin < len(lines) else None
            if named:  # declared, if unreadably: its uses below add no errors
                self.broken.add(named.group(1))
            # keep the part of the statement before the bad line, if it stands on its own
            if begin < diag.line - 1 < end:
                head = "".join(lines[begin : diag.line - 1])
                try:
                    tree = parser.parse(head)
                except lark.exceptions.LarkError:
                    return []
            else:
                return []
        _move_lines(tree, begin)
        return [c for c in tree.children if isinstance(c, Tree)]

    # -- meaning -------------------------------------------------------------------------

    def error(self, node: Tree[Token] | Token, message: str) -> None:
        b = Builder(self.file, self.text)
        b.error(node, message)
        self.errors.extend(b.errors)

    def check(self, statements: list[Tree[Token]]) -> None:
        self.all_declared = {
            _declared_name(st): _line(st) for st in reversed(statements)
            if st.data not in ("property_decl", "safe_decl")
        }
        for st in statements:
            getattr(self, f"_check_{st.data}")(st)
            if st.data in ("property_decl", "safe_decl"):
                continue
            name = _declared_name(st)
            if _Scope(self).resolve(name) is None:
                self.broken.add(name)  # its error is reported; uses of it say no more

    def _declare(self, tok: Token, *, namespace: dict[str, int] | None = None) -> bool:
        name = str(tok)
        table = self.declared_at if namespace is None else namespace
        if not self._nameable(tok):
            return False
        clash = table.get(name, self.members.get(name) if namespace is None else None)
        if clash is not None:
            self.error(tok, f"duplicate name {quoted(name)} (first declared on line {clash})")
            return False
        table[name] = tok.line or 0
        return True

    def _nameable(self, tok: Token) -> bool:
        problem = name_problem(str(tok))
        if problem:
            self.error(tok, f"{quoted(str(tok))} cannot be used as a name: it {problem}")
        return problem is None

    def _check_decl(self, st: Tree[Token]) -> None:
        kind_tok, name_tok, type_tree = (
            _tok(st.children[0]),
            _tok(st.children[1]),
            _tree(st.children[2]),
        )
        sig_type = self._signal_type(type_tree)
        bounds = None
        if len(st.children) > 3:
            bounds_tree = _tree(st.children[3])
            if sig_type is not None and sig_type.kind not in ("int", "float"):
                self.error(bounds_tree, f"a range needs an int or float signal, not {sig_type}")
                return
            lo, hi = (self._value(_tree(c)) for c in bounds_tree.children)
            if lo is None or hi is None:
                return
            if lo > hi:
                self.error(bounds_tree, f"empty range: {lo} > {hi}")
                return
            bounds = (float(lo), float(hi))
        if not self._declare(name_tok) or sig_type is None:
            return
        self.signals[str(name_tok)] = Signal(
            str(name_tok), sig_type, str(kind_tok) == "control", name_tok.line or 0, bounds
        )

    def _value(self, tree: Tree[Token]) -> int | float | None:
        """A number or const expression's exact value, or None with the error reported."""
        builder = self._builder()
        expr = builder.number(tree)
        self.errors.extend(builder.errors)
        if expr is None:
            return None
        if any(n not in self.consts for n in expr_names(expr)):
            self.error(tree, "a const may only use numbers and other consts")
            return None
        try:
            value = ExprWalk(_Exact(), {}, self.consts).expr(expr)
        except ZeroDivisionError:
            self.error(tree, "division by zero in const")
            return None
        except OverflowError:
            value = math.inf
        if isinstance(value, int) and abs(value) > MAX_EXACT_INT:
            self.error(tree, "integer const beyond 2**53: not exact as a float")
            return None
        if not math.isfinite(value):
            self.error(tree, "const overflows: its value is beyond the float range")
            return None
        return value

    def _signal_type(self, tree: Tree[Token]) -> SignalType | None:
        if tree.data == "scalar_type":
            kind: TypeKind = str(tree.children[0])  # type: ignore[assignment]
            return SignalType(kind)
        seen: list[str] = []
        ok = True
        for tok in map(_tok, tree.children):
            name = str(tok)
            if not self._nameable(tok):
                ok = False
            elif name in seen:
                self.error(tok, f"duplicate enum value {quoted(name)}")
                ok = False
            elif name in self.declared_at:
                self.error(
                    tok,
                    f"enum value {quoted(name)} clashes with the name declared on line "
                    f"{self.declared_at[name]}",
                )
                ok = False
            else:
                seen.append(name)
                self.members.setdefault(name, tok.line or 0)
        return SignalType("enum", tuple(seen)) if ok else None

    def _check_const_decl(self, st: Tree[Token]) -> None:
        name_tok, expr_tree = _tok(st.children[0]), _tree(st.children[1])
        value = self._value(expr_tree)
        if value is None or not self._declare(name_tok):
            return
        self.consts[str(name_tok)] = Const(str(name_tok), float(value), isinstance(value, int),
                                           name_tok.line or 0)

    def _check_safe_decl(self, st: Tree[Token]) -> None:
        name_tok = _tok(st.children[0])
        name = str(name_tok)
        if name not in self.property_lines:
            self.error(name_tok, f"safe {quoted(name)}: no property of that name above")
            return
        if name in self.safe:
            self.error(name_tok, f"a second safe control for {quoted(name)} (first on line "
                                 f"{self.safe[name].line})")
            return
        values: dict[str, float] = {}
        for assignment in map(_tree, st.children[1:]):
            var_tok, expr_tree = _tok(assignment.children[0]), _tree(assignment.children[1])
            var = self.signals.get(str(var_tok))
            if var is None or not var.is_control:
                self.error(var_tok, f"{quoted(str(var_tok))} is not a declared control")
                return
            if var.type.kind != "float" or str(var_tok) in values:
                self.error(var_tok, f"{quoted(str(var_tok))}: a safe control sets each float "
                                    "control at most once")
                return
            value = self._value(expr_tree)
            if value is None:
                return
            if var.bounds is not None and not var.bounds[0] <= value <= var.bounds[1]:
                self.error(expr_tree, f"{value} is outside {quoted(var.name)}'s range "
                                      f"[{var.bounds[0]}, {var.bounds[1]}]")
                return
            values[var.name] = float(value)
        self.safe[name] = SafeControl(name, MappingProxyType(values), name_tok.line or 0)

    def _check_prop_decl(self, st: Tree[Token]) -> None:
        name_tok, expr_tree = _tok(st.children[0]), _tree(st.children[1])
        builder = self._builder()
        f = builder.formula(expr_tree)
        self.errors.extend(builder.errors)
        if f is not None and f.is_temporal():
            self.error(
                expr_tree,
                "a proposition is evaluated on one step; it cannot use "
                "temporal operators (write a property instead)",
            )
            f = None
        if self._declare(name_tok) and f is not None:
            name = str(name_tok)
            self.props[name] = Proposition(name, f, name_tok.line or 0, self._doc(st))
            self.prop_depth[name] = builder.depth

    def _check_property_decl(self, st: Tree[Token]) -> None:
        name_tok, expr_tree = _tok(st.children[0]), _tree(st.children[1])
        builder = self._builder()
        f = builder.formula(expr_tree)
        self.errors.extend(builder.errors)
        if f is not None and not builder.names_used:
            self.error(expr_tree, "property uses no declared signal, control or proposition")
            f = None
        if f is not None and len(atoms := {a.atom_key for a in f.atoms()}) > MAX_ATOMS:
            self.error(expr_tree, f"property reads {len(atoms)} atoms (propositions, boolean "
                       f"signals, comparisons); a monitor takes at most {MAX_ATOMS}")
            f = None
        if self._declare(name_tok, namespace=self.property_lines) and f is not None:
            name = str(name_tok)
            self.properties[name] = Property(name, f, name_tok.line or 0, self._doc(st),
                                             self._written(expr_tree))

    def _builder(self) -> Builder:
        return Builder(self.file, self.text, _Scope(self))

    def _written(self, tree: Tree[Token]) -> str:
        """The source text of `tree`, on one line: what the user wrote, for reports."""
        meta = tree.meta
        rows = self.lines[meta.line - 1 : meta.end_line]
        if len(rows) == 1:
            rows = [rows[0][meta.column - 1 : meta.end_column - 1]]
        else:
            rows = [rows[0][meta.column - 1 :], *rows[1:-1], rows[-1][: meta.end_column - 1]]
        return " ".join(" ".join(row.split("#", 1)[0] for row in rows).split())

    def _doc(self, st: Tree[Token]) -> str:
        """The comment block right above a statement: what the property means."""
        lines = self.lines
        i = _line(st) - 2
        doc: list[str] = []
        while i >= 0 and lines[i].lstrip().startswith("#"):
            doc.append(lines[i].lstrip()[1:].strip())
            i -= 1
        return "\n".join(reversed(doc))


@dataclass
class _Scope:
    """Names visible to a statement: those declared above it."""

    checker: Checker

    def resolve(self, name: str) -> Typed | None:
        c = self.checker
        if name in c.signals:
            t = c.signals[name].type
            if t.kind == "bool":
                return Typed("bool", Ap(name))
            if t.kind == "enum":
                return Typed("enum", expr=Var(name), members=t.members)
            return Typed("num", expr=Var(name))
        if name in c.consts:
            return Typed("num", expr=Var(name))
        if name in c.props:
            return Typed("bool", Ap(name))
        if name in c.members:
            return Typed("member", expr=Var(name), name=name)
        if name in c.broken:
            return ERROR
        return None

    @property
    def nesting(self) -> Mapping[str, int]:
        return self.checker.prop_depth

    def unknown(self, name: str) -> str:
        c = self.checker
        if name in c.all_declared:
            return f"{quoted(name)} is used before its declaration on line {c.all_declared[name]}"
        known = [*c.signals, *c.consts, *c.props, *c.members]
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
        hint = f"; did you mean {quoted(close[0])}?" if close else ""
        return f"unknown name {quoted(name)}{hint}"


def _tok(node: Tree[Token] | Token) -> Token:
    assert isinstance(node, Token), node
    return node


def _tree(node: Tree[Token] | Token) -> Tree[Token]:
    assert isinstance(node, Tree), node
    return node


def _move_lines(tree: Tree[Token], offset: int) -> None:
    """Shift every line number in `tree` by `offset` (iterative: trees may be deep)."""
    if not offset:
        return
    for sub in tree.iter_subtrees():
        if not getattr(sub.meta, "empty", True):
            sub.meta.line += offset
            sub.meta.end_line += offset
        for tok in sub.children:
            if isinstance(tok, Token) and tok.line is not None:
                tok.line += offset
                if tok.end_line is not None:
                    tok.end_line += offset


def _declared_name(st: Tree[Token]) -> str:
    return str(st.children[1] if st.data == "decl" else st.children[0])


def _line(st: Tree[Token]) -> int:
    return int(getattr(st.meta, "line", 1))


class _Exact:
    """Consts exactly: integers as Python ints, so that rounding beyond 2**53 shows; `/`
    and any float operand make a float. Only numbers and consts reach it (checked)."""

    def number(self, value: int | float) -> int | float:
        return value

    def signal(self, name: str) -> int | float:
        raise AssertionError(f"signal {name} in a const")

    member = signal

    def negate(self, a: int | float) -> int | float:
        return -a

    def absolute(self, a: int | float) -> int | float:
        return abs(a)

    def arith(self, op: str, a: int | float, b: int | float, e: BinOp) -> int | float:
        return a / b if op == "/" else a + b if op == "+" else a - b if op == "-" else a * b
