"""`hprl train` / `hprl eval`: train and evaluate the agents on the town's option envs.

Heavy imports (torch, stable-baselines3, highway-env) happen inside the commands so that
importing this module, and `hprl --help`, stays fast.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path
from typing import Annotated

import typer

from hprl.agents.catalog import ALGO_NAMES, TOWN_NAMES, agent_problem, seed_problem

app = typer.Typer(help="Train and evaluate the agents.", no_args_is_help=True,
                  pretty_exceptions_enable=False,
                  context_settings={"help_option_names": ["-h", "--help"]})

def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code=2)


def _check(agent: str, algo: str) -> None:
    if problem := agent_problem(agent):
        raise _fail(problem)
    if algo not in ALGO_NAMES:
        raise _fail(f"unknown algo {algo!r}; expected 'dqn' or 'ddpg'")


def _check_seeds(option: str, first: int, count: int = 1) -> None:
    problem = seed_problem(first, count)
    if problem:
        raise _fail(f"{option}: {problem}")


def _target(stem: str, out: Path | None, force: bool) -> Path:
    """Where `train` saves: `--out` as given, `.zip` added as SB3 does, `DIR/STEM.zip`
    for an existing directory. An existing model is overwritten only with `--force`."""
    target = out or Path("runs/models") / f"{stem}.zip"
    if target.is_dir():
        target = target / f"{stem}.zip"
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
    agent: Annotated[str, typer.Argument(
        metavar="AGENT", help="Agent: " + ", ".join(TOWN_NAMES))],
    algo: Annotated[str, typer.Option(help="dqn or ddpg")] = "dqn",
    steps: Annotated[int, typer.Option(min=1, help="Environment steps")] = 20_000,
    seed: Annotated[int, typer.Option(help="Learner and env seed")] = 0,
    out: Annotated[Path | None, typer.Option(
        help="Model .zip, or a directory for AGENT_ALGO.zip "
             "(default runs/models/AGENT_ALGO.zip)")] = None,
    force: Annotated[bool, typer.Option(
        "--force", metavar="", help="Overwrite an existing model")] = False,
    select_every: Annotated[int | None, typer.Option(
        min=1, help="Every N steps score the greedy policy on validation seeds and keep the "
                    "best checkpoint (the final model competes too)")] = None,
    select_seed: Annotated[int, typer.Option(
        help="First validation seed for --select-every")] = 5000,
    select_episodes: Annotated[int, typer.Option(
        min=1, help="Validation episodes per checkpoint for --select-every")] = 100,
    set_: Annotated[list[str] | None, typer.Option(
        "--set", metavar="NAME=VALUE",
        help="Override a hyper-parameter (e.g. learning_rate=3e-4) or set the env "
             "(vehicles=N: N traffic cars); repeatable")] = None,
    init: Annotated[Path | None, typer.Option(
        metavar="MODEL", help="Fine-tune: start from this model's networks (same agent "
                              "and algo; empty replay buffer)")] = None,
) -> None:
    """Train one agent on its option env; the progress bar shows the steps and the last
    100 episodes' mean return and success rate. TensorBoard logs and the episode monitor
    go under runs/STEM/ (STEM: the model file's name, by default AGENT_ALGO)."""
    _check(agent, algo)
    _check_seeds("--seed", seed)
    _check_seeds("--select-seed", select_seed, select_episodes)
    target = _target(f"{agent}_{algo}", out, force)
    from hprl.agents.training import Selection
    from hprl.agents.training import train as run_training

    selection = (None if select_every is None
                 else Selection(select_every, select_seed, select_episodes))
    overrides, env_config = _settings(algo, set_ or [])
    start = None
    if init is not None:
        from hprl.agents.models import ModelError, load_model
        try:
            start = load_model(agent, algo, init)
        except ModelError as exc:
            raise _fail(f"--init: {exc}") from exc
    try:
        wall = run_training(agent, algo, steps, seed, target, Path("runs") / target.stem,
                            progress_bar=True, selection=selection,
                            overrides=overrides, env_config=env_config, init=start)
    except OSError as err:
        raise _fail(f"cannot write {err.filename or target}: {err.strerror or err}") from None
    typer.echo(f"saved {target} ({steps} steps, seed {seed}, {wall:.0f} s); evaluate it with\n"
               f"  hprl eval {agent} --algo {algo} --model {target}")


def _settings(algo: str | None, items: list[str]) -> tuple[dict[str, float], dict[str, int]]:
    """`--set NAME=VALUE` pairs, checked before anything runs: (hyper-parameter overrides,
    env settings). With `algo` None (eval) only env settings are allowed."""
    from hprl.agents.training import ENV_SETTINGS, env_settings, hyperparams

    params: dict[str, float] = {}
    env: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not sep or not math.isfinite(value):
            raise _fail(f"--set {item}: expected NAME=NUMBER")
        (env if name.strip() in ENV_SETTINGS or algo is None else params)[name.strip()] = value
    try:
        if algo is not None:
            hyperparams(algo, params)
        return params, env_settings(env)
    except ValueError as err:
        raise _fail(f"--set: {err}") from None


@app.command("eval")
def evaluate(
    agent: Annotated[str | None, typer.Argument(
        metavar="[AGENT]", help="Agent: " + ", ".join(TOWN_NAMES) + " (not with --chain)")
    ] = None,
    algo: Annotated[str, typer.Option(help="dqn or ddpg")] = "dqn",
    episodes: Annotated[int, typer.Option(min=1, help="Seeded episodes")] = 100,
    first_seed: Annotated[int, typer.Option(help="Seed of the first episode")] = 1000,
    model: Annotated[Path | None, typer.Option(
        help="Model .zip (default: the shipped one)")] = None,
    as_json: Annotated[bool, typer.Option(
        "--json", metavar="", help="Print one JSON object")] = False,
    chain: Annotated[str | None, typer.Option(
        metavar="A,B,...", help="A handover chain, e.g. change_left_lane,drive_straight")
    ] = None,
    model_dir: Annotated[Path | None, typer.Option(
        help="With --chain: folder of AGENT_ALGO.zip models (default: the shipped "
             "ones)")] = None,
    set_: Annotated[list[str] | None, typer.Option(
        "--set", metavar="NAME=VALUE",
        help="Set the env (vehicles=N: N traffic cars); repeatable")] = None,
) -> None:
    """Evaluate a trained agent on its option env (success rate, collision rate and mean
    return; a progress bar over the episodes on stderr), or with --chain the agents of a
    handover chain run one after another in one town world."""
    if chain is not None:
        if agent is not None or model is not None:
            raise _fail("--chain names its agents: give no AGENT and no --model")
        if set_:
            raise _fail("--set goes with one agent, not with --chain")
        _evaluate_chain(chain, algo, episodes, first_seed, model_dir, as_json)
        return
    if agent is None:
        raise _fail("missing AGENT (or --chain A,B,...)")
    if model_dir is not None:
        raise _fail("--model-dir goes with --chain; use --model for one agent")
    _check(agent, algo)
    _check_seeds("--first-seed", first_seed, episodes)
    if model is not None and model.is_dir():
        raise _fail(f"--model {model}: is a directory, not a model file")
    _, env_config = _settings(None, set_ or [])
    from hprl.agents.models import ModelError, load_model
    from hprl.agents.training import evaluate as run_eval

    try:
        loaded = load_model(agent, algo, model)
    except ModelError as exc:
        raise _fail(str(exc)) from exc
    result = run_eval(loaded, agent, algo, episodes, first_seed, env_config, progress=True)
    if as_json:
        typer.echo(json.dumps(result.as_dict()))
    else:
        typer.echo(f"{agent} {algo}: {episodes} episodes from seed {first_seed}: success "
                   f"{result.success_rate:.1%}, collisions {result.collision_rate:.1%}, "
                   f"mean return {result.mean_return:.2f}")


def _evaluate_chain(chain: str, algo: str, episodes: int, first_seed: int,
                    model_dir: Path | None, as_json: bool) -> None:
    names = [name.strip() for name in chain.split(",")]
    for name in names:
        _check(name, algo)
    _check_seeds("--first-seed", first_seed, episodes)
    if model_dir is not None and not model_dir.is_dir():
        raise _fail(f"--model-dir {model_dir}: not a directory")
    from hprl.agents.models import ModelError, load_model, model_path
    from hprl.agents.town.chains import chain_start, evaluate_chain, learner_policy

    try:
        chain_start(names)
    except KeyError as exc:
        raise _fail(str(exc.args[0])) from None
    policies = []
    for name in names:
        path = (model_path(name, algo) if model_dir is None
                else model_dir / f"{name}_{algo}.zip")
        try:
            policies.append(learner_policy(load_model(name, algo, path), name, algo))
        except ModelError as exc:
            raise _fail(str(exc)) from exc
    stats = evaluate_chain(names, policies, episodes, first_seed)
    if as_json:
        typer.echo(json.dumps({"chain": names, "algo": algo, "episodes": episodes,
                               "first_seed": first_seed, "success_rate": stats.success_rate,
                               "completed": stats.completed,
                               "with_program_stops": stats.with_stops}))
        return
    for line in chain_text(names, algo, stats.success_rate, stats.completed, stats.with_stops,
                           first_seed):
        typer.echo(line)


def chain_text(names: list[str], algo: str, success_rate: float, completed: dict[int, int],
               with_stops: int, first_seed: int) -> list[str]:
    """`hprl eval --chain`'s report: the success rate, then how far the episodes got."""
    episodes = sum(completed.values())
    lines = [f"{' > '.join(names)} ({algo}), {_count(episodes, 'episode')} from seed "
             f"{first_seed}: success {success_rate:.1%}"]
    for done in sorted(completed, reverse=True):
        lines.append(f"  {_count(completed[done], 'episode')} completed {done} of "
                     f"{_count(len(names), 'option')}")
    lines.append(f"  {_count(with_stops, 'episode')} with a program stop on the way")
    return lines


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def town_stats(
    vehicles: Annotated[int, typer.Option(help="Traffic cars kept on the town")] = 120,
    steps: Annotated[int, typer.Option(help="Policy steps (5 Hz) to run")] = 300,
    seed: Annotated[int, typer.Option(help="Seed of the traffic")] = 0,
    stock: Annotated[bool, typer.Option(
        "--stock", metavar="", help="highway-env's own searches and IDM act, not ours")] = False,
    signal_plan: Annotated[str, typer.Option(
        help="The signalised junction's plan: protected (every turn protected) or "
             "permissive (opposing approaches green together)")] = "protected",
    as_json: Annotated[bool, typer.Option(
        "--json", metavar="", help="Print one JSON object")] = False,
) -> None:
    """Run the town's traffic alone and report what the density bars read: CPU ms per
    policy step, traffic crashes, the lowest speed, cars standing still but behind a red,
    and what the junctions carry (cars into each box an hour: where the town saturates)."""
    _check_seeds("--seed", seed)
    if vehicles < 0 or steps < 1:
        raise _fail(f"--vehicles must be >= 0 and --steps >= 1, not {vehicles} and {steps}")
    from hprl.agents.town.signals import PLANS
    from hprl.agents.town.stats import STUCK_REPORT, traffic_stats

    if signal_plan not in PLANS:
        raise _fail(f"--signal-plan must be one of {', '.join(PLANS)}, not {signal_plan!r}")
    stats = traffic_stats(vehicles, steps, seed, indexed=not stock, signal_plan=signal_plan)
    if as_json:
        typer.echo(json.dumps(stats.to_json()))
        return
    typer.echo(f"{vehicles} vehicles ({stats.mean_vehicles:.1f} on the map on average), "
               f"{steps} steps from seed {seed}: {stats.ms_per_step:.1f} ms per step (CPU), "
               f"{stats.traffic_crashes} crashes, lowest speed {stats.min_speed:.2f} m/s, "
               f"{stats.red_crossings} red lights crossed, {stats.stuck} cars standing "
               f"{STUCK_REPORT:.0f} s or more not behind a red (longest "
               f"{stats.longest_stuck_s:.1f} s); cars into each junction an hour: "
               + ", ".join(f"{name} {flow:.0f}" for name, flow in stats.junction_flow.items()))
