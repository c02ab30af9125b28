"""`hprl train` / `hprl eval`: train and evaluate the manoeuvre agents.

Heavy imports (torch, stable-baselines3, highway-env) happen inside the commands so that
importing this module, and `hprl --help`, stays fast.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Annotated

import typer

from hprl.agents.catalog import ALGO_NAMES, NAMES, seed_problem

app = typer.Typer(help="Train and evaluate the manoeuvre agents.", no_args_is_help=True,
                  pretty_exceptions_enable=False,
                  context_settings={"help_option_names": ["-h", "--help"]})

def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code=2)


def _check(agent: str, algo: str) -> None:
    if agent not in NAMES:
        raise _fail(f"unknown agent {agent!r}; expected one of: {', '.join(NAMES)}")
    if algo not in ALGO_NAMES:
        raise _fail(f"unknown algo {algo!r}; expected 'dqn' or 'ddpg'")


def _check_seeds(option: str, first: int, count: int = 1) -> None:
    problem = seed_problem(first, count)
    if problem:
        raise _fail(f"{option}: {problem}")


def _target(agent: str, algo: str, out: Path | None, force: bool) -> Path:
    """Where `train` saves: `--out` as given, `.zip` added as SB3 does, `DIR/AGENT_ALGO.zip`
    for an existing directory. An existing model is overwritten only with `--force`."""
    target = out or Path("runs/models") / f"{agent}_{algo}.zip"
    if target.is_dir():
        target = target / f"{agent}_{algo}.zip"
    elif target.suffix != ".zip":
        target = target.with_name(target.name + ".zip")
    if target.exists() and not force:
        raise _fail(f"{target} exists; pass --force to overwrite it")
    if target.is_dir():
        raise _fail(f"{target} is a directory, not a model file")
    try:  # before training, not after: a file in the target's folder must be creatable
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=target.parent):
            pass
    except OSError as err:
        raise _fail(f"cannot write {target}: {err.strerror or err}") from None
    return target


@app.command()
def train(
    agent: Annotated[str, typer.Argument(metavar="AGENT", help="Manoeuvre: " + ", ".join(NAMES))],
    algo: Annotated[str, typer.Option(help="dqn or ddpg")] = "dqn",
    steps: Annotated[int, typer.Option(min=1, help="Environment steps")] = 20_000,
    seed: Annotated[int, typer.Option(help="Learner and env seed")] = 0,
    out: Annotated[Path | None, typer.Option(
        help="Model .zip, or a directory for AGENT_ALGO.zip "
             "(default runs/models/AGENT_ALGO.zip)")] = None,
    force: Annotated[bool, typer.Option(
        "--force", metavar="", help="Overwrite an existing model")] = False,
) -> None:
    """Train one agent; TensorBoard logs and the episode monitor go under runs/AGENT_ALGO/."""
    _check(agent, algo)
    _check_seeds("--seed", seed)
    target = _target(agent, algo, out, force)
    from hprl.agents.training import train as run_training

    try:
        wall = run_training(agent, algo, steps, seed, target, Path("runs") / f"{agent}_{algo}",
                            progress_bar=True)
    except OSError as err:
        raise _fail(f"cannot write {err.filename or target}: {err.strerror or err}") from None
    typer.echo(f"saved {target} ({steps} steps, seed {seed}, {wall:.0f} s); evaluate it with\n"
               f"  hprl eval {agent} --algo {algo} --model {target}")


@app.command("eval")
def evaluate(
    agent: Annotated[str, typer.Argument(metavar="AGENT", help="Manoeuvre: " + ", ".join(NAMES))],
    algo: Annotated[str, typer.Option(help="dqn or ddpg")] = "dqn",
    episodes: Annotated[int, typer.Option(min=1, help="Seeded episodes")] = 100,
    first_seed: Annotated[int, typer.Option(help="Seed of the first episode")] = 1000,
    model: Annotated[Path | None, typer.Option(
        help="Model .zip (default: the shipped one)")] = None,
    as_json: Annotated[bool, typer.Option(
        "--json", metavar="", help="Print one JSON object")] = False,
) -> None:
    """Evaluate a trained agent: success rate, collision rate and mean return."""
    _check(agent, algo)
    _check_seeds("--first-seed", first_seed, episodes)
    if model is not None and model.is_dir():
        raise _fail(f"--model {model}: is a directory, not a model file")
    from hprl.agents.models import ModelError, load_model
    from hprl.agents.training import evaluate as run_eval

    try:
        loaded = load_model(agent, algo, model)
    except ModelError as exc:
        raise _fail(str(exc)) from exc
    result = run_eval(loaded, agent, algo, episodes, first_seed)
    if as_json:
        typer.echo(json.dumps(result.as_dict()))
    else:
        typer.echo(f"{agent} {algo}: {episodes} episodes from seed {first_seed}: success "
                   f"{result.success_rate:.1%}, collisions {result.collision_rate:.1%}, "
                   f"mean return {result.mean_return:.2f}")
