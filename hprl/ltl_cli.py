"""`hprl-ltl`: check spec files, monitor traces offline, generate monitor and shield code.

Each command reads spec files, `-` (stdin) or bare formulas (`-f`), calls the library and
prints. Bad input is one line per problem (`file:line:col: error: ...`, with a caret
snippet for spec errors) and exit code 2.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Annotated

import typer

from hprl import __version__
from hprl.ltl import SpecError, classify, load_spec, normal_form
from hprl.ltl.errors import count, quoted
from hprl.ltl.spec import Spec, formula_spec, parse_spec_bytes

STDIN = "-"


def command_group(name: str, help: str | None = None) -> typer.Typer:
    """A command line as hprl's three are made: `-h`, no tracebacks, plain help text
    (paragraphs rewrapped, never cut mid-phrase); with a `help`, usage when called bare."""
    return typer.Typer(name=name, help=help, no_args_is_help=help is not None,
                       add_completion=False, pretty_exceptions_enable=False,
                       rich_markup_mode=None,
                       context_settings={"help_option_names": ["-h", "--help"],
                                         "max_content_width": 100})


ltl_app = command_group("hprl-ltl", "Check LTL spec files, monitor traces, generate monitor code.")


def _version(value: bool) -> None:
    if value:
        typer.echo(f"hprl {__version__}")
        raise typer.Exit()


VersionOpt = Annotated[bool, typer.Option("--version", callback=_version, is_eager=True, metavar="",
                                          help="Print the version and exit.")]


@ltl_app.callback()
def _ltl_group(version: VersionOpt = False) -> None:
    """Check LTL spec files, monitor traces, generate monitor code."""


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print `message` to stderr; the exit to raise (bad input: 2)."""
    typer.echo(message, err=True)
    return typer.Exit(code)


def read_spec(path: Path) -> Spec:
    """A spec file, or stdin for `-`; raises `SpecError`."""
    if str(path) == STDIN:
        return parse_spec_bytes(sys.stdin.buffer.read(), file=STDIN)
    return load_spec(path)


def load_spec_or_exit(path: Path) -> Spec:
    """Load a spec (`-`: stdin), or print every problem and exit 2."""
    try:
        return read_spec(path)
    except SpecError as err:
        raise fail(err.render()) from None


def _sources(specs: list[Path], formulas: list[str]) -> list[tuple[str, Callable[[], Spec]]]:
    """(name, loader) of each spec named and of the `-f` formulas (one spec); exit 2 when
    there is none, or stdin is named twice."""
    if not specs and not formulas:
        raise fail("error: no spec: name a spec file, `-` for stdin, or give -f FORMULA")
    if sum(str(p) == STDIN for p in specs) > 1:
        raise fail("error: `-` (stdin) can be read once per call")
    out: list[tuple[str, Callable[[], Spec]]] = [(str(p), partial(read_spec, p)) for p in specs]
    if formulas:
        out.append(("-f", lambda: formula_spec(formulas)))
    return out


def _every_spec(specs: list[Path], formulas: list[str]) -> list[Spec]:
    """Every spec named (files, `-`, the `-f` formulas), or exit 2 with every error of
    every one of them."""
    loaded, errors = [], []
    for _, load in _sources(specs, formulas):
        try:
            loaded.append(load())
        except SpecError as err:
            errors.append(err.render())
    if errors:
        raise fail("\n".join(errors))
    return loaded


def _one_spec(specs: list[Path], formulas: list[str]) -> Spec:
    """The one spec (a file, `-` or the `-f` formulas) of `monitor`."""
    if len(_sources(specs, formulas)) > 1:
        raise fail("error: give one spec: a spec file, `-`, or -f FORMULA (repeatable)")
    return _every_spec(specs, formulas)[0]


SpecsArg = Annotated[list[Path] | None, typer.Argument(
    metavar="SPEC", show_default=False, help="Spec files (.ltl); `-` reads stdin.")]
FormulaOpt = Annotated[list[str] | None, typer.Option(
    "-f", "--formula", metavar="FORMULA", show_default=False,
    help="A bare formula instead of a spec (repeatable: properties f1, f2, ...); its atoms "
    "are boolean signals, the names in its comparisons float signals.")]


@ltl_app.command("check")
def check(
    specs: SpecsArg = None,
    formulas: FormulaOpt = None,
    as_json: Annotated[bool, typer.Option(
        "--json", metavar="", help="One JSON object per spec: its properties (name, text, "
        "class, atoms) or its errors (file, line, column, message).")] = False,
    nnf: Annotated[bool, typer.Option(
        "--nnf", metavar="", help="Print each property's simplified negation normal form "
        "instead of its text.")] = False,
) -> None:
    """Check specs: each property's class and formula, or every error.

    Prints each property's formula as written (--nnf: its normal form). Exit 0 when every
    spec is clean, 2 otherwise."""
    ok = True
    for name, load in _sources(specs or [], formulas or []):
        try:
            loaded = load()
        except SpecError as err:
            ok = False
            if as_json:
                typer.echo(json.dumps({"spec": name, "ok": False, "errors": [
                    {"file": d.file, "line": d.line, "column": d.column, "message": d.message}
                    for d in err.diagnostics]}))
            else:
                typer.echo(err.render(), err=True)
            continue
        if as_json:
            typer.echo(json.dumps(_summary_json(name, loaded)))
        else:
            print_summary(name, loaded, nnf)
    raise typer.Exit(0 if ok else 2)


def _summary_json(name: str, spec: Spec) -> dict[str, object]:
    return {"spec": name, "ok": True, "signals": list(spec.observations),
            "controls": list(spec.controls), "propositions": list(spec.props),
            "properties": [{"name": p.name, "line": p.line, "text": p.text,
                            "class": classify(p.formula).value,
                            "atoms": [a.atom_key for a in p.formula.atoms()]}
                           for p in spec.properties.values()]}


def print_summary(name: str | Path, loaded: Spec, nnf: bool = False) -> None:
    """The spec's counts, then each property's name, class and formula (as written, or
    with `nnf` its simplified negation normal form)."""
    typer.echo(
        f"{name}: ok, {count(len(loaded.observations), 'signal')}, "
        f"{count(len(loaded.controls), 'control')}, "
        f"{count(len(loaded.props), 'proposition')}, "
        f"{count(len(loaded.properties), 'property')}"
    )
    if not loaded.properties:
        typer.echo(f"{name}: warning: no property: nothing to monitor or compile", err=True)
    names = {n: quoted(n, _NAME_WIDTH)[1:-1] for n in loaded.properties}
    width = max((len(n) for n in names.values()), default=0)
    for prop in loaded.properties.values():
        cls = classify(prop.formula).value
        if nnf:
            text = (normal_form(prop.formula).text(_FORMULA_WIDTH)
                    or f"(normal form longer than {_FORMULA_WIDTH} characters)")
        else:
            text = quoted(prop.text, _FORMULA_WIDTH)[1:-1]
        typer.echo(f"  {names[prop.name]:<{width}}  {cls:<9}  {text}")


_NAME_WIDTH = 40  # a property name in the summary, cut in the middle beyond this
_FORMULA_WIDTH = 2_000  # normal forms can be exponentially longer than what was written


def _with_properties(loaded: Spec, doing: str, names: list[str] | None = None) -> Spec:
    """The spec (with `names`, just those properties), or exit 2: with no property,
    `monitor` or `compile` would do nothing and seem to succeed."""
    if not loaded.properties:
        raise fail(f"{loaded.file}: error: no property to {doing} (the spec declares none)")
    for name in names or []:
        if name not in loaded.properties:
            import difflib

            close = difflib.get_close_matches(name, list(loaded.properties), n=1)
            hint = (f"did you mean {quoted(close[0])}?" if close
                    else f"the spec has {', '.join(loaded.properties)}")
            raise fail(f"{loaded.file}: error: no property {quoted(name)}; {hint}")
    return loaded.only(names) if names else loaded


def _names(text: str | None) -> list[str]:
    """A comma-separated option's names."""
    return [n.strip() for n in (text or "").split(",") if n.strip()]


def state_limit(given: int | None) -> int:
    """`--max-states`, or the library's default."""
    from hprl.monitors import DEFAULT_MAX_STATES

    return DEFAULT_MAX_STATES if given is None else given


MaxStates = Annotated[int | None, typer.Option(
    "--max-states", min=1, show_default=False,
    help="State limit of a whole monitor automaton (default 10000). `monitor` never needs "
    "one: past the limit it builds states on the fly; `compile` stops with an error.")]
ArgsArg = Annotated[list[Path] | None, typer.Argument(
    metavar="[SPEC] TRACE", show_default=False,
    help="A spec file (`-`: stdin; none with -f), then traces: .csv, .tsv, .jsonl or "
    ".parquet, one row per step, columns named after signals (docs/traces.md); `-` reads "
    "a trace from stdin (see --format).")]


@ltl_app.command("monitor")
def monitor(
    args: ArgsArg = None,
    formulas: FormulaOpt = None,
    properties: Annotated[list[str] | None, typer.Option(
        "--property", "-p", metavar="NAME", show_default=False,
        help="Monitor this property only (repeatable).")] = None,
    steps: Annotated[bool, typer.Option(
        "--steps", metavar="", help="Print the verdict after every step instead: CSV "
        "(step,property,verdict), or JSON Lines with --json.")] = False,
    ignore_columns: Annotated[str | None, typer.Option(
        "--ignore-columns", metavar="A,B", show_default=False,
        help="Trace columns that are no signal, read past (a timestamp, say).")] = None,
    trace_format: Annotated[str, typer.Option(
        "--format", metavar="FMT", help="Format of a trace read from stdin: csv, tsv, "
        "jsonl or parquet.")] = "csv",
    as_json: Annotated[bool, typer.Option(
        "--json", metavar="", help="One JSON object per line.")] = False,
    max_states: MaxStates = None,
) -> None:
    """Monitor traces offline: each property's verdict and its step.

    Prints each property's final verdict and the step where it was decided (--steps: the
    verdict after every step). Exit 0 when nothing is violated, 1 when something is, 2 on
    bad input."""
    given = args or []
    specs, traces = (given[:0], given) if formulas else (given[:1], given[1:])
    if not traces:
        raise fail("error: no trace: monitor takes a SPEC and a TRACE (or -f FORMULA and a "
                   "TRACE)")
    if formulas and any(p.suffix == ".ltl" for p in traces):
        raise fail("error: give one spec: a spec file, `-`, or -f FORMULA (repeatable)")
    if steps and len(traces) > 1:
        raise fail("error: --steps takes one trace")
    if sum(str(p) == STDIN for p in given) > 1:
        raise fail("error: `-` (stdin) can be read once per call")
    loaded = _with_properties(_one_spec(specs, formulas or []), "monitor", properties)
    violated = False
    for trace in traces:
        violated = _monitor_one(loaded, trace, steps, as_json, _names(ignore_columns),
                                trace_format, bool(formulas), state_limit(max_states)) or violated
    raise typer.Exit(1 if violated else 0)


def _monitor_one(spec: Spec, trace: Path, steps: bool, as_json: bool, ignore: list[str],
                 trace_format: str, formulas: bool, max_states: int) -> bool:
    """Monitor one trace and print its report; whether a property was violated."""
    from hprl.monitors import Verdict
    from hprl.monitors.signals import SignalError
    from hprl.monitors.trace import (
        TraceError,
        check_trace,
        render_json,
        render_steps,
        render_text,
        trace_line,
    )

    with _trace_file(trace, trace_format) as (path, relabel):
        try:
            report = check_trace(spec, path, max_states, ignore=ignore, ignore_unknown=formulas)
        except (TraceError, SignalError) as err:
            message = str(err) if isinstance(err, TraceError) else f"{path}: error: {err}"
            raise fail(relabel(message)) from None
        if steps:
            lines: Iterator[str] = render_steps(report, as_json)
        else:
            lines = iter(render_json(report) if as_json else render_text(spec, report))
        for line in lines:
            typer.echo(relabel(line))
        if not (as_json or steps):  # steps count rows from 0, files lines from 1: say both
            for r in report.results:
                line_no = None if r.decided_at is None else trace_line(path, r.decided_at)
                if r.verdict is Verdict.VIOLATED and line_no is not None:
                    typer.echo(f"  {r.property}: step {r.decided_at} is line {line_no} of "
                               f"{trace}")
    return report.violated


@contextmanager
def _trace_file(trace: Path, trace_format: str) -> Iterator[tuple[Path, Callable[[str], str]]]:
    """The trace's path, and how to name it in messages: a file as given, or stdin spooled
    into a temporary file of the `--format` suffix, named `-`."""
    if str(trace) != STDIN:
        yield trace, lambda line: line
        return
    if trace_format not in ("csv", "tsv", "jsonl", "parquet"):
        raise fail(f"error: --format {quoted(trace_format)}: expected csv, tsv, jsonl or "
                   "parquet")
    with tempfile.TemporaryDirectory(prefix="hprl-stdin-") as tmp:
        path = Path(tmp) / f"stdin.{trace_format}"
        path.write_bytes(sys.stdin.buffer.read())
        yield path, lambda line: line.replace(str(path), STDIN)


@ltl_app.command("compile")
def compile(
    specs: SpecsArg = None,
    formulas: FormulaOpt = None,
    out: Annotated[Path, typer.Option("-o", "--out", help="Output directory.")] = Path("."),
    max_states: MaxStates = None,
    shield: Annotated[bool, typer.Option(
        "--shield", metavar="", help="Also synthesise the shield and write it as a "
        "Nagini-annotated module, <spec>_shield.py (prove it with hprl-verify). It enforces "
        "the safety properties; the others are left to the monitors, a warning each.")]
    = False,
    shield_properties: Annotated[str | None, typer.Option(
        "--shield-properties", metavar="A,B", show_default=False,
        help="The properties the shield enforces (default: every safety property).")]
    = None,
    contracts: Annotated[bool, typer.Option(
        "--contracts", metavar="", help="Also write the per-property Nagini contract stubs "
        "a hand-written controller is proved against, <spec>_contracts.py.")] = False,
    svg: Annotated[bool, typer.Option(
        "--svg", metavar="", help="Also render each DOT drawing as SVG (needs Graphviz's "
        "`dot`).")] = False,
) -> None:
    """Generate monitor modules, DOT drawings and the shield.

    Writes, for each spec, a standalone Python monitor module and a DOT drawing per
    property; with --shield the Nagini-annotated shield of its safety properties."""
    from hprl.codegen.monitor_module import module_name

    every = [_with_properties(s, "compile") for s in _every_spec(specs or [], formulas or [])]
    if svg and shutil.which("dot") is None:
        raise fail("error: --svg needs Graphviz's `dot` on PATH (install graphviz)")
    names = [module_name(s) for s in every]
    for loaded, name in zip(every, names, strict=True):
        if names.count(name) > 1:
            raise fail(f"{loaded.file}: error: another spec of this call also writes {name}.py "
                       "(compile them into separate folders)")
    for loaded in every:
        shielded = None
        if shield or contracts or shield_properties:
            shielded = _shielded(loaded, _names(shield_properties) or None)
        for path in write_module(loaded, out, state_limit(max_states),
                                 shield or bool(shield_properties), contracts, shielded, svg):
            typer.echo(str(path))


def _shielded(spec: Spec, names: list[str] | None) -> list[str]:
    """The properties the shield enforces: `names`, or every safety property, with a
    warning line for each one left to the monitors."""
    chosen = _with_properties(spec, "shield", names)
    if names is None:
        chosen = spec.only(spec.safety_properties)
        if not chosen.properties:
            raise fail(f"{spec.file}: error: no safety property to shield (a shield keeps bad "
                       "prefixes from happening; the monitors watch the others)")
        for name, prop in spec.properties.items():
            if name not in chosen.properties:
                typer.echo(f"{spec.file}: warning: property {quoted(name)} is not shielded "
                           f"(a {classify(prop.formula).value} property, not safety): left "
                           "to the monitors", err=True)
    return list(chosen.properties)


def _svg(name: str, dot: str) -> str:
    """The drawing `dot` (the text of file `name`) as SVG, by Graphviz's `dot`; exit 2
    with dot's first line when it fails."""
    done = subprocess.run(["dot", "-Tsvg"], input=dot, capture_output=True, text=True,
                          check=False, timeout=120)
    if done.returncode:
        first = (done.stderr.strip().splitlines() or ["failed"])[0]
        raise fail(f"{name}: error: dot: {first}")
    return done.stdout


def write_module(spec: Spec, out: Path, max_states: int, shield: bool = False,
                 contracts: bool = False, shielded: list[str] | None = None,
                 svg: bool = False) -> list[Path]:
    """`hprl.codegen.write` (with `shield`/`contracts`, the shield's modules too; with
    `svg`, each DOT drawing rendered, before anything is written), with output errors
    naming the output, and the drawings an earlier run wrote for properties the spec no
    longer has removed."""
    from hprl.codegen import CodegenError, generate
    from hprl.codegen.emit import write_files
    from hprl.codegen.monitor_module import module_name

    if out.exists() and not out.is_dir():
        raise fail(f"{out}: error: output directory is an existing file")
    try:
        files = generate(spec, max_states)
        if shield or contracts:
            from hprl.shield.module import shield_files

            files |= shield_files(spec, shield, contracts, shielded, max_states)
        if svg:
            files |= {name.removesuffix(".dot") + ".svg": _svg(name, text)
                      for name, text in list(files.items()) if name.endswith(".dot")}
        paths = write_files(files, out)
    except CodegenError as err:
        raise fail(_located(spec.file, str(err))) from None
    except OSError as err:
        where = f" ({err.filename})" if err.filename and str(err.filename) != str(out) else ""
        raise fail(f"{out}: error: cannot write: {err.strerror or err}{where}") from None
    drawings = {*out.glob(f"{module_name(spec)}.*.dot"), *out.glob(f"{module_name(spec)}.*.svg")}
    for path in sorted(drawings - set(paths)):
        path.unlink()
    return paths


def _located(file: str, message: str) -> str:
    """`file[:line]: error: message`, the place taken from the message where it names one
    (a shield's refusal: `no shield: FILE:LINE: ...`), so the path is said once."""
    m = re.match(rf"(?P<what>[^:]*: )?(?P<where>{re.escape(file)}(?::\d+)*): (?P<rest>.*)",
                 message, re.DOTALL)
    if m is None:
        return f"{file}: error: {message}"
    return f"{m['where']}: error: {m['what'] or ''}{m['rest']}"


def ltl_main() -> None:
    """Entry point of `hprl-ltl`."""
    ltl_app()
