"""What a run reports: a module's status, its obligations and Nagini's diagnostics, read
from the verifier's reply."""

from __future__ import annotations

import ast
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

from hprl.trusted import Trusted
from hprl.verify.modules import Module, sha256

# Calls whose failure Nagini reports at their own position: kind of obligation by name.
_OBLIGATIONS = {"Assert": "assert", "Ensures": "postcondition",
                "Exsures": "exceptional postcondition", "Invariant": "invariant"}


class Status(StrEnum):
    """A module's outcome; every status but PROVED makes the run exit 1."""

    PROVED = "proved"
    TRUSTED = "trusted"  # proved, but under a construct it assumes (`hprl.trusted`)
    IMPORT_UNPROVED = "import_unproved"  # proved, but an annotated import is not
    FAILED = "failed"  # Nagini reported an assertion or contract that may not hold
    TRANSLATION_ERROR = "translation_error"  # syntax, type or unsupported-feature error
    VERIFIER_ERROR = "verifier_error"  # the verifier crashed or ran out of time


@dataclass(frozen=True)
class Diagnostic:
    """One error Nagini reported: `file:line:col: message reason (code)`."""

    file: str
    line: int
    col: int  # 1-based, as in Nagini's --ide-mode
    code: str
    message: str
    reason: str | None = None

    def render(self) -> str:
        reason = f" {self.reason}" if self.reason else ""
        return f"{self.file}:{self.line}:{self.col}: error: {self.message}{reason} ({self.code})"


@dataclass(frozen=True)
class Obligation:
    """An `Assert`/`Ensures`/`Exsures`/`Invariant` of the module, or a failure Nagini
    reported elsewhere (a call's precondition, a permission). Nagini names only failures,
    and Viper stops a path at its first failure: in a module that failed, an obligation it
    did not name is `unreported`, not proved."""

    kind: str
    line: int
    status: str  # "proved", "failed" or "unreported"
    reason: str | None = None


@dataclass(frozen=True)
class ModuleResult:
    path: str
    sha256: str
    status: Status
    seconds: float  # Nagini's own time for this module (from the original run if cached)
    cached: bool
    obligations: tuple[Obligation, ...]
    errors: tuple[Diagnostic, ...]
    trusted: tuple[Trusted, ...] = ()  # what the proof assumes (status TRUSTED unless allowed)

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["status"] = self.status.value
        return data

    @staticmethod
    def from_json(data: dict[str, Any]) -> ModuleResult:
        return ModuleResult(
            data["path"], data["sha256"], Status(data["status"]), data["seconds"],
            data["cached"], tuple(Obligation(**o) for o in data["obligations"]),
            tuple(Diagnostic(**d) for d in data["errors"]),
            tuple(Trusted(**t) for t in data.get("trusted", ())))


@dataclass
class Report:
    results: list[ModuleResult] = field(default_factory=list)
    nagini: str = ""
    verifier_started: bool = False
    startup_seconds: float = 0.0  # JVM start and Viper prelude, when started
    verifier_warm: bool = False  # a kept-warm verifier from an earlier run served this one
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return all(r.status is Status.PROVED for r in self.results)

    def summary(self) -> dict[str, Any]:
        counts = {s.value: sum(r.status is s for r in self.results) for s in Status}
        return {"modules": len(self.results), **counts,
                "cached": sum(r.cached for r in self.results), "nagini": self.nagini,
                "verifier_started": self.verifier_started,
                "verifier_warm": self.verifier_warm,
                "startup_seconds": round(self.startup_seconds, 3),
                "seconds": round(self.seconds, 3)}


def _obligation_spans(tree: ast.Module) -> list[tuple[str, int, int]]:
    """(kind, first line, last line) of each contract call whose failure Nagini reports
    at the call."""
    spans = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            kind = _OBLIGATIONS.get(node.func.id)
            if kind is not None:
                spans.append((kind, node.lineno, node.end_lineno or node.lineno))
    return sorted(spans, key=lambda s: (s[1], s[0]))


def _obligations(module: Module, status: Status,
                 errors: Sequence[Diagnostic]) -> tuple[Obligation, ...]:
    spans = _obligation_spans(module.tree) if module.tree is not None else []
    own = os.path.realpath(module.path)
    mine = [e for e in errors if os.path.realpath(e.file) == own]
    unnamed = "proved" if status is Status.PROVED else "unreported"
    result: list[Obligation] = []
    matched: set[int] = set()
    for kind, first, last in spans:
        hit = [e for e in mine if first <= e.line <= last]
        matched.update(id(e) for e in hit)
        result.append(Obligation(kind, first, "failed" if hit else unnamed,
                                 "; ".join(e.reason or e.message for e in hit) or None))
    if status is Status.FAILED:
        result += [Obligation(e.code.split(":")[0], e.line, "failed", e.reason or e.message)
                   for e in errors if id(e) not in matched]
    return tuple(sorted(result, key=lambda o: o.line))


def result_of(module: Module, reply: dict[str, Any], stage: Path) -> ModuleResult:
    """A module's result from the verifier's reply (`VerifyResult.to_dict()` or an error)
    on its copy under `stage`."""
    sha = sha256(module.source)
    if "error" in reply:
        error = Diagnostic(str(module.path), 1, 1, "verifier.error", reply["error"])
        return ModuleResult(str(module.path), sha, Status.VERIFIER_ERROR, 0.0, False,
                            _obligations(module, Status.VERIFIER_ERROR, []), (error,))
    data = reply["result"]
    errors = tuple(Diagnostic(_shown(d["file"], module, stage), d["startLine"],
                              d["startCol"] + 1,
                              d["code"], d["message"], d.get("reason"))
                   for d in data["diagnostics"])
    if data["success"]:
        status = Status.PROVED
    elif data["translationFailed"]:
        status = Status.TRANSLATION_ERROR
    elif any(e.code == "verifier.error" for e in errors) or data.get("cancelled"):
        status = Status.VERIFIER_ERROR
    else:
        status = Status.FAILED
    return ModuleResult(str(module.path), sha, status, round(data["duration"], 3), False,
                        _obligations(module, status, errors), errors)


def _shown(file: str, module: Module, stage: Path) -> str:
    """A diagnostic's file as the user named it. Viper gives the module's name without its
    folder, so a relative name is the module's own folder's; a file of the private copy
    under `stage` is named by its original."""
    path = Path(file) if os.path.isabs(file) else module.path.parent / file
    if path.is_relative_to(stage):
        path = Path("/") / path.relative_to(stage)
    return str(module.path) if os.path.realpath(path) == os.path.realpath(module.path) \
        else str(path)


def syntax_result(module: Module) -> ModuleResult:
    err = module.syntax_error
    assert err is not None
    error = Diagnostic(str(module.path), err.lineno or 1, err.offset or 1, "syntax.error",
                       f"Syntax error: {err.msg}")
    return ModuleResult(str(module.path), sha256(module.source), Status.TRANSLATION_ERROR,
                        0.0, False, (), (error,))
