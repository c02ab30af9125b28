"""Reading trace files (CSV and TSV, JSON Lines, Parquet) into one validated numpy column
per signal the spec needs, every bad input a one-line `TraceError` naming the file, the
line or row and the column."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from hprl.ltl.errors import HprlError, quoted
from hprl.ltl.spec import Signal, Spec

from .signals import check_value, signals_used


class TraceError(HprlError, ValueError):
    """A bad trace: the message is one line naming the file, row and column."""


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


