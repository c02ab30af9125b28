"""Command lines: `hprl-ltl` (specs and monitors), `hprl-verify` (Nagini), `hprl` (the rest).

Commands are thin: they parse options, call the library, and print. Bad input is reported
as one line per problem (`file:line:col: error: ...`, with a caret snippet for spec errors)
and exit code 2; heavy imports (torch, highway-env) happen inside the commands that need
them so `--help` stays fast.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hprl.agents import cli as agents_cli
from hprl.ltl import SpecError, classify, load_spec, normal_form
from hprl.ltl.spec import Spec

from .defaults import default_spec_path, default_trace_path

ltl_app = typer.Typer(
    name="hprl-ltl",
    help="Check LTL spec files, monitor traces, generate monitor code.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@ltl_app.callback()
def _ltl_group() -> None:
    """Check LTL spec files, monitor traces, generate monitor code."""


def _fail(message: str, code: int = 2) -> typer.Exit:
    typer.echo(message, err=True)
    return typer.Exit(code)


def load_spec_or_exit(path: Path) -> Spec:
    """Load a spec, or print every problem and exit 2."""
    try:
        return load_spec(path)
    except SpecError as err:
        raise _fail(err.render()) from None


SpecArg = Annotated[Path, typer.Argument(help="Spec file (.ltl).", show_default=False)]


@ltl_app.command("check")
def check(spec: SpecArg) -> None:
    """Check a spec; print each property's normal form and class, or every error."""
    _print_summary(spec, load_spec_or_exit(spec))


def _print_summary(spec: Path, loaded: Spec) -> None:
    typer.echo(
        f"{spec}: ok, {len(loaded.signals)} signals, {len(loaded.props)} propositions, "
        f"{len(loaded.properties)} properties"
    )
    width = max((len(p) for p in loaded.properties), default=0)
    for prop in loaded.properties.values():
        cls = classify(prop.formula).value
        typer.echo(f"  {prop.name:<{width}}  {cls:<9}  {normal_form(prop.formula)}")


TraceArg = Annotated[Path, typer.Argument(help="Trace: .csv, .jsonl or .parquet, one row "
                                           "per step, columns named after signals.")]


@ltl_app.command("monitor")
def monitor(
    spec: SpecArg,
    trace: TraceArg,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object per line.")] = False,
) -> None:
    """Monitor a trace offline: each property's final verdict and when it was decided.
    Exit 0 when nothing is violated, 1 when something is, 2 on bad input."""
    from hprl.monitors.signals import SignalError
    from hprl.monitors.trace import TraceError, check_trace, render_json, render_text

    loaded = load_spec_or_exit(spec)
    try:
        report = check_trace(loaded, trace)
    except (TraceError, SignalError) as err:
        message = str(err) if isinstance(err, TraceError) else f"{trace}: error: {err}"
        raise _fail(message) from None
    for line in render_json(report) if as_json else render_text(loaded, report):
        typer.echo(line)
    raise typer.Exit(1 if report.violated else 0)


@ltl_app.command("compile")
def compile(
    spec: SpecArg,
    out: Annotated[Path, typer.Option("-o", "--out", help="Output directory.")] = Path("."),
) -> None:
    """Generate a standalone Python monitor module (and a DOT file per property)."""
    from hprl.codegen import CodegenError, write

    loaded = load_spec_or_exit(spec)
    try:
        paths = write(loaded, out)
    except (CodegenError, OSError) as err:
        raise _fail(f"{spec}: error: {err}") from None
    for path in paths:
        typer.echo(str(path))


def ltl_main() -> None:
    """Entry point of `hprl-ltl`."""
    ltl_app()


# ---------------------------------------------------------------------------------------

app = typer.Typer(
    name="hprl",
    help="Hierarchical program-triggered RL with LTL safety shields.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.add_typer(ltl_app, name="ltl")


@app.command("demo")
def demo(
    out: Annotated[Path, typer.Option("-o", "--out", help="Where generated files go.")] = Path(
        "out/demo"
    ),
    episodes: Annotated[int, typer.Option(min=1, help="Episodes per shipped agent.")] = 3,
) -> None:
    """The main job on shipped defaults: spec, monitors, example trace, every agent.

    Checks and compiles the shipped driving spec, monitors the shipped example trace, and
    loads and runs every shipped agent for a few seeded episodes.
    """
    from hprl.agents.catalog import ALGO_NAMES, NAMES
    from hprl.agents.models import ModelError, load_model
    from hprl.agents.training import evaluate
    from hprl.codegen import CodegenError, write
    from hprl.monitors.trace import TraceError, check_trace, render_text

    spec_path = default_spec_path()
    typer.echo(f"== 1. checking the shipped spec {spec_path}")
    spec = load_spec_or_exit(spec_path)
    _print_summary(spec_path, spec)

    typer.echo(f"== 2. generating standalone monitors into {out}")
    try:
        for path in write(spec, out):
            typer.echo(f"  {path}")
    except (CodegenError, OSError) as err:
        raise _fail(f"{out}: error: {err}") from None

    trace = default_trace_path()
    typer.echo(f"== 3. monitoring the shipped example trace {trace}")
    try:
        report = check_trace(spec, trace)
    except TraceError as err:
        raise _fail(str(err)) from None
    for line in render_text(spec, report):
        typer.echo(f"  {line}")

    typer.echo(f"== 4. loading every shipped agent, {episodes} seeded episodes each")
    for agent in NAMES:
        for algo in ALGO_NAMES:
            try:
                model = load_model(agent, algo)
            except ModelError as err:
                raise _fail(f"error: {err}") from None
            r = evaluate(model, agent, algo, episodes, 10_000)
            typer.echo(
                f"  {agent:<18} {algo:<5} success {r.success_rate:6.1%}  "
                f"collisions {r.collision_rate:6.1%}  mean return {r.mean_return:8.2f}"
            )


# `hprl train` / `hprl eval` live with the agents (hprl.agents.cli imports nothing heavy)
app.command("train")(agents_cli.train)
app.command("eval")(agents_cli.evaluate)


def main() -> None:
    """Entry point of `hprl`."""
    app()


def verify_main() -> None:
    """Entry point of `hprl-verify` (Nagini over proofs/): not implemented yet."""
    typer.echo("hprl-verify: not implemented yet (see the verification issue)", err=True)
    raise SystemExit(2)
