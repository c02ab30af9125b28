"""What every generated module shares: safe names, Python source for atoms, atomic writes.

Spec text never reaches the output as code: names pass `identifier()` (an identifier, no
keyword, builtin or generated name: `ltl.names`), numbers are printed from their parsed
values, strings through `repr`. Output is written to a temporary directory and moved into
place, so a failure leaves no partial output.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from pathlib import Path

from hprl.ltl.errors import HprlError, quoted
from hprl.ltl.formula import BinOp, Cmp, Op
from hprl.ltl.interpret import Interpreter
from hprl.ltl.names import name_problem
from hprl.ltl.spec import Spec


class CodegenError(HprlError, ValueError):
    """A spec that cannot be turned into a safe module (e.g. a name Python cannot hold)."""


def identifier(name: str) -> str:
    """`name` if it is safe to emit as a Python identifier here; else CodegenError.
    The rule is the spec checker's (`hprl.ltl.names`), so a checked spec always passes."""
    problem = name_problem(name)
    if problem:
        raise CodegenError(f"{quoted(name)} cannot be used as a name in generated Python: "
                           f"it {problem}")
    return name


class PythonSource:
    """The source back end of `ltl.interpret`: Python expressions over the step's signal
    parameters. Names pass `identifier()`, numbers are printed from their values."""

    def number(self, value: int | float) -> str:
        if isinstance(value, float) and not math.isfinite(value):
            raise CodegenError(f"{value} cannot be written as a Python literal")
        return repr(value)

    def signal(self, name: str) -> str:
        return identifier(name)

    def member(self, name: str) -> str:
        return repr(identifier(name))  # an enum member: its name as a string literal

    def negate(self, a: str) -> str:
        return f"(-{a})"

    def absolute(self, a: str) -> str:
        return f"abs({a})"

    def arith(self, op: str, a: str, b: str, e: BinOp) -> str:
        if op not in ("+", "-", "*", "/"):
            raise CodegenError(f"unknown operator {op!r} in {e}")
        return f"({a} {op} {b})"

    def compare(self, op: str, a: str, b: str) -> str:
        if op not in Cmp.OPS:
            raise CodegenError(f"unknown comparison {op!r}")
        return f"({a} {op} {b})"

    def truth(self, value: bool) -> str:
        return repr(value)

    def logic(self, op: Op, args: list[str]) -> str:
        if op is Op.NOT:
            return f"(not {args[0]})"
        a, b = args
        if op is Op.AND:
            return f"({a} and {b})"
        if op is Op.OR:
            return f"({a} or {b})"
        if op is Op.IMPLIES:
            return f"((not {a}) or {b})"
        return f"({a} == {b})"  # EQUIV


def source_of(spec: Spec) -> Interpreter[str]:
    """The walk that prints a spec's atoms as Python source."""
    return Interpreter(PythonSource(), spec.signals, spec.consts, spec.props)


def write_files(files: dict[str, str], out_dir: str | Path) -> list[Path]:
    """Write `files` (name -> text) into `out_dir` through a temporary directory next to
    it, then move them into place. Returns the written paths."""
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        for fname, text in files.items():
            (tmp / fname).write_text(text, encoding="utf-8")
        if not out.exists():
            os.rename(tmp, out)
        else:
            for fname in files:
                os.replace(tmp / fname, out / fname)
            tmp.rmdir()
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [out / fname for fname in files]
