"""Diagnostics for bad specs and formulas: file, line, column, caret snippet, expectation."""

from __future__ import annotations

import re
from dataclasses import dataclass

_SNIPPET = 100  # characters of the offending line shown under a headline


def quoted(text: str, width: int = 60) -> str:
    """`repr(text)`, cut in the middle beyond `width` characters: a 1 MB name must not
    turn one error line into megabytes."""
    if len(text) > width:
        half = (width - 3) // 2
        text = f"{text[:half]}...{text[-half:]}"
    return repr(text)


def count(n: int, noun: str) -> str:
    """`1 property`, `2 properties`: a number of things, in a report."""
    plural = {"property": "properties"}.get(noun, f"{noun}s")
    return f"{n} {noun if n == 1 else plural}"


#: Other tools' spellings and what hprl writes for them: a syntax error whose offending
#: character lies in one of these patterns (on its line) says "did you mean" instead of
#: listing what the grammar expected. First match wins; group `s`, where there is one, is
#: the slip itself (the rest of the match is context).
SLIPS: tuple[tuple[re.Pattern[str], str], ...] = tuple((re.compile(p), meant) for p, meant in (
    (r"^\s*prop\s+\w+\s*(?P<s>=)", "':='"),
    (r"^\s*property\s+\w+\s*(?P<s>:=|=)", "':'"),
    (r"^\s*const\s+\w+\s*(?P<s>:=)", "'='"),
    (r"<=>", "'<->'"),
    (r"==>|=>", "'->'"),
    (r"=<", "'<='"),
    (r"(?<![=!<>:])=(?![=<>])", "'=='"),
    (r"~", "'!'"),
    (r"/\\", "'&'"),
    (r"\\/", "'|'"),
    (r"\b(?P<s>not)\b\s*.", "'!'"),
    (r"\band\b", "'&'"),
    (r"\bor\b", "'|'"),
    (r"\bimplies\b", "'->'"),
    (r"\biff\b", "'<->'"),
    (r"\b(?P<s>always)\b\s*.", "'G'"),
    (r"\b(?P<s>eventually)\b\s*.", "'F'"),
    (r"\b(?P<s>next)\b\s*.", "'X'"),
    (r"\buntil\b", "'U'"),
))  # fmt: skip


def slip(line: str, column: int) -> tuple[str, int, str] | None:
    """What the writer of `line` probably meant at `column` (1-based), from `SLIPS`: the
    slip as written, its column, and hprl's spelling."""
    for pattern, meant in SLIPS:
        for m in pattern.finditer(line):
            if m.start() <= column - 1 < m.end():
                group = "s" if "s" in pattern.groupindex else 0
                return m.group(group), m.start(group) + 1, meant
    return None


@dataclass(frozen=True)
class Diagnostic:
    """One problem at one place. Lines and columns are 1-based; `width` is the caret span."""

    message: str
    file: str
    line: int
    column: int
    source_line: str = ""
    width: int = 1

    def headline(self) -> str:
        """The one-line form: `file:line:col: error: message` (line 0: the whole file)."""
        where = f"{self.file}:{self.line}:{self.column}" if self.line else self.file
        return f"{where}: error: {self.message}"

    def render(self) -> str:
        """Headline, the offending line and a caret under the offending span."""
        if not self.source_line:
            return self.headline()
        # one column per character, nothing that would break or restyle the output line
        text = "".join(c if c.isprintable() else "?" for c in self.source_line.expandtabs(1))
        column = self.column
        if len(text) > _SNIPPET:  # a window around the column, so a huge line stays short
            start = max(0, column - 1 - _SNIPPET // 2)
            head = "..." if start else ""
            tail = "..." if start + _SNIPPET < len(text) else ""
            text = head + text[start : start + _SNIPPET] + tail
            column += len(head) - start
        span = max(1, min(self.width, len(text) - column + 1))
        return f"{self.headline()}\n    {text}\n    {' ' * (column - 1)}{'^' * span}"


class HprlError(Exception):
    """The base of every error hprl reports about its input (a spec, a trace, a signal row,
    a model file, a limit): one `except HprlError` separates bad input from bugs."""


class SpecError(HprlError):
    """Every problem found in a spec or formula; the parser raises nothing else on bad input.

    `str(err)` renders all diagnostics with carets; `err.diagnostics` holds them.
    """

    def __init__(self, diagnostics: list[Diagnostic]) -> None:
        if not diagnostics:
            raise ValueError("SpecError needs at least one diagnostic")
        self.diagnostics = sorted(diagnostics, key=lambda d: (d.file, d.line, d.column))
        super().__init__(self.render())

    @property
    def first(self) -> Diagnostic:
        return self.diagnostics[0]

    # convenience accessors for the first (usually the only) problem
    @property
    def file(self) -> str:
        return self.first.file

    @property
    def line(self) -> int:
        return self.first.line

    @property
    def column(self) -> int:
        return self.first.column

    def render(self) -> str:
        return "\n".join(d.render() for d in self.diagnostics)
