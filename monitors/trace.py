"""Offline checking: read a whole trace (CSV, JSON Lines, Parquet), evaluate the
propositions on numpy columns, and run every property's automaton over the letter array.

The run is vectorised by chunks: the trace is cut into C chunks of length L and each chunk
is run from *every* automaton state at once (numpy, one gather per position for all
chunks), which gives each chunk's state-to-state map; stitching C maps is a short loop.
That is O(n·k) numpy work plus O(n/L + L) Python steps, and it visits exactly the states
`Monitor.step` would (a test checks this). A decided verdict never changes again, so the
step where a property became decided is found by re-running only the chunk where it did.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from hprl.ltl.spec import Signal, Spec

from .automaton import DENSE_ATOMS, Verdict
from .construction import DEFAULT_MAX_STATES, OnTheFly
from .monitor import machine_of
from .product import Machine, Product
from .signals import AtomEvaluator, SignalError, check_value, letters, signals_used


class TraceError(ValueError):
    """A bad trace: the message is one line naming the file, row and column."""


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


def check_trace(spec: Spec, path: str | Path,
                max_states: int = DEFAULT_MAX_STATES) -> TraceReport:
    """Read, validate and monitor a trace file; raises `TraceError` on bad input."""
    columns = read_trace(spec, path)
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
        word = (letters([values[a] for a in machine.atoms]) if machine.atoms
                else np.zeros(n, np.int64))
        state, decided = run_letters(machine, np.asarray(word, dtype=np.int64))
        out.append(PropertyResult(name, machine.verdicts[state], decided))
    return tuple(out)


# a letter table of states × distinct letters of the trace is used up to this many cells
_TABLE_CELLS = 1 << 24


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
    chunks = n // length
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
    lines = [f"{report.file}: {report.steps} steps, {len(report.results)} properties, "
             f"{bad} violated"]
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


# ---------------------------------------------------------------------------------------
# Reading traces: every format ends in one validated numpy column per needed signal.


def read_trace(spec: Spec, path: str | Path) -> dict[str, np.ndarray]:
    """The needed signals of `spec` as columns; `TraceError` names file, row and column."""
    name = str(path)
    needed = signals_used(spec, [p.formula for p in spec.properties.values()])
    suffix = Path(path).suffix.lower()
    try:
        if suffix == ".csv":
            columns = _read_csv(spec, needed, name)
        elif suffix in (".jsonl", ".ndjson"):
            columns = _read_jsonl(spec, needed, name)
        elif suffix in (".parquet", ".pq"):
            columns = _read_parquet(spec, needed, name)
        else:
            raise TraceError(f"{name}: unknown trace format {suffix!r} "
                             "(expected .csv, .jsonl or .parquet)")
    except OSError as err:
        raise TraceError(f"{name}: cannot read trace: {err.strerror or err}") from None
    if not columns or not len(next(iter(columns.values()))):
        raise TraceError(f"{name}: trace has no rows")
    return columns


def _check_header(spec: Spec, needed: list[str], header: list[str], where: str) -> None:
    for col in header:
        if col not in spec.signals:
            raise TraceError(f"{where}: unknown column {col!r} (not a signal of the spec)")
    for sig in needed:
        if sig not in header:
            raise TraceError(f"{where}: missing column {sig!r}")


def _read_csv(spec: Spec, needed: list[str], name: str) -> dict[str, np.ndarray]:
    if not Path(name).stat().st_size:
        raise TraceError(f"{name}: trace is empty")
    try:  # every cell as text, so the typing below reports exact rows
        table = pacsv.read_csv(
            name,
            read_options=pacsv.ReadOptions(autogenerate_column_names=False),
            convert_options=pacsv.ConvertOptions(
                column_types=_all_strings(name), strings_can_be_null=False),
        )
    except (pa.ArrowInvalid, pa.ArrowTypeError) as err:
        first = str(err).splitlines()[0]
        line = _ragged_line(name)
        where = f"{name}: line {line}" if line else name
        raise TraceError(f"{where}: unreadable CSV: {first}") from None
    _check_header(spec, needed, table.column_names, name)
    out = {}
    for sig in table.column_names:  # unused signals are type-checked too
        text = np.asarray(table.column(sig).to_numpy(zero_copy_only=False), dtype=object)
        out[sig] = _parse_text(spec.signals[sig], text, name, line_offset=2)
    return out


def _ragged_line(name: str) -> int | None:
    """The first line whose field count differs from the header's (error path only)."""
    with open(name, encoding="utf-8", errors="replace", newline="") as fh:
        rows = csv.reader(fh)
        width = len(next(rows, []))
        return next((rows.line_num for row in rows if len(row) != width), None)


def _all_strings(name: str) -> dict[str, pa.DataType]:
    with open(name, encoding="utf-8", errors="replace") as fh:
        header = fh.readline().strip().split(",")
    return {h.strip('"'): pa.string() for h in header}


_TRUE = frozenset({"true", "1"})
_FALSE = frozenset({"false", "0"})


def _parse_text(sig: Signal, text: np.ndarray, name: str, line_offset: int) -> np.ndarray:
    """Typed column from CSV cells; the first bad cell is reported by its file line."""
    kind = sig.type.kind

    def bad(i: int, why: str) -> TraceError:
        return TraceError(f"{name}: line {i + line_offset}, column {sig.name!r}: {why}")

    if kind == "bool":
        low = np.char.lower(np.char.strip(text.astype(str)))
        is_true, is_false = np.isin(low, list(_TRUE)), np.isin(low, list(_FALSE))
        wrong = ~(is_true | is_false)
        if wrong.any():
            i = int(np.argmax(wrong))
            raise bad(i, f"expected bool (true/false/1/0), got {text[i]!r}")
        return is_true
    if kind == "enum":
        stripped = np.char.strip(text.astype(str))
        wrong = ~np.isin(stripped, list(sig.type.members))
        if wrong.any():
            i = int(np.argmax(wrong))
            members = ", ".join(sig.type.members)
            raise bad(i, f"{text[i]!r} is not one of {{{members}}}")
        return stripped.astype(object)
    dtype = np.int64 if kind == "int" else np.float64
    try:
        values = text.astype(str).astype(dtype)
    except (ValueError, OverflowError):
        for i, cell in enumerate(text):
            try:
                int(cell) if kind == "int" else float(cell)
            except (ValueError, OverflowError):
                raise bad(i, f"expected {kind}, got {cell!r}") from None
        raise
    if kind == "float" and np.isnan(values).any():
        raise bad(int(np.argmax(np.isnan(values))), "NaN is not a value")
    return values


def _read_jsonl(spec: Spec, needed: list[str], name: str) -> dict[str, np.ndarray]:
    cells: dict[str, list[Any]] = {sig: [] for sig in needed}
    with open(name, encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            where = f"{name}: line {lineno}"
            try:
                row = json.loads(line)
            except json.JSONDecodeError as err:
                raise TraceError(f"{where}: not JSON ({err.msg})") from None
            if not isinstance(row, dict):
                raise TraceError(f"{where}: expected a JSON object per line")
            _check_header(spec, needed, list(row), where)
            for sig, value in row.items():
                problem = check_value(spec.signals[sig], value)
                if problem:
                    raise TraceError(f"{where}, column {sig!r}: {problem}")
            for sig in needed:
                cells[sig].append(row[sig])
    return {sig: _typed(spec.signals[sig], vals) for sig, vals in cells.items()}


def _typed(sig: Signal, values: list[Any]) -> np.ndarray:
    kind = sig.type.kind
    if kind == "enum":
        return np.asarray(values, dtype=object)
    return np.asarray(values, dtype={"bool": np.bool_, "int": np.int64}.get(kind, np.float64))


def _read_parquet(spec: Spec, needed: list[str], name: str) -> dict[str, np.ndarray]:
    try:
        table = pq.read_table(name)
    except (pa.ArrowInvalid, pa.ArrowTypeError) as err:
        raise TraceError(f"{name}: unreadable Parquet: {str(err).splitlines()[0]}") from None
    _check_header(spec, needed, table.column_names, name)
    out = {}
    for sig_name in table.column_names:
        sig = spec.signals[sig_name]
        col = table.column(sig_name)
        where = f"{name}: column {sig_name!r}"
        if col.null_count:
            i = next(i for i, v in enumerate(col.is_null().to_pylist()) if v)
            raise TraceError(f"{name}: row {i}, column {sig_name!r}: missing value (null)")
        t = col.type
        ok = {
            "bool": pa.types.is_boolean(t),
            "int": pa.types.is_integer(t),
            "float": pa.types.is_integer(t) or pa.types.is_floating(t),
            "enum": pa.types.is_string(t) or pa.types.is_large_string(t)
            or pa.types.is_dictionary(t),
        }[sig.type.kind]
        if not ok:
            raise TraceError(f"{where}: expected {sig.type.kind}, got Arrow type {t}")
        values = col.to_numpy(zero_copy_only=False)
        if sig.type.kind == "enum":
            values = np.asarray(values, dtype=object)
            wrong = ~np.isin(values.astype(str), list(sig.type.members))
            if wrong.any():
                i = int(np.argmax(wrong))
                members = ", ".join(sig.type.members)
                raise TraceError(f"{name}: row {i}, column {sig_name!r}: "
                                 f"{values[i]!r} is not one of {{{members}}}")
        elif sig.type.kind == "float":
            values = values.astype(np.float64)
            if np.isnan(values).any():
                i = int(np.argmax(np.isnan(values)))
                raise TraceError(f"{name}: row {i}, column {sig_name!r}: NaN is not a value")
        out[sig_name] = values
    return out


__all__ = [
    "PropertyResult",
    "SignalError",
    "TraceError",
    "TraceReport",
    "check_columns",
    "check_trace",
    "read_trace",
    "render_json",
    "render_text",
    "run_letters",
]
