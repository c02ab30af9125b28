"""Command lines: `hprl-verify` (Nagini), `hprl` (the rest); `hprl-ltl` is `hprl.ltl_cli`.

Commands are thin: they parse options, call the library, and print. Bad input is reported
as one line per problem (`file:line:col: error: ...`, with a caret snippet for spec errors)
and exit code 2; heavy imports (torch, highway-env) happen inside the commands that need
them so `--help` stays fast.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from hprl.agents import cli as agents_cli
from hprl.nagini_env import NaginiInstall, find_python

from . import run_cli
from .defaults import default_spec_path, default_trace_path
from .ltl_cli import VersionOpt, command_group, load_spec_or_exit, ltl_app
from .ltl_cli import fail as _fail
from .ltl_cli import ltl_main as ltl_main  # the `hprl-ltl` entry point (pyproject.toml)
from .ltl_cli import print_summary as _print_summary
from .ltl_cli import state_limit as _state_limit
from .ltl_cli import write_module as _write_module

if TYPE_CHECKING:
    from hprl.verify.checks import BmcCheck
    from hprl.verify_report import Case

# ---------------------------------------------------------------------------------------

app = command_group("hprl", "Hierarchical program-triggered RL with LTL safety shields.")
app.add_typer(ltl_app, name="ltl", help="The hprl-ltl commands: check, monitor, compile.")


@app.callback()
def _hprl_group(version: VersionOpt = False) -> None:
    """Hierarchical program-triggered RL with LTL safety shields."""


@app.command("demo", short_help="The main job on shipped defaults: spec, monitors, shield, agents.")
def demo(
    out: Annotated[Path, typer.Option("-o", "--out", help="Where generated files go.")] = Path(
        "out/demo"
    ),
    episodes: Annotated[int, typer.Option(
        min=1, help="Seeds per scenario, algo and shield setting.")] = 2,
    proofs: Annotated[Path, typer.Option(
        help="Folder of the proved program core and shield (hprl-verify it first)")] = Path(
        "proofs"),
    allow_unproved: Annotated[bool, typer.Option(
        "--allow-unproved", help="Run the core and shield text without a passing "
                                 "certificate (labelled unproved)")] = False,
) -> None:
    """The main job on shipped defaults: spec, monitors, shield, example trace, campaign.

    Checks the shipped driving spec and compiles its monitors and shield, monitors the
    shipped example trace, then runs a short campaign of the program P with the shipped
    agents behind the proved shield (`hprl-verify proofs/` first: `make demo` does).
    """
    from hprl.agents import backends
    from hprl.monitors.trace import TraceError, check_trace, render_text

    spec_path = default_spec_path()
    typer.echo(f"== 1. checking the shipped spec {spec_path}")
    spec = load_spec_or_exit(spec_path)
    _print_summary(spec_path, spec)

    typer.echo(f"== 2. generating standalone monitors and the shield into {out}")
    for path in _write_module(spec, out, _state_limit(None), shield=True):
        typer.echo(f"  {path}")

    trace = default_trace_path()
    typer.echo(f"== 3. monitoring the shipped example trace {trace}")
    try:
        report = check_trace(spec, trace)
    except TraceError as err:
        raise _fail(str(err)) from None
    for line in render_text(spec, report):
        typer.echo(f"  {line}")

    seeds = f"{episodes} seed{'s' if episodes != 1 else ''}"
    shield = "the unproved text of the shield" if allow_unproved else (
        f"the proved shield of {proofs}/")
    typer.echo(f"== 4. a short campaign ({', '.join(DEMO_SCENARIOS)}, {seeds}): the program "
               f"P drives each mission with the shipped agents, behind {shield} and without "
               "it, the spec's monitors watching")
    rows = run_cli.campaign_rows(list(DEMO_SCENARIOS), episodes, run_cli.DEFAULT_FIRST_SEED,
                                 backends.local(workers=2), algos=None, proofs=proofs,
                                 allow_unproved=allow_unproved, out=None, as_json=False)
    name, algo, seed = SHIELD_DECIDES
    typer.echo(f"== 5. where the shield changes the outcome: {name}, {algo}, seed {seed}, "
               "shielded and not")
    decided = run_cli.campaign_rows([name], 1, seed, backends.local(workers=2), algos=[algo],
                                    proofs=proofs, allow_unproved=allow_unproved, out=None,
                                    as_json=False)
    for row in decided:
        end = ("collided" if row.collisions else "crossed a red" if row.red_light_crossings
               else "reached the goal" if row.success_rate else "did not reach the goal")
        acts = ", ".join(f"{p} {n}" for p, n in sorted(row.interventions.items()))
        typer.echo(f"  {'shielded' if row.shielded else 'unshielded'}: {end}" + (
            f"; the shield changed {sum(row.interventions.values())} controls ({acts})"
            if row.shielded else ""))
    shielded = [r for r in rows + decided if r.shielded]
    bad = sum(sum(r.violations.values()) for r in shielded)
    acted = sum(sum(r.interventions.values()) for r in shielded)
    caught = sum(sum(r.violations.values()) for r in rows + decided if not r.shielded)
    verdict = ("NOT as proved" if bad else "as expected; the text ran unproved"
               if allow_unproved else "as proved")
    typer.echo(f"== summary: the spec checked, its monitors and shield generated, the example "
               f"trace's red-light violation found (it is there on purpose); shielded runs: "
               f"{bad} monitor violations ({verdict}), "
               f"the shield changed {acted} controls; unshielded runs: {caught} violations "
               "caught by the monitors. `hprl run` runs the whole campaign.")


#: What the demo's campaign shows: the shield preventing a red-light runner's crash, a
#: lead's sudden braking, and a route through traffic
DEMO_SCENARIOS = ("red_light_runner", "lead_braking", "route")
#: A mission whose outcome the shield changes with the shipped models (docs/results.md,
#: the route task): unshielded, the DQN left turn at SW drives into a slow car ahead of it
#: in the turn; shielded, property 4 holds it on the approach for a rival, and the slow car
#: has gone on when it turns
SHIELD_DECIDES = ("route", "dqn", 40_034)


# `hprl train` / `hprl eval` live with the agents (hprl.agents.cli imports nothing heavy)
app.command("train", short_help="Train one agent (logs under runs/).")(agents_cli.train)
app.command("eval", short_help="Evaluate a trained agent, or a town handover chain.")(
    agents_cli.evaluate)
app.command("run", short_help="The campaign: the paper's scenarios, shielded and not.")(
    run_cli.run)
app.command("report", short_help="The campaign table of `hprl run --out` folders, "
            "combined.")(run_cli.report)
app.command("town-stats", short_help="The town's traffic alone: step cost, crashes, stuck "
            "cars.")(agents_cli.town_stats)


def main() -> None:
    """Entry point of `hprl`."""
    app()


verify_app = command_group("hprl-verify")


@verify_app.command()
def verify(
    paths: Annotated[list[Path] | None, typer.Argument(
        metavar="PATH...", show_default=False,
        help="Files or folders; every .py under them that imports nagini_contracts is "
        "verified. Default: proofs/.")] = None,
    as_json: Annotated[bool, typer.Option(
        "--json", metavar="", help="One JSON object per module, then a summary.")] = False,
    junit: Annotated[Path | None, typer.Option(
        "--junit", metavar="FILE", help="Also write a JUnit XML report.")] = None,
    python: Annotated[str | None, typer.Option(
        "--python", metavar="PY", help="Python 3.12+ to build Nagini's venv with "
        "(default: found on PATH or under pyenv).")] = None,
    nagini: Annotated[Path | None, typer.Option(
        "--nagini", metavar="PATH", help="Use this Nagini install (a venv, or its python) "
        "instead of provisioning .venv-nagini/.")] = None,
    cache_dir: Annotated[Path | None, typer.Option(
        "--cache-dir", metavar="DIR", help="Result cache (default .hprl-verify/ at the "
        "checkout's root, or $HPRL_VERIFY_CACHE).")] = None,
    jobs: Annotated[int, typer.Option(min=1, max=16, help="Modules Viper verifies at once.")]
    = 2,
    timeout: Annotated[float, typer.Option(
        min=1, help="Seconds to wait for the verifier's start and for each module.")] = 600,
    provision: Annotated[bool, typer.Option(
        "--provision", metavar="", help="Only make sure Nagini's venv exists, then exit.")]
    = False,
    keep_warm: Annotated[float, typer.Option(
        "--keep-warm", metavar="SECONDS", min=0, help="Leave the verifier running that many "
        "idle seconds for the next runs, which then skip the JVM start; use a running one "
        "(0: start one for this run only).")] = 0,
    stop_warm: Annotated[bool, typer.Option(
        "--stop-warm", metavar="", help="Stop every verifier this Nagini install left "
        "running by --keep-warm (whatever its options), then exit.")] = False,
    allow_trusted: Annotated[bool, typer.Option(
        "--allow-trusted", metavar="", help="Report a module proved under trusted "
        "constructs (Assume, @ContractOnly, a recursive @Pure) as proved, not trusted; its "
        "certificate still lists them.")] = False,
    mutants: Annotated[bool, typer.Option(
        "--mutants", metavar="", help="Then mutate each generated shield (hprl.mutants) and "
        "require Nagini to reject every mutant; a survivor fails the run.")] = False,
    mutant_limit: Annotated[int | None, typer.Option(
        "--mutant-limit", metavar="N", min=1, help="At most N mutants per operator.")] = None,
    bmc: Annotated[int | None, typer.Option(
        "--bmc", metavar="K", min=1, help="Then check each generated shield "
        "with z3 for K steps (1 to 200) against its formulas' own bounded semantics.")]
    = None,
    spec: Annotated[list[Path] | None, typer.Option(
        "--spec", metavar="SPEC", help="Spec files for --bmc, matched to a shield by the "
        "sha256 in its header (default: specs/*.ltl).")] = None,
    version: VersionOpt = False,
) -> None:
    """Verify Nagini-annotated modules; write a proof certificate for each proved one.

    Exit 0 when every module is proved (and, with --mutants, every mutant rejected; with
    --bmc, no counterexample), 1 when any assertion or contract fails, a module does not
    translate, a mutant survives or z3 finds a counterexample, 2 on a set-up error or bad
    arguments.
    """
    from hprl.nagini_env import VerifySetupError, default_venv, existing, provisioned
    from hprl.verify import ModuleResult, run
    from hprl.verify.checks import bmc_checks, generated_shields
    from hprl.verify_report import json_lines, progress_lines, summary_line, write_junit

    def say(line: str) -> None:
        typer.echo(line, err=True)

    def install() -> NaginiInstall:
        if nagini is not None:
            return existing(nagini)
        return provisioned(default_venv(), python, say)

    def progress(result: ModuleResult, done: int, total: int) -> None:
        for line in progress_lines(result, done, total):
            typer.echo(line, err=as_json)

    if bmc is not None:
        from hprl.shield.bmc import MAX_DEPTH

        if bmc > MAX_DEPTH:  # refused before any proof runs
            raise _fail(f"--bmc {bmc}: error: expected 1 to {MAX_DEPTH} steps")
    specs = [(f, load_spec_or_exit(f)) for f in (
        spec if spec is not None else sorted(Path("specs").glob("*.ltl")))] if bmc else []
    try:
        if python is not None:
            find_python(python)  # a bad --python is an error even when the venv exists
        if provision:
            install()
            return
        if stop_warm:
            _stop_warm(nagini)
            return
        report = run(paths or [Path("proofs")], install, cache_dir=cache_dir, jobs=jobs,
                     timeout=timeout, progress=progress, echo=say, keep_warm=keep_warm,
                     allow_trusted=allow_trusted)
    except VerifySetupError as err:
        raise _fail(str(err)) from None
    if as_json:
        for line in json_lines(report):
            typer.echo(line)
    typer.echo(summary_line(report), err=as_json)
    extra: list[Case] = []
    ok = report.ok
    try:
        shields = generated_shields([r.path for r in report.results],
                                    checked=bmc is not None or mutants)
        if bmc is not None:  # an independent check: proved or not
            extra += _show_bmc(bmc_checks(shields, specs, spec is not None, bmc), as_json)
        if mutants and not report.ok:
            say("hprl-verify: mutants skipped: the modules themselves are not all proved")
        elif mutants:
            cases = _mutant_shields(shields, install, cache_dir=cache_dir, jobs=jobs,
                                    timeout=timeout, limit=mutant_limit, as_json=as_json)
            ok = ok and bool(cases)
            extra += cases
    except VerifySetupError as err:
        raise _fail(str(err)) from None
    if junit is not None:
        write_junit(report, junit, extra)
    raise typer.Exit(0 if ok and all(c.failure is None for c in extra) else 1)


def _stop_warm(nagini: Path | None) -> None:
    """`--stop-warm`: stop this install's warm verifiers (nothing to provision: without
    the venv no verifier is left running)."""
    from hprl.nagini_env import default_venv, existing
    from hprl.verify import stop_warm

    venv = existing(nagini) if nagini is not None else (
        existing(default_venv()) if default_venv().is_dir() else None)
    stopped = stop_warm(venv) if venv is not None else 0
    typer.echo("hprl-verify: " + (f"stopped the warm verifier ({stopped})" if stopped
                                  else "no warm verifier was running"), err=True)


def _mutant_shields(shields: list[Path], install: Callable[[], NaginiInstall], *,
                    cache_dir: Path | None, jobs: int, timeout: float, limit: int | None,
                    as_json: bool) -> list[Case]:
    """`--mutants` on each shield: a line (and with `as_json` a JSON line) per mutant as
    it finishes, then the kill rate; a case per mutant (none: no mutant was made)."""
    from hprl.mutants import Outcome, run_mutants
    from hprl.verify_report import mutant_case, mutant_json, mutant_line, mutants_line

    def progress(outcome: Outcome, done: int, total: int) -> None:
        typer.echo(mutant_line(outcome, done, total), err=as_json)
        if as_json:
            typer.echo(mutant_json(outcome))

    outcomes = run_mutants(shields, install, cache_dir=cache_dir, jobs=jobs, timeout=timeout,
                           limit=limit, progress=progress,
                           echo=lambda line: typer.echo(line, err=True))
    typer.echo(mutants_line(outcomes), err=as_json)
    return [mutant_case(o) for o in outcomes]


def _show_bmc(checks: list[BmcCheck], as_json: bool) -> list[Case]:
    """Each `--bmc` check's lines (and with `as_json` its JSON line); a case per check."""
    from hprl.verify_report import bmc_case, bmc_json, bmc_lines

    for check in checks:
        line = bmc_json(check)
        if as_json and line is not None:
            typer.echo(line)
        for text in bmc_lines(check):
            typer.echo(text, err=as_json)
    return [bmc_case(c) for c in checks]


def verify_main() -> None:
    """Entry point of `hprl-verify`."""
    verify_app()


if __name__ == "__main__":
    main()
