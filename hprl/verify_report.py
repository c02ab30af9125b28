"""How `hprl-verify` shows a run: a progress line per module, JSON lines, JUnit XML, and
the lines of its mutants and BMC checks."""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

from hprl.mutants import Outcome
from hprl.verify import ModuleResult, Report, Status
from hprl.verify.checks import BmcCheck


def progress_lines(result: ModuleResult, done: int, total: int) -> list[str]:
    """`[k/n] path: proved|FAILED|TRANSLATION ERROR ...`, then each failure as
    `file:line:col: error: message reason (code)`."""
    failed = sum(o.status == "failed" for o in result.obligations)
    n = len(result.obligations)
    what = {Status.PROVED: f"proved ({n} obligations"
                           + (f", {len(result.trusted)} trusted constructs allowed)"
                              if result.trusted else ")"),
            Status.TRUSTED: f"TRUSTED ({n} obligations proved under {len(result.trusted)} "
                            f"trusted constructs; --allow-trusted accepts them)",
            Status.IMPORT_UNPROVED: f"IMPORT UNPROVED ({n} obligations proved, but not "
                                    f"every annotated module it imports)",
            Status.FAILED: f"FAILED ({failed} of {n} obligations)",
            Status.TRANSLATION_ERROR: "TRANSLATION ERROR (not verified)",
            Status.VERIFIER_ERROR: "VERIFIER ERROR (not verified)"}[result.status]
    when = "cached" if result.cached else f"{result.seconds:.1f} s"
    return [f"[{done}/{total}] {result.path}: {what}, {when}",
            *(f"  {t.render(result.path)}" for t in result.trusted),
            *(f"  {e.render()}" for e in result.errors)]


@dataclass(frozen=True)
class Case:
    """A JUnit test case besides the proofs' (a mutant, a BMC check): failed when
    `failure` is given."""

    classname: str
    name: str
    failure: str | None = None


def mutant_name(outcome: Outcome) -> str:
    m = outcome.mutant
    return f"mutant {m.operator} in {m.method} line {m.line}"


def mutant_verdict(outcome: Outcome) -> str:
    return (f"killed by {outcome.killed_by}" if outcome.killed else
            "SURVIVED (Nagini proved it: a contract is missing)"
            if outcome.status is Status.PROVED else
            f"NOT KILLED ({outcome.status.value.replace('_', ' ')})")


def mutant_line(outcome: Outcome, done: int, total: int) -> str:
    """`[k/n] mutant <operator> in <method> line N (<what>): killed by <obligation>` or
    `SURVIVED`."""
    return (f"[{done}/{total}] {mutant_name(outcome)} ({outcome.mutant.description}): "
            f"{mutant_verdict(outcome)}")


def mutant_case(outcome: Outcome) -> Case:
    return Case(outcome.original, mutant_name(outcome),
                None if outcome.killed else mutant_verdict(outcome))


def mutant_json(outcome: Outcome) -> str:
    """One JSON line per mutant (its source left out: it is the original but one edit)."""
    return json.dumps({"mutant": dataclasses.asdict(outcome.mutant) | {"source": None},
                       "original": outcome.original, "status": outcome.status.value,
                       "killed": outcome.killed, "killed_by": outcome.killed_by})


def mutants_line(outcomes: Sequence[Outcome]) -> str:
    """The kill rate: `hprl-verify: mutants: K of N killed (R%)`."""
    killed = sum(o.killed for o in outcomes)
    rate = f"{100 * killed / len(outcomes):.0f}%" if outcomes else "no mutants"
    return f"hprl-verify: mutants: {killed} of {len(outcomes)} killed ({rate})"


def bmc_case(check: BmcCheck) -> Case:
    if check.refusal is not None:
        return Case(check.path, "bmc: enforceable", f"COUNTEREXAMPLE: {check.refusal}")
    return Case(check.path, f"bmc {check.k} steps", _bmc_found(check))


def bmc_lines(check: BmcCheck) -> list[str]:
    """`<shield>: bmc: no violation of ... within K steps (z3)`, or the counterexample:
    what was observed, proposed and sent at each step up to the violation."""
    found, cex = _bmc_found(check), check.counterexample
    if found is None:
        return [f"{check.path}: bmc: no violation of {', '.join(check.properties)} within "
                f"{check.k} steps (z3)"]
    steps = [] if cex is None else [
        f"  step {i}: observe {_values(obs)}; propose {_values(ctrl)}; sent {_values(sent)}"
        for i, ((obs, ctrl), sent) in enumerate(zip(cex.steps, cex.sent, strict=True), 1)]
    return [f"{check.path}: bmc: {found}", *steps]


def bmc_json(check: BmcCheck) -> str | None:
    """A shield's check as one JSON line (a refused spec has none: no shield to check)."""
    if check.refusal is not None:
        return None
    cex = check.counterexample
    return json.dumps({"bmc": check.path, "k": check.k,
                       "counterexample": None if cex is None else dataclasses.asdict(cex)})


def _bmc_found(check: BmcCheck) -> str | None:
    if check.refusal is not None:
        return f"COUNTEREXAMPLE: {check.refusal}"
    cex = check.counterexample
    return None if cex is None else (f"COUNTEREXAMPLE: {cex.property} violated at step "
                                     f"{len(cex.steps)}")


def _values(values: dict[str, object]) -> str:
    return ", ".join(f"{n}={v}" for n, v in values.items())


def summary_line(report: Report) -> str:
    s = report.summary()
    parts = [f"{s[st.value]} {st.value.replace('_', ' ')}" for st in Status
             if s[st.value] or st is Status.PROVED]
    started = (", warm verifier" if report.verifier_warm
               else f", verifier start {report.startup_seconds:.1f} s" if report.verifier_started
               else ", no verifier started")
    return (f"hprl-verify: {', '.join(parts)}; {s['modules']} module(s), {s['cached']} cached, "
            f"in {report.seconds:.2f} s{started} (Nagini {report.nagini})")


def json_lines(report: Report) -> list[str]:
    """One object per module, then `{"summary": {...}}`."""
    return [*(json.dumps(r.to_json()) for r in report.results),
            json.dumps({"summary": report.summary()})]


def write_junit(report: Report, path: Path, extra: Sequence[Case] = ()) -> None:
    """A testsuite per run, a testcase per obligation (named `kind at line N`) plus one
    per translation or verifier error, then the `extra` cases (mutants, BMC); written
    whole, then moved into place."""
    suite = ET.Element("testsuite", name="hprl-verify", time=f"{report.seconds:.3f}")
    cases = failures = errors = 0
    for more in extra:
        case = ET.SubElement(suite, "testcase", classname=more.classname, name=more.name,
                             time="0")
        cases += 1
        if more.failure is not None:
            failures += 1
            ET.SubElement(case, "failure", type="check", message=more.failure)
    for result in report.results:
        classname = result.path
        if result.status in (Status.TRANSLATION_ERROR, Status.VERIFIER_ERROR):
            case = ET.SubElement(suite, "testcase", classname=classname,
                                 name=result.status.value.replace("_", " "),
                                 time=f"{result.seconds:.3f}")
            ET.SubElement(case, "error", message=result.errors[0].render(),
                          type=result.status.value).text = "\n".join(
                              e.render() for e in result.errors)
            cases, errors = cases + 1, errors + 1
            continue
        if not result.obligations:  # nothing to list: the module itself is the case
            ET.SubElement(suite, "testcase", classname=classname, name="module",
                          time=f"{result.seconds:.3f}")
            cases += 1
        for t in result.trusted:  # a failure unless allowed
            case = ET.SubElement(suite, "testcase", classname=classname,
                                 name=f"trusted construct at line {t.line}", time="0")
            cases += 1
            if result.status is Status.TRUSTED:
                failures += 1
                ET.SubElement(case, "failure", type="trusted", message=t.render(result.path))
        for e in (e for e in result.errors if e.code == "import.unproved"):
            case = ET.SubElement(suite, "testcase", classname=classname,
                                 name=f"import at line {e.line}", time="0")
            cases, failures = cases + 1, failures + 1
            ET.SubElement(case, "failure", type="import", message=e.render())
        for ob in result.obligations:
            case = ET.SubElement(suite, "testcase", classname=classname,
                                 name=f"{ob.kind} at line {ob.line}", time="0")
            cases += 1
            if ob.status == "failed":
                failures += 1
                ET.SubElement(case, "failure", type="verification",
                              message=f"{result.path}:{ob.line}: {ob.reason}")
            elif ob.status == "unreported":
                ET.SubElement(case, "skipped",
                              message="not reported: Viper stops a path at its first failure")
    suite.set("tests", str(cases))
    suite.set("failures", str(failures))
    suite.set("errors", str(errors))
    path.parent.mkdir(parents=True, exist_ok=True)
    part = path.with_name(f".{path.name}.{os.getpid()}.part")
    ET.ElementTree(suite).write(part, encoding="utf-8", xml_declaration=True)
    part.replace(path)
