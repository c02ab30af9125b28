"""`hprl run`: the campaign (the main job): the paper's scenarios on the town, the
program-triggered agents shielded and unshielded, one table per scenario."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from hprl.agents.catalog import ALGO_NAMES, seed_problem

from .defaults import default_spec_path
from .ltl_cli import fail as _fail
from .ltl_cli import load_spec_or_exit

if TYPE_CHECKING:
    from hprl.agents.backends import Backend
    from hprl.agents.campaign import EpisodeResult, Job, Row, Setup

#: Episodes per scenario × algo × shield setting by default: the whole campaign in a few
#: minutes on 2 cores
DEFAULT_SEEDS = 5
#: `--shield` settings -> shielded
SHIELD_SETTINGS = {"on": True, "off": False}
#: First episode seed by default: above every seed the agents were trained, selected or
#: evaluated on (docs/agents.md)
DEFAULT_FIRST_SEED = 40_000


def run(
    scenarios: Annotated[list[str] | None, typer.Argument(
        metavar="[SCENARIO]...", show_default=False,
        help="Scenarios to run (default: all; `--list` names them)")] = None,
    seeds: Annotated[int, typer.Option(min=1, help="Episodes per scenario, algo and "
                                                   "shield setting")] = DEFAULT_SEEDS,
    first_seed: Annotated[int, typer.Option(help="Seed of the first episode")] =
        DEFAULT_FIRST_SEED,
    workers: Annotated[int, typer.Option(min=1, help="Processes that share the "
                                                     "episodes (the local backend)")] = 2,
    backend: Annotated[str, typer.Option(
        help="local (this machine's processes) or ray (a Ray task per episode)")] = "local",
    ray_address: Annotated[str | None, typer.Option(
        help="The Ray cluster to run on (ray.init's address, e.g. auto or "
             "ray://HOST:10001; default: a local one started for the run)")] = None,
    algo: Annotated[list[str] | None, typer.Option(
        help="dqn or ddpg (repeatable; default both)")] = None,
    shield: Annotated[list[str] | None, typer.Option(
        help="on or off: shielded or unshielded runs only (repeatable; default both; "
             "the overhead column needs both)")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON list of rows "
                                          "(scenario × algo × shielded)")] = False,
    out: Annotated[Path | None, typer.Option(
        help="Write results.json, a Parquet trace per episode (readable by hprl-ltl "
             "monitor), a GIF of one episode per scenario and campaign.png here")] = None,
    proofs: Annotated[Path, typer.Option(
        help="Folder of the proved program core and generated shield")] = Path("proofs"),
    allow_unproved: Annotated[bool, typer.Option(
        "--allow-unproved", help="Run the core and shield text without a passing "
                                 "certificate (labelled unproved)")] = False,
    vehicles: Annotated[int | None, typer.Option(
        min=0, help="Traffic cars in the scenarios that have traffic (default: each "
                    "one's own, which --list shows)")] = None,
    list_: Annotated[bool, typer.Option("--list", help="List the scenarios and exit")] =
        False,
) -> None:
    """Run the campaign: each scenario's missions driven by the program P with the
    trained agents, behind the proved shield and without it; print per scenario the
    success rate, collisions, red-light crossings, the shield's interventions and the
    monitors' violations per property, mean speed and time to goal."""
    from hprl.agents import scenarios as catalogue

    if list_:
        for scn in catalogue.SCENARIOS.values():
            traffic = f" ({scn.vehicles} traffic cars)" if scn.vehicles else ""
            typer.echo(f"{scn.name:<22} {scn.description}{traffic}")
        return
    try:
        names = catalogue.names(scenarios or [])
    except KeyError as err:
        raise _fail(str(err.args[0])) from None
    algos = algo or list(ALGO_NAMES)
    if unknown := [a for a in algos if a not in ALGO_NAMES]:
        raise _fail(f"unknown algo {unknown[0]!r}; expected 'dqn' or 'ddpg'")
    if unknown := [s for s in shield or [] if s not in SHIELD_SETTINGS]:
        raise _fail(f"unknown shield setting {unknown[0]!r}; expected 'on' or 'off'")
    if problem := seed_problem(first_seed, seeds):
        raise _fail(f"--first-seed: {problem}")
    shields = [SHIELD_SETTINGS[s] for s in dict.fromkeys(shield or SHIELD_SETTINGS)]
    campaign_rows(list(names), seeds, first_seed, _backend(backend, workers, ray_address),
                  algos, proofs, allow_unproved, out, as_json, vehicles, shields)


def _backend(name: str, workers: int, ray_address: str | None) -> Backend:
    """`--backend`'s, or a one-line error (exit 2): an unknown name, an address without
    ray, ray not installed, an address that is malformed or takes no connection."""
    from hprl.agents import backends

    if name == "local" and ray_address is None:
        return backends.local(workers)
    if name == "local":
        raise _fail("--ray-address goes with --backend ray")
    if name != "ray":
        raise _fail(f"unknown backend {name!r}; expected 'local' or 'ray'")
    try:
        return backends.ray_cluster(ray_address)
    except ModuleNotFoundError as err:
        raise _fail(f"--backend ray needs Ray ({err}): pip install ray") from None
    except (ValueError, ConnectionError) as err:
        raise _fail(f"--ray-address {err}") from None


def campaign_rows(names: list[str], seeds: int, first_seed: int, backend: Backend,
                  algos: list[str] | None, proofs: Path, allow_unproved: bool,
                  out: Path | None, as_json: bool, vehicles: int | None = None,
                  shields: Sequence[bool] = (True, False)) -> list[Row]:
    """Check what the campaign needs (one-line errors, exit 2), run it, print its table
    (or JSON) and write `out`; the rows."""
    algos = algos or list(ALGO_NAMES)
    spec_path = default_spec_path()
    spec = load_spec_or_exit(spec_path)
    from hprl.agents import campaign
    from hprl.agents.models import ModelError
    from hprl.agents.program.core import ProgramError
    from hprl.agents.scenarios import scenario
    from hprl.agents.town.events import EventError
    from hprl.agents.town.routes import RouteError
    from hprl.shield import ShieldError

    setup = campaign.Setup(spec_path, proofs, not allow_unproved, vehicles)
    for name in names:  # refuse bad scenarios, unproved parts, missing models up front
        try:
            campaign.start(scenario(name), first_seed)[0].close()
        except (EventError, RouteError) as err:
            raise _fail(f"scenario {name}: {err}") from None
    try:
        for name in algos:
            campaign.prepare(setup, name)
    except (ProgramError, ShieldError) as err:
        hint = " (or pass --allow-unproved)" if "no passing proof" in str(err) else ""
        raise _fail(f"{err}{hint}") from None
    except ModelError as err:
        raise _fail(str(err)) from None
    todo = campaign.jobs(names, seeds, first_seed, algos, shields)
    film = campaign.filmed(todo) if out is not None else set()
    results = _run_with_progress(setup, todo, backend, record=out is not None, film=film)
    rows = campaign.summarise(results)
    label = "unproved" if allow_unproved else "proved"
    _print_rows(rows, label, as_json)
    if out is not None:
        try:
            written = campaign.write_outputs(out, spec, results, rows, label)
        except OSError as err:
            raise _fail(f"cannot write {err.filename or out}: {err.strerror or err}") from None
        traces = sum(p.suffix == ".parquet" for p in written)
        gifs = sum(p.suffix == ".gif" for p in written)
        typer.echo(f"wrote {out}/results.json, {traces} traces under {out}/traces/ (check one "
                   f"with `hprl-ltl monitor {spec_path} TRACE`), {gifs} "
                   f"GIF{'s' * (gifs != 1)} under {out}/gifs/ and {out}/campaign.png",
                   err=as_json)
    return rows


def _print_rows(rows: Sequence[Row], label: str, as_json: bool) -> None:
    """The campaign's table (one per scenario) or its JSON list, the shield labelled."""
    from hprl.agents import campaign

    if as_json:
        typer.echo(json.dumps([{**r.as_dict(), "shield": label} for r in rows], indent=1))
    else:
        for line in campaign.render(rows, label):
            typer.echo(line)


def report(
    runs: Annotated[list[Path], typer.Argument(
        help="Folders `hprl run --out` wrote, over different seeds", metavar="DIR...")],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON list of rows")] =
        False,
) -> None:
    """Print the campaign table of `hprl run --out` folders as of one run: a campaign split
    over sessions or machines (--first-seed apart), combined. The folders must come from
    the same code, spec and --vehicles; the same episode in two of them is refused, and
    the shield is labelled proved only if every folder's was."""
    from hprl.agents import campaign

    rows: list[Row] = []
    labels: set[str] = set()
    seen: dict[Job, Path] = {}
    for folder in runs:
        try:
            found, label, done = campaign.read_outputs(folder)
        except ValueError as err:
            raise _fail(str(err)) from None
        for job in done:
            if job in seen:
                setting = "shielded" if job.shielded else "unshielded"
                raise _fail(f"{seen[job]} and {folder} both ran {job.scenario} {job.algo} "
                            f"{setting} seed {job.seed}")
            seen[job] = folder
        rows += found
        labels.add(label)
    _print_rows(campaign.combine(rows), "proved" if labels == {"proved"} else "unproved",
                as_json)


def _run_with_progress(setup: Setup, todo: list[Job], backend: Backend, record: bool,
                       film: set[Job]) -> list[EpisodeResult]:
    """The campaign's episodes behind a progress bar on stderr."""
    from rich.console import Console
    from rich.progress import Progress

    from hprl.agents import campaign

    with Progress(transient=True, console=Console(stderr=True)) as bar:
        task = bar.add_task("episodes", total=len(todo))
        return campaign.run(setup, todo, backend, lambda _: bar.advance(task), record,
                            film)
