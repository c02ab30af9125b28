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
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from hprl.ltl.errors import HprlError, count, quoted
from hprl.ltl.spec import Signal, Spec

from .automaton import DENSE_ATOMS, Verdict, pack
from .construction import DEFAULT_MAX_STATES, OnTheFly
from .monitor import machine_of
from .product import Machine, Product
from .signals import AtomEvaluator, SignalError, check_value, signals_used


class TraceError(HprlError, ValueError):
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


# ---------------------------------------------------------------------------------------
# Reading traces: every format ends in one validated numpy column per needed signal.


#: The trace formats by file suffix: CSV and TSV (a header line), JSON Lines, Parquet.
TRACE_SUFFIXES = (".csv", ".tsv", ".jsonl", ".ndjson", ".parquet", ".pq")


def read_trace(spec: Spec, path: str | Path, *, ignore: Collection[str] = (),
               ignore_unknown: bool = False) -> dict[str, np.ndarray]:
    """The needed signals of `spec` as columns; `TraceError` names file, row and column.

    Every column must be a signal of the spec, except those in `ignore` (a timestamp, say)
    and, with `ignore_unknown`, every column that is no signal.
    """
    name = str(path)
    needed = signals_used(spec, [p.formula for p in spec.properties.values()])
    for col in ignore:
        if col in needed:
            raise TraceError(f"{name}: column {quoted(col)} cannot be ignored: the spec's "
                             "properties read it")
    skip = _Skip(frozenset(ignore), spec if ignore_unknown else None)
    suffix = Path(path).suffix.lower()
    if Path(path).is_dir():  # arrow would read a folder as an (empty) Parquet dataset
        raise TraceError(f"{name}: cannot read trace: Is a directory")
    try:
        if suffix in (".csv", ".tsv"):
            columns = _read_csv(spec, needed, name, skip, "\t" if suffix == ".tsv" else ",")
        elif suffix in (".jsonl", ".ndjson"):
            columns = _read_jsonl(spec, needed, name, skip)
        elif suffix in (".parquet", ".pq"):
            columns = _read_parquet(spec, needed, name, skip)
        else:
            raise TraceError(f"{name}: unknown trace format {suffix!r} "
                             "(expected .csv, .tsv, .jsonl or .parquet)")
    except OSError as err:
        raise TraceError(f"{name}: cannot read trace: {err.strerror or err}") from None
    if not columns or not len(next(iter(columns.values()))):
        raise TraceError(f"{name}: trace has no rows")
    for sig, values in columns.items():
        bounds = spec.signals[sig].bounds
        if bounds is not None:
            outside = (values < bounds[0]) | (values > bounds[1])
            if outside.any():
                i = int(np.argmax(outside))
                line = trace_line(path, i)
                where = f"row {i}" if line is None else f"line {line} (step {i})"
                raise TraceError(f"{name}: {where}, column {sig!r}: {values[i]} is outside "
                                 f"its declared range [{bounds[0]}, {bounds[1]}]")
    return columns


@dataclass(frozen=True)
class _Skip:
    """The columns a trace may hold that are read past: named ones, and with a spec, every
    one that is not a signal of it."""

    names: frozenset[str]
    unknown_of: Spec | None

    def __call__(self, column: str) -> bool:
        return column in self.names or (
            self.unknown_of is not None and column not in self.unknown_of.signals)


def _check_header(spec: Spec, needed: list[str], header: list[str], where: str,
                  skip: _Skip) -> None:
    seen: set[str] = set()
    for col in header:
        if col in seen:
            raise TraceError(f"{where}: duplicate column {quoted(col)}")
        seen.add(col)
        if col not in spec.signals and not skip(col):
            raise TraceError(f"{where}: unknown column {quoted(col)} (not a signal of the spec)")
    for sig in needed:
        if sig not in seen:
            raise TraceError(f"{where}: missing column {sig!r}")


def _read_csv(spec: Spec, needed: list[str], name: str, skip: _Skip,
              delimiter: str) -> dict[str, np.ndarray]:
    size = Path(name).stat().st_size
    if not size:
        raise TraceError(f"{name}: trace is empty")
    try:  # every cell as text, so the typing below reports exact rows
        table = _arrow_csv(name, size, delimiter)
        header = table.column_names
    except (pa.ArrowInvalid, pa.ArrowTypeError, UnicodeDecodeError) as err:
        raise _unreadable_csv(name, err, delimiter) from None
    _check_header(spec, needed, header, name, skip)
    out = {}
    for sig in header:  # unused signals are type-checked too
        if not skip(sig):
            out[sig] = _parse_text(spec.signals[sig], table.column(sig), name)
    return out


def _arrow_csv(name: str, size: int, delimiter: str) -> pa.Table:
    def read(block_size: int | None) -> pa.Table:
        return pacsv.read_csv(
            name,
            read_options=pacsv.ReadOptions(autogenerate_column_names=False,
                                           **({"block_size": block_size} if block_size else {})),
            parse_options=pacsv.ParseOptions(delimiter=delimiter),
            convert_options=pacsv.ConvertOptions(
                column_types=_all_strings(name, delimiter), strings_can_be_null=False),
        )

    try:
        return read(None)
    except pa.ArrowInvalid as err:
        if "straddling" not in str(err):
            raise
    # a line longer than arrow's block (1 MiB): read the file as one block
    return read(min(size + 1, 2**31 - 1))


def _unreadable_csv(name: str, err: Exception, delimiter: str) -> TraceError:
    """The one-line report for a CSV arrow cannot read (error path only)."""
    with open(name, "rb") as fh:
        for lineno, raw in enumerate(fh, start=1):
            try:
                raw.decode("utf-8")
            except UnicodeDecodeError as bad:
                return TraceError(f"{name}: line {lineno}: not UTF-8 text "
                                  f"(byte {raw[bad.start]:#04x} at column {bad.start + 1})")
    first = str(err).splitlines()[0] if str(err) else type(err).__name__
    line = _ragged_line(name, delimiter)
    where = f"{name}: line {line}" if line else name
    return TraceError(f"{where}: unreadable CSV: {quoted(first, 200)[1:-1]}")


def _lines(name: str) -> Iterator[tuple[int, str]]:
    """(file line, text) of the header and of every record, as arrow reads them: one
    record per line (no newlines inside quotes), empty lines skipped."""
    with open(name, encoding="utf-8", errors="replace", newline="") as fh:
        for lineno, line in enumerate(fh, start=1):
            if line.rstrip("\r\n"):
                yield lineno, line


def _ragged_line(name: str, delimiter: str) -> int | None:
    """The first line whose field count differs from the header's (error path only)."""
    old = csv.field_size_limit(2**31 - 1)
    try:
        width = None
        for lineno, line in _lines(name):
            fields = len(next(csv.reader([line], delimiter=delimiter), []))
            if width is None:
                width = fields
            elif fields != width:
                return lineno
        return None
    finally:
        csv.field_size_limit(old)


def _record_line(name: str, step: int, header: bool = True) -> int:
    """The file line of data row `step` (0-based; error path only)."""
    lines = _lines(name)
    if header:
        next(lines, None)
    for i, (lineno, _) in enumerate(lines):
        if i == step:
            return lineno
    raise ValueError(f"{name} has no row {step}")


def trace_line(path: str | Path, step: int) -> int | None:
    """The file line (1-based) holding step `step` (0-based) of a CSV or JSON Lines trace
    (blank lines are no step); None for Parquet, which has rows but no lines."""
    suffix = Path(path).suffix.lower()
    if suffix not in (".csv", ".jsonl", ".ndjson"):
        return None
    return _record_line(str(path), step, header=suffix == ".csv")


def _all_strings(name: str, delimiter: str) -> dict[str, pa.DataType]:
    with open(name, encoding="utf-8", errors="replace") as fh:
        header = fh.readline().strip().split(delimiter)
    return {h.strip('"'): pa.string() for h in header}


_TRUE = frozenset({"true", "1"})
_FALSE = frozenset({"false", "0"})
# what a number cell may hold (docs/traces.md): decimal digits, for floats also a point,
# an exponent and inf; not Python's `1_000`, not hex, not other scripts' digits
_NUMBER = {
    "int": r"^\s*[+-]?[0-9]+\s*$",
    "float": r"^\s*[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\s*$"
             r"|^\s*[+-]?(?i:inf|infinity|nan)\s*$",
}
_INFINITY = frozenset({"inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"})
_INT64 = (-(2**63), 2**63 - 1)


def _parse_text(sig: Signal, column: pa.ChunkedArray, name: str) -> np.ndarray:
    """Typed column from CSV cells; the first bad cell is reported by its file line."""
    kind = sig.type.kind
    text = np.asarray(column.to_numpy(zero_copy_only=False), dtype=object)

    def bad(i: int, why: str) -> TraceError:
        line = _record_line(name, i)
        return TraceError(f"{name}: line {line} (step {i}), column {sig.name!r}: {why}")

    def first(wrong: np.ndarray) -> int:
        return int(np.argmax(wrong))

    if kind == "bool":
        low = np.char.lower(np.char.strip(text.astype(str)))
        is_true, is_false = np.isin(low, list(_TRUE)), np.isin(low, list(_FALSE))
        wrong = ~(is_true | is_false)
        if wrong.any():
            i = first(wrong)
            raise bad(i, f"expected bool (true/false/1/0), got {quoted(str(text[i]))}")
        return is_true
    if kind == "enum":
        stripped = np.char.strip(text.astype(str))
        wrong = ~np.isin(stripped, list(sig.type.members))
        if wrong.any():
            i = first(wrong)
            members = ", ".join(sig.type.members)
            raise bad(i, f"{quoted(str(text[i]))} is not one of {{{members}}}")
        return stripped.astype(object)
    wellformed = pc.match_substring_regex(column, _NUMBER[kind]).to_numpy(zero_copy_only=False)
    if not wellformed.all():
        i = first(~wellformed)
        raise bad(i, f"expected {kind}, got {quoted(str(text[i]))}")
    if kind == "int":
        try:
            return text.astype(str).astype(np.int64)
        except OverflowError:
            i = next(i for i, c in enumerate(text) if not _INT64[0] <= int(c) <= _INT64[1])
            raise bad(i, f"integer {quoted(str(text[i]).strip())} is out of the int64 "
                         "range") from None
    values = text.astype(str).astype(np.float64)
    if np.isnan(values).any():
        raise bad(first(np.isnan(values)), "NaN is not a value")
    overflow = np.isinf(values) & ~np.isin(np.char.lower(np.char.strip(text.astype(str))),
                                           list(_INFINITY))
    if overflow.any():
        i = first(overflow)
        raise bad(i, f"{quoted(str(text[i]).strip())} is out of the float range "
                     "(write inf for an infinite value)")
    return values


# flat rows of scalars nest one level ({...}); more brackets are refused before json
# recurses into them (Python's decoder recurses once per level)
_MAX_BRACKETS = 64


class _OutOfRange(ValueError):
    """A JSON number beyond the float range (json's decoder would read it as inf), or an
    integer too long for Python's int() (4300 digits)."""


def _finite(text: str) -> float:
    value = float(text)
    if math.isinf(value):
        raise _OutOfRange(text)
    return value


def _integer(text: str) -> int:
    if len(text) > 400:
        raise _OutOfRange(text)
    return int(text)


class _Row(list[tuple[str, Any]]):
    """A JSON object as its key-value pairs, so duplicate keys stay visible."""


def _read_jsonl(spec: Spec, needed: list[str], name: str,
                skip: _Skip) -> dict[str, np.ndarray]:
    cells: dict[str, list[Any]] = {sig: [] for sig in needed}
    step = 0
    with open(name, "rb") as fh:
        for lineno, raw in enumerate(fh, start=1):
            where = f"{name}: line {lineno} (step {step})"
            try:
                line = raw.decode("utf-8")
            except UnicodeDecodeError as err:
                raise TraceError(f"{where}: not UTF-8 text (byte {raw[err.start]:#04x} at "
                                 f"column {err.start + 1})") from None
            if not line.strip():
                continue
            if line.count("[") + line.count("{") > _MAX_BRACKETS:
                raise TraceError(f"{where}: expected a flat JSON object per line "
                                 f"(more than {_MAX_BRACKETS} brackets)")
            try:
                row = json.loads(line, parse_float=_finite, parse_int=_integer,
                                 object_pairs_hook=_Row)
            except json.JSONDecodeError as err:
                raise TraceError(f"{where}: not JSON ({err.msg})") from None
            except _OutOfRange as err:
                raise TraceError(f"{where}: number {quoted(str(err))} is out of "
                                 "range") from None
            if not isinstance(row, _Row):
                raise TraceError(f"{where}: expected a JSON object per line")
            _check_header(spec, needed, [k for k, _ in row], where, skip)
            for sig, value in row:
                if skip(sig):
                    continue
                problem = check_value(spec.signals[sig], value)
                if problem:
                    raise TraceError(f"{where}, column {sig!r}: {problem}")
            values = dict(row)
            for sig in needed:
                cells[sig].append(values[sig])
            step += 1
    return {sig: _typed(spec.signals[sig], vals) for sig, vals in cells.items()}


def _typed(sig: Signal, values: list[Any]) -> np.ndarray:
    kind = sig.type.kind
    if kind == "enum":
        return np.asarray(values, dtype=object)
    return np.asarray(values, dtype={"bool": np.bool_, "int": np.int64}.get(kind, np.float64))


def _read_parquet(spec: Spec, needed: list[str], name: str,
                  skip: _Skip) -> dict[str, np.ndarray]:
    try:
        table = pq.read_table(name)
    except (pa.ArrowInvalid, pa.ArrowTypeError) as err:
        raise TraceError(f"{name}: unreadable Parquet: {str(err).splitlines()[0]}") from None
    _check_header(spec, needed, table.column_names, name, skip)
    out = {}
    for sig_name in (c for c in table.column_names if not skip(c)):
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
                                 f"{quoted(str(values[i]))} is not one of {{{members}}}")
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
    "render_steps",
    "render_text",
    "run_letters",
    "trace_line",
    "verdict_at",
]
