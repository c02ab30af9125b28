"""From text to formulas: the lark grammar (`hprl.lark`), syntax errors, typing.

`parse_formula` reads a bare formula whose identifiers are boolean atoms (or numeric
variables where they appear inside a comparison). Spec files go through `hprl.ltl.spec`,
which uses the same tree builder with a scope of declared names, so typing rules and error
messages are identical in both places.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache, lru_cache
from importlib import resources
from typing import Literal, Protocol

import lark
from lark import Token, Tree

from .errors import Diagnostic, SpecError, quoted, slip
from .formula import (
    FALSE,
    TRUE,
    Abs,
    Ap,
    BinOp,
    Cmp,
    Expr,
    Formula,
    Neg,
    Num,
    Op,
    Var,
    make,
)

ParseTree = Tree[Token]
Node = ParseTree | Token
Kind = Literal["bool", "num", "enum", "member", "free", "error"]


@dataclass(frozen=True)
class Typed:
    """A built subtree with its type. `enum` carries the enum's members; `free` is a bare
    formula's identifier whose role (atom or number) is fixed by where it is used."""

    kind: Kind
    formula: Formula | None = None
    expr: Expr | None = None
    members: tuple[str, ...] = ()
    name: str = ""


ERROR = Typed("error")


class Scope(Protocol):
    """Name resolution for spec files (see `hprl.ltl.spec`)."""

    def resolve(self, name: str) -> Typed | None: ...

    def unknown(self, name: str) -> str:
        """The message for a name that does not resolve (with a "did you mean")."""
        ...

    @property
    def nesting(self) -> Mapping[str, int]:
        """The operator nesting of each proposition, as if written out where it is used."""
        ...


_UNARY = {
    "!": Op.NOT, "¬": Op.NOT, "X": Op.X, "○": Op.X, "F": Op.F, "◇": Op.F,
    "G": Op.G, "□": Op.G, "Y": Op.Y, "Z": Op.Z, "O": Op.O, "H": Op.H,
}  # fmt: skip
_BINARY = {
    "->": Op.IMPLIES, "→": Op.IMPLIES, "<->": Op.EQUIV, "↔": Op.EQUIV,
    "|": Op.OR, "||": Op.OR, "∨": Op.OR, "&": Op.AND, "&&": Op.AND, "∧": Op.AND,
    "U": Op.U, "R": Op.R, "W": Op.W, "M": Op.M, "Rbar": Op.RBAR, "R\u0304": Op.RBAR,
    "S": Op.S, "T": Op.T,
}  # fmt: skip
_TERMINAL_NAMES = {
    "NAME": "a name", "NUMBER": "a number", "UNARY": "a unary operator",
    "TEMPORAL": "a temporal operator", "CMP": "a comparison", "ADD": "'+' or '-'",
    "MUL": "'*' or '/'", "AND": "'&'", "OR": "'|'", "IMPLIES": "'->'", "EQUIV": "'<->'",
    "TRUE": "'true'", "FALSE": "'false'", "DECL_KIND": "'signal' or 'control'",
    "SCALAR_TYPE": "a type (bool, int, float, enum)", "$END": "end of input",
}  # fmt: skip


#: Deepest operator nesting accepted (`X X ... a`, `a & (b & ...)`, `1 + 2 + ...`), with
#: the propositions a formula uses counted as if written out. NNF, simplification and the
#: formula printer are iterative; the passes that still recurse (this builder, expression
#: printing, the monitor tableau, atom evaluation, code generation) take at most about
#: 3 frames per level, so at this limit they need about 320 of Python's 1000 frames, and
#: generated modules stay below Python's 200 nested parentheses. See docs/syntax.md.
MAX_NESTING = 100
#: Distinct atoms one property may read: a monitor letter is a 64-bit mask of them.
MAX_ATOMS = 64
#: Integers are kept as floats (as numpy does for mixed columns): beyond 2**53 they would
#: silently round, so larger integer literals and consts are refused.
MAX_EXACT_INT = 2**53
_NESTING_NODES = frozenset({"unary", "binary", "neg", "abs", "arith", "compare"})


def nesting(tree: Node, inner: Mapping[str, int]) -> tuple[int, Node | None]:
    """The operator nesting depth of `tree` (a name in `inner` adds its own depth) and the
    first node, leftmost, nested deeper than `MAX_NESTING` (None when within the limit).

    Iterative, so it copes with any tree lark returns (lark's LALR parser does not recurse).
    """
    deepest = 0
    stack: list[tuple[Node, int]] = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, Token):
            continue
        depth += node.data in _NESTING_NODES
        if node.data == "name":
            depth += inner.get(str(node.children[0]), 0)
        if depth > MAX_NESTING:
            return depth, node
        deepest = max(deepest, depth)
        stack.extend((c, depth) for c in reversed(node.children))
    return deepest, None


_RESERVED = re.compile(
    r"(Rbar|true|false|abs|signal|control|const|prop|property|enum|bool|int|float)(?![A-Za-z0-9_])"
)


@cache
def _parser(start: str) -> lark.Lark:
    grammar = resources.files("hprl.ltl").joinpath("hprl.lark").read_text(encoding="utf-8")
    return lark.Lark(grammar, start=start, parser="lalr", propagate_positions=True)


@lru_cache(maxsize=8)
def _line_starts(text: str) -> list[int]:
    return [0, *(m.end() for m in re.finditer("\n", text))]


def _line_of(text: str, line: int) -> str:
    """Line `line` (1-based, lines end at "\n" as lark counts them); cached per text, so
    reporting many errors in a large spec stays linear."""
    starts = _line_starts(text)
    if not 0 < line <= len(starts):
        return ""
    end = starts[line] - 1 if line < len(starts) else len(text)
    return text[starts[line - 1] : end].rstrip("\r")


def _describe_expected(parser: lark.Lark, expected: set[str]) -> str:
    words: set[str] = set()
    for name in expected:
        if name in _TERMINAL_NAMES:
            words.add(_TERMINAL_NAMES[name])
            continue
        try:
            pattern = parser.get_terminal(name).pattern
        except KeyError:
            words.add(name)
            continue
        words.add(f"'{pattern.value}'" if pattern.type == "str" else name.lower())
    return ", ".join(sorted(words))


def syntax_error(
    parser: lark.Lark, err: lark.exceptions.LarkError, file: str, text: str
) -> Diagnostic:
    """Turn a lark exception into one diagnostic at the offending character."""
    if isinstance(err, lark.exceptions.UnexpectedEOF) or (
        isinstance(err, lark.exceptions.UnexpectedToken) and err.token.type == "$END"
    ):
        expected = err.expected
        stripped = text.rstrip()
        line = stripped.count("\n") + 1
        column = len(stripped) - (stripped.rfind("\n") + 1) + 1
        return Diagnostic(
            f"unexpected end of input; expected {_describe_expected(parser, set(expected))}",
            file,
            line,
            column,
            _line_of(text, line),
        )
    if isinstance(err, lark.exceptions.UnexpectedToken | lark.exceptions.UnexpectedCharacters):
        found = slip(_line_of(text, err.line), err.column)
        if found is not None:
            written, column, meant = found
            return Diagnostic(f"unexpected {quoted(written)}; did you mean {meant}?", file,
                              err.line, column, _line_of(text, err.line), len(written))
    if isinstance(err, lark.exceptions.UnexpectedToken):
        tok = err.token
        return Diagnostic(
            f"unexpected {quoted(str(tok.value))}; "
            f"expected {_describe_expected(parser, set(err.expected))}",
            file,
            err.line,
            err.column,
            _line_of(text, err.line),
            max(1, len(str(tok.value))),
        )
    if isinstance(err, lark.exceptions.UnexpectedCharacters):
        pos = err.pos_in_stream or 0
        word = _RESERVED.match(text, pos)
        if word:
            return Diagnostic(
                f"{word.group(1)!r} is a reserved word and cannot be used here",
                file,
                err.line,
                err.column,
                _line_of(text, err.line),
                len(word.group(1)),
            )
        char = text[pos] if 0 <= pos < len(text) else "?"
        allowed = _describe_expected(parser, set(err.allowed or ()))
        more = f"; expected {allowed}" if allowed else ""
        return Diagnostic(
            f"unexpected character {char!r}{more}",
            file,
            err.line,
            err.column,
            _line_of(text, err.line),
        )
    return Diagnostic(f"syntax error: {err}", file, 1, 1, _line_of(text, 1))


class Builder:
    """Builds formulas from parse trees, type-checking as it goes and collecting errors.

    With `scope=None` identifiers are free (bare formulas); with a scope they must be
    declared. Errors never stop the walk, so one pass reports every problem.
    """

    def __init__(self, file: str, text: str, scope: Scope | None = None) -> None:
        self.file = file
        self.text = text
        self.scope = scope
        self.errors: list[Diagnostic] = []
        self.names_used: set[str] = set()
        self.depth = 0

    # -- diagnostics -------------------------------------------------------------------

    def error(self, node: Node, message: str) -> Typed:
        line, column, width = _position(node)
        self.errors.append(
            Diagnostic(message, self.file, line, column, _line_of(self.text, line), width)
        )
        return ERROR

    # -- coercions -----------------------------------------------------------------------

    def as_formula(self, node: Node, t: Typed, role: str) -> Formula | None:
        if t.kind == "bool":
            return t.formula
        if t.kind == "free":
            return Ap(t.name)
        if t.kind == "error":
            return None
        what = {"num": "a number", "enum": "an enum value", "member": "an enum value"}[t.kind]
        self.error(node, f"{what} used as {role}; compare it to get a truth value")
        return None

    def as_number(self, node: Node, t: Typed) -> Expr | None:
        if t.kind == "num":
            return t.expr
        if t.kind == "free":
            return Var(t.name)
        if t.kind == "error":
            return None
        what = {"bool": "a truth value", "enum": "an enum value", "member": "an enum value"}
        self.error(node, f"{what[t.kind]} used as a number")
        return None

    # -- the walk ------------------------------------------------------------------------

    def formula(self, tree: Node) -> Formula | None:
        """Build `tree` as a formula (type bool)."""
        if not self.shallow(tree):
            return None
        return self.as_formula(tree, self.build(tree), "a formula")

    def number(self, tree: Node) -> Expr | None:
        """Build `tree` as an arithmetic expression (type num)."""
        if not self.shallow(tree):
            return None
        return self.as_number(tree, self.build(tree))

    def shallow(self, tree: Node) -> bool:
        """The nesting limit, checked before anything recurses over the tree; sets
        `self.depth` (propositions used count with their own depth)."""
        inner = self.scope.nesting if self.scope is not None else {}
        self.depth, deep = nesting(tree, inner)
        if deep is not None:
            props = ", counting the propositions used as written out" if inner else ""
            self.error(deep, f"nested too deeply: more than {MAX_NESTING} operators{props} "
                             "(the limit, see docs/syntax.md)")
        return deep is None

    def build(self, node: Node) -> Typed:
        if isinstance(node, Token):  # pragma: no cover - every token sits under a rule
            return self.error(node, f"unexpected {node.value!r}")
        handler = getattr(self, f"_on_{node.data}")
        result: Typed = handler(node)
        return result

    def _on_formula(self, node: ParseTree) -> Typed:
        return self.build(node.children[0])

    def _on_true(self, node: ParseTree) -> Typed:
        return Typed("bool", TRUE)

    def _on_false(self, node: ParseTree) -> Typed:
        return Typed("bool", FALSE)

    def _on_number(self, node: ParseTree) -> Typed:
        tok = node.children[0]
        text = str(tok)
        is_int = not any(c in text for c in ".eE")
        if is_int and (len(text.lstrip("0")) > 16 or int(text) > MAX_EXACT_INT):
            return self.error(tok, f"integer {quoted(text)} is beyond 2**53 and would not be "
                                   "exact; write it as a float (with a '.') to round it")
        try:
            return Typed("num", expr=Num(float(int(text)) if is_int else float(text), is_int))
        except (ValueError, OverflowError):
            return self.error(tok, f"number {quoted(text)} is out of range")

    def _on_name(self, node: ParseTree) -> Typed:
        tok = node.children[0]
        name = str(tok)
        if self.scope is None:
            return Typed("free", name=name)
        found = self.scope.resolve(name)
        if found is None:
            return self.error(tok, self.scope.unknown(name))
        if found.kind != "member":
            self.names_used.add(name)
        return found

    def _on_unary(self, node: ParseTree) -> Typed:
        op_tok, operand = node.children
        op = _UNARY[str(op_tok)]
        inner = self.as_formula(operand, self.build(operand), f"operand of {op.value!r}")
        return ERROR if inner is None else Typed("bool", make(op, inner))

    def _on_binary(self, node: ParseTree) -> Typed:
        left, op_tok, right = node.children
        op = _BINARY[str(op_tok)]
        role = f"operand of {op.value!r}"
        a = self.as_formula(left, self.build(left), role)
        b = self.as_formula(right, self.build(right), role)
        if a is None or b is None:
            return ERROR
        return Typed("bool", make(op, a, b))

    def _on_neg(self, node: ParseTree) -> Typed:
        operand = node.children[0]
        e = self.as_number(operand, self.build(operand))
        return ERROR if e is None else Typed("num", expr=Neg(e))

    def _on_abs(self, node: ParseTree) -> Typed:
        operand = node.children[0]
        e = self.as_number(operand, self.build(operand))
        return ERROR if e is None else Typed("num", expr=Abs(e))

    def _on_arith(self, node: ParseTree) -> Typed:
        left, op_tok, right = node.children
        a = self.as_number(left, self.build(left))
        b = self.as_number(right, self.build(right))
        if a is None or b is None:
            return ERROR
        return Typed("num", expr=BinOp(str(op_tok), a, b))

    def _on_compare(self, node: ParseTree) -> Typed:
        left, op_tok, right = node.children
        op = str(op_tok)
        a, b = self.build(left), self.build(right)
        if "error" in (a.kind, b.kind):
            return ERROR
        if a.kind in ("enum", "member") or b.kind in ("enum", "member"):
            return self._compare_enums(node, op, a, b)
        if a.kind == "bool" or b.kind == "bool":
            meant = {"==": "; did you mean '<->'?", "!=": "; did you mean '!(... <-> ...)'?"}
            return self.error(node, f"truth values cannot be compared with {op!r}"
                                    f"{meant.get(op, '')}")
        ea, eb = self.as_number(left, a), self.as_number(right, b)
        if ea is None or eb is None:
            return ERROR
        return Typed("bool", Ap(Cmp(op, ea, eb)))

    def _compare_enums(self, node: ParseTree, op: str, a: Typed, b: Typed) -> Typed:
        if op not in ("==", "!="):
            return self.error(node, f"enum values can only be compared with == or !=, not {op}")
        for this, other in ((a, b), (b, a)):
            if this.kind == "enum" and other.kind == "member":
                if other.name not in this.members:
                    allowed = ", ".join(this.members)
                    return self.error(
                        node,
                        f"{quoted(other.name)} is not a value of this enum (expected {allowed})",
                    )
                break
            if this.kind == "enum" and other.kind == "enum":
                if this.members != other.members:
                    return self.error(node, "comparing values of two different enum types")
                break
        else:
            if a.kind == b.kind == "member":
                return self.error(node, "comparing two enum literals; compare a signal instead")
            return self.error(node, "comparing an enum value with a number or truth value")
        assert a.expr is not None and b.expr is not None
        return Typed("bool", Ap(Cmp(op, a.expr, b.expr)))


def _position(node: Node) -> tuple[int, int, int]:
    if isinstance(node, Token):
        return node.line or 1, node.column or 1, max(1, len(str(node.value)))
    meta = node.meta
    if getattr(meta, "empty", True):
        return 1, 1, 1
    width = meta.end_column - meta.column if meta.end_line == meta.line else 1
    return meta.line, meta.column, max(1, width)


def parse_tree(text: str, start: str, file: str) -> ParseTree:
    """Parse `text` from rule `start`, raising `SpecError` on a syntax error."""
    parser = _parser(start)
    try:
        return parser.parse(text)
    except lark.exceptions.LarkError as err:
        raise SpecError([syntax_error(parser, err, file, text)]) from None


def parse_formula(text: str, *, file: str = "<formula>") -> Formula:
    """Parse a bare formula. Identifiers are boolean atoms, or numeric variables where
    they sit inside a comparison (`dist < 10.0`)."""
    if not isinstance(text, str):
        raise TypeError(f"parse_formula takes the formula's text (str), not {type(text).__name__}")
    tree = parse_tree(text, "formula", file)
    builder = Builder(file, text)
    f = builder.formula(tree)
    if builder.errors or f is None:
        raise SpecError(builder.errors or [Diagnostic("not a formula", file, 1, 1)])
    return f
