"""Offline checking: read a whole trace (`trace_files`: CSV, JSON Lines, Parquet), evaluate
the propositions on numpy columns, run every property's automaton over the letter array,
and render the verdicts (text, JSON, per step).

The run is vectorised by chunks: the trace is cut into C chunks of length L and each chunk
is run from *every* automaton state at once (numpy, one gather per position for all
chunks), which gives each chunk's state-to-state map; stitching C maps is a short loop.
That is O(n·k) numpy work plus O(n/L + L) Python steps, and it visits exactly the states
`Monitor.step` would (a test checks this). A decided verdict never changes again, so the
step where a property became decided is found by re-running only the chunk where it did.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hprl.ltl.errors import count
from hprl.ltl.spec import Spec

from .automaton import DENSE_ATOMS, Verdict, pack
from .construction import DEFAULT_MAX_STATES, OnTheFly
from .monitor import machine_of
from .product import Machine, Product
from .signals import AtomEvaluator, SignalError, signals_used
from .trace_files import TraceError, read_trace, trace_line


@dataclass(frozen=True)
class PropertyResult:
    """The final verdict of one property and the step (0-based) where it was decided."""

    property: str
    verdict: Verdict
    decided_at: int | None


@dataclass(frozen=True)
class TraceReport:
    file: str
    steps: int
    results: tuple[PropertyResult, ...]
    columns: Mapping[str, np.ndarray]

    @property
    def violated(self) -> bool:
        return any(r.verdict is Verdict.VIOLATED for r in self.results)


def check_trace(spec: Spec, path: str | Path, max_states: int = DEFAULT_MAX_STATES, *,
                ignore: Collection[str] = (), ignore_unknown: bool = False) -> TraceReport:
    """Read, validate and monitor a trace file (`read_trace`: formats, `ignore`); raises
    `TraceError` on bad input."""
    columns = read_trace(spec, path, ignore=ignore, ignore_unknown=ignore_unknown)
    results = check_columns(spec, columns, max_states)
    steps = len(next(iter(columns.values()))) if columns else 0
    return TraceReport(str(path), steps, results, columns)


def check_columns(spec: Spec, columns: Mapping[str, np.ndarray],
                  max_states: int = DEFAULT_MAX_STATES) -> tuple[PropertyResult, ...]:
    """Every property's verdict on validated columns (one array per signal)."""
    machines = {name: machine_of(p.formula, max_states) for name, p in spec.properties.items()}
    keys = tuple(sorted({a for m in machines.values() for a in m.atoms}))
    values = dict(zip(keys, AtomEvaluator(spec).values(keys, columns), strict=True))
    n = len(next(iter(columns.values())))
    out = []
    for name, machine in machines.items():
        word = (pack([values[a] for a in machine.atoms]) if machine.atoms
                else np.zeros(n, np.int64))
        state, decided = run_letters(machine, np.asarray(word, dtype=np.int64))
        out.append(PropertyResult(name, machine.verdicts[state], decided))
    return tuple(out)


# a letter table of states × distinct letters of the trace is used up to this many cells
_TABLE_CELLS = 1 << 24
VECTOR_STATES = 64


def run_letters(machine: Machine, word: np.ndarray) -> tuple[int, int | None]:
    """The final state after `word` and the first index after which the verdict is
    decided (None if it never is)."""
    n = len(word)
    if machine.verdicts[machine.initial] is not Verdict.PENDING:
        return machine.initial, 0 if n else None
    if isinstance(machine, Product):  # each part on its own letters, then combined
        runs = [run_letters(p, machine.project_word(j, word))
                for j, p in enumerate(machine.parts)]
        final = machine.state_of(tuple(s for s, _ in runs))
        verdicts = [p.verdicts[s] for p, (s, _) in zip(machine.parts, runs, strict=True)]
        steps = [d for _, d in runs]
        if Verdict.VIOLATED in verdicts:
            decided = min(d for v, d in zip(verdicts, steps, strict=True)
                          if v is Verdict.VIOLATED and d is not None)
            return final, decided
        if all(v is Verdict.SATISFIED for v in verdicts):
            return final, max(d for d in steps if d is not None)
        return final, None
    if isinstance(machine, OnTheFly):
        return _first_decided(machine.successor, machine.verdicts, word, machine.initial, 0)
    if len(machine.atoms) <= DENSE_ATOMS:
        table = np.asarray(machine.transitions, dtype=np.intp)
    else:  # the dense table over the letters that actually occur
        uniq, inverse = np.unique(word, return_inverse=True)
        k = machine.num_states
        if k * len(uniq) > _TABLE_CELLS:
            return _first_decided(machine.successor, machine.verdicts, word, machine.initial, 0)
        states = np.repeat(np.arange(k, dtype=np.int64), len(uniq))
        table = machine.decisions.successors(states, np.tile(uniq, k)).reshape(k, len(uniq))
        word = inverse.ravel()
    return _run_table(table, list(machine.verdicts), word, machine.initial)


def _run_table(
    table: np.ndarray, verdicts: list[Verdict], word: np.ndarray, state: int
) -> tuple[int, int | None]:
    n = len(word)
    k, width = table.shape
    decided = [v is not Verdict.PENDING for v in verdicts]
    rows = table.tolist()

    def step(s: int, letter: int) -> int:
        return int(rows[s][letter])

    # in a minimal automaton all violated (all satisfied) states are equivalent, so a
    # decided state is an absorbing sink: the run can stop there
    length = max(16, math.isqrt(n // 4))
    # running each chunk from every state costs n·k gathers: past VECTOR_STATES states
    # one plain lookup per step is cheaper
    chunks = n // length if k <= VECTOR_STATES else 0
    if chunks:
        flat = table.astype(np.intp).ravel()
        cols = word[: chunks * length].reshape(chunks, length).T.copy()
        maps = np.broadcast_to(np.arange(k, dtype=np.intp) * width, (chunks, k)).copy()
        for t in range(length):
            maps = flat[maps + cols[t][:, None]]
            maps *= width
        ends = (maps // width).tolist()
        for c in range(chunks):
            end = ends[c][state]
            if decided[end]:
                return _first_decided(step, verdicts, word[c * length : (c + 1) * length],
                                      state, c * length)
            state = end
    return _first_decided(step, verdicts, word[chunks * length :], state, chunks * length)


def _first_decided(
    step: Callable[[int, int], int], verdicts: Sequence[Verdict], word: np.ndarray,
    state: int, offset: int,
) -> tuple[int, int | None]:
    for i, letter in enumerate(word.tolist()):
        state = step(state, letter)
        if verdicts[state] is not Verdict.PENDING:
            return state, offset + i
    return state, None


def render_text(spec: Spec, report: TraceReport, context: int = 2) -> list[str]:
    """Human report: per property the verdict and decision step; for a violation the
    offending step with the values of the signals it reads, `context` steps around it."""
    bad = sum(r.verdict is Verdict.VIOLATED for r in report.results)
    lines = [f"{report.file}: {count(report.steps, 'step')}, "
             f"{count(len(report.results), 'property')}, {bad} violated"]
    width = max((len(r.property) for r in report.results), default=0)
    for r in report.results:
        when = (f"decided at step {r.decided_at}" if r.decided_at is not None
                else f"undecided after {report.steps} steps")
        lines.append(f"  {r.property:<{width}}  {r.verdict.value:<9}  {when}")
        if r.verdict is Verdict.VIOLATED and r.decided_at is not None:
            names = signals_used(spec, [spec.properties[r.property].formula])
            lo, hi = max(0, r.decided_at - context), min(report.steps, r.decided_at + context + 1)
            cells = [[str(report.columns[n][i].item() if hasattr(report.columns[n][i], "item")
                          else report.columns[n][i]) for n in names] for i in range(lo, hi)]
            widths = [max(len(n), *(len(c[j]) for c in cells)) for j, n in enumerate(names)]
            head = "  ".join(n.ljust(w) for n, w in zip(names, widths, strict=True))
            lines.append(f"       {'step':>7}  {head}".rstrip())
            for i, row in zip(range(lo, hi), cells, strict=True):
                mark = "  -> " if i == r.decided_at else "     "
                body = "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True))
                lines.append(f"  {mark}{i:>7}  {body}".rstrip())
    return lines


def render_json(report: TraceReport) -> list[str]:
    """One JSON object per property, then a summary object."""
    out = [json.dumps({"property": r.property, "verdict": r.verdict.value,
                       "decided_at": r.decided_at}) for r in report.results]
    counts = {v.value: sum(r.verdict is v for r in report.results) for v in Verdict}
    out.append(json.dumps({"summary": {"trace": report.file, "steps": report.steps, **counts}}))
    return out


def verdict_at(result: PropertyResult, step: int) -> Verdict:
    """The verdict after reading step `step`: a decided verdict never changes, so it is
    pending before `decided_at` and the final verdict from there on."""
    decided = result.decided_at is not None and step >= result.decided_at
    return result.verdict if decided else Verdict.PENDING


def render_steps(report: TraceReport, as_json: bool = False) -> Iterator[str]:
    """The verdict of every property after every step: CSV `step,property,verdict` under a
    header line, or one JSON object per line."""
    if not as_json:
        yield "step,property,verdict"
    for step in range(report.steps):
        for r in report.results:
            verdict = verdict_at(r, step).value
            yield (json.dumps({"step": step, "property": r.property, "verdict": verdict})
                   if as_json else f"{step},{r.property},{verdict}")


__all__ = [
    "PropertyResult",
    "SignalError",
    "TraceError",
    "TraceReport",
    "check_columns",
    "check_trace",
    "read_trace",
    "render_json",
    "render_steps",
    "render_text",
    "run_letters",
    "trace_line",
    "verdict_at",
]
