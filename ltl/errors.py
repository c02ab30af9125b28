"""Diagnostics for bad specs and formulas: file, line, column, caret snippet, expectation."""

from __future__ import annotations

from dataclasses import dataclass

_SNIPPET = 100  # characters of the offending line shown under a headline


def quoted(text: str, width: int = 60) -> str:
    """`repr(text)`, cut in the middle beyond `width` characters: a 1 MB name must not
    turn one error line into megabytes."""
    if len(text) > width:
        half = (width - 3) // 2
        text = f"{text[:half]}...{text[-half:]}"
    return repr(text)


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
