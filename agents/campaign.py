"""The campaign: every scenario with the program-triggered agents, DQN and DDPG, shielded
and unshielded, on seeded episodes; what the shield buys, per scenario.

An episode is one mission of a scenario (`scenarios.py`) driven by the program P
(`program.driver.Program`) with one algorithm's six option models. Shielded and
unshielded runs of a seed start from the same world. The spec's monitors watch every
step of both, so a shielded run's verdicts check the shield, and an unshielded run's
show what it let through. Episodes are independent: a backend (`backends.py`: this
machine's processes or a Ray cluster) runs them, and the results do not depend on which
or on how many workers it has.
"""

from __future__ import annotations

import csv
import itertools
import json
import time
import warnings
from collections import Counter
from collections.abc import Callable, Collection, Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from hprl.agents.backends import Backend, local
from hprl.agents.catalog import ALGO_NAMES, TOWN_NAMES
from hprl.agents.film import Film
from hprl.agents.program.core import load_core, load_shield
from hprl.agents.program.driver import Outcome, Program
from hprl.agents.program.mission import Mission, plan
from hprl.agents.scenarios import Scenario, scenario
from hprl.agents.town.option_envs.drive_straight import TownDriveStraight
from hprl.ltl.spec import Spec, load_spec


@dataclass(frozen=True)
class Setup:
    """What every episode needs, picklable for worker processes (the shipped models)."""

    spec_path: Path
    proofs: Path
    require_proof: bool
    #: traffic cars in the scenarios that have traffic (the route task), instead of theirs
    vehicles: int | None = None


@dataclass(frozen=True)
class Job:
    scenario: str
    algo: str
    shielded: bool
    seed: int


@dataclass(frozen=True)
class EpisodeResult:
    job: Job
    outcome: Outcome
    succeeded: bool  # the goal reached (no collision, on the road)
    wall: float  # s of CPU time the episode took (program, agents, world; not filming)
    gif: bytes | None = None  # the episode filmed (`film.Film`), when asked


_CACHE: dict[tuple[Setup, str], tuple[Spec, Callable[[bool], Program]]] = {}


def prepare(setup: Setup, algo: str) -> tuple[Spec, Callable[[bool], Program]]:
    """The spec and a factory of programs for `algo`: the core, the shield and the six
    shipped models loaded once per process (`ProgramError`, `ShieldError`, `ModelError`
    when one is missing or unproved)."""
    key = (setup, algo)
    if key not in _CACHE:
        from hprl.agents.models import load_model
        from hprl.agents.town.chains import learner_policy

        spec = load_spec(setup.spec_path)
        core = load_core(setup.proofs, spec, setup.require_proof)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the unproved shield's warning: reported
            shield = load_shield(setup.proofs, spec, setup.require_proof)
        policies = {name: learner_policy(load_model(name, algo), name, algo)
                    for name in TOWN_NAMES}

        def make(shielded: bool) -> Program:
            return Program(spec, core, shield, policies, shielded=shielded)

        _CACHE[key] = spec, make
    return _CACHE[key]


def start(scn: Scenario, seed: int) -> tuple[TownDriveStraight, np.ndarray, Mission]:
    """The episode's world, reset at the mission's start, and the mission (a bad event or
    route is an `EventError` / `RouteError` here)."""
    rng = np.random.default_rng(seed)
    (entry, goal), events = scn.draw(rng)
    env = TownDriveStraight(config={"vehicles": scn.vehicles, "events": events,
                                    "signal_plan": scn.signal_plan})
    options: dict[str, Any] = {"route": (entry, goal), "leg": scn.leg}
    if scn.start_s is not None:
        options["start_s"] = float(rng.uniform(*scn.start_s))
    if scn.via is not None:
        options["via"] = scn.via
    obs, _ = env.reset(seed=seed, options=options)
    return env, obs, plan(env.road.planner, entry, goal, scn.via, env.ego.leg)


def run_episode(setup: Setup, job: Job, record: bool = False,
                film: bool = False) -> EpisodeResult:
    """One seeded mission of `job.scenario` (the same world for both shield settings),
    with its trace if `record` and its GIF if `film`."""
    import torch

    torch.set_num_threads(1)
    scn = scenario(job.scenario)
    if setup.vehicles is not None and scn.vehicles:
        scn = replace(scn, vehicles=setup.vehicles)
    _, make = prepare(setup, job.algo)
    program = make(job.shielded)
    program.record = record
    camera = Film() if film else None
    started = time.process_time()
    env, obs, mission = start(scn, job.seed)
    out = program.run(env, obs, mission, job.seed, observe=camera)
    env.close()
    wall = time.process_time() - started - (camera.seconds if camera else 0.0)
    return EpisodeResult(job, out, out.success, wall, camera.gif() if camera else None)


@dataclass
class Row:
    """One scenario × algo × shield setting over its episodes."""

    scenario: str
    algo: str
    shielded: bool
    episodes: int = 0
    success_rate: float = 0.0
    collisions: int = 0
    off_road: int = 0
    red_light_crossings: int = 0
    #: options begun outside their initiation set (`Outcome.outside_initiation`; None:
    #: not counted, in the output of an older `hprl run`)
    outside_initiation: int | None = None
    #: property -> policy steps the shield changed the control for it
    interventions: dict[str, int] = field(default_factory=dict)
    #: property -> episodes in which its monitor reported `violated`
    violations: dict[str, int] = field(default_factory=dict)
    mean_speed: float = 0.0  # m/s over the episodes
    time_to_goal: float | None = None  # s, mean over the episodes that reached the goal
    steps: int = 0
    ms_per_step: float = 0.0  # CPU ms per policy step
    shield_share: float = 0.0  # part of the step time spent in the shield's step
    #: shielded rows: the shield's ms per step less the pass-through's (the unshielded
    #: twin's watch, which only moves the monitors), as a part of the step time
    overhead: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def summarise(results: Iterable[EpisodeResult]) -> list[Row]:
    """Rows in the order of the results' first appearance."""
    groups: dict[tuple[str, str, bool], list[EpisodeResult]] = {}
    for r in results:
        groups.setdefault((r.job.scenario, r.job.algo, r.job.shielded), []).append(r)
    rows = []
    for (name, algo, shielded), group in groups.items():
        outs = [r.outcome for r in group]
        steps = sum(o.steps for o in outs)
        wall = sum(r.wall for r in group)
        goals = [o.time for o in outs if o.success]
        interventions: Counter[str] = sum((o.interventions for o in outs), Counter())
        violations = Counter(p for o in outs for p in o.violations)
        rows.append(Row(
            name, algo, shielded, len(group), sum(r.succeeded for r in group) / len(group),
            sum(o.collision for o in outs), sum(o.off_road for o in outs),
            sum(o.red_light_crossings for o in outs),
            sum(o.outside_initiation for o in outs), dict(sorted(interventions.items())),
            dict(sorted(violations.items())),
            float(np.mean([o.mean_speed for o in outs])),
            float(np.mean(goals)) if goals else None, steps,
            1000 * wall / max(steps, 1),
            sum(o.shield_seconds for o in outs) / wall if wall else 0.0))
    return _with_overhead(rows)


def combine(rows: Iterable[Row]) -> list[Row]:
    """The rows of runs over different seeds (a campaign split over sessions or machines)
    as `summarise` gives them over all the episodes at once: counts summed, success and
    speed weighted by episodes, time to goal by goals reached, step costs by steps."""
    groups: dict[tuple[str, str, bool], list[Row]] = {}
    for r in rows:
        groups.setdefault((r.scenario, r.algo, r.shielded), []).append(r)
    combined = []
    for (name, algo, shielded), group in groups.items():
        episodes = sum(r.episodes for r in group)
        goals = [round(r.success_rate * r.episodes) for r in group]
        walls = [r.ms_per_step * r.steps / 1000 for r in group]
        steps, wall, reached = sum(r.steps for r in group), sum(walls), sum(goals)
        combined.append(Row(
            name, algo, shielded, episodes, reached / episodes,
            sum(r.collisions for r in group), sum(r.off_road for r in group),
            sum(r.red_light_crossings for r in group),
            None if any(r.outside_initiation is None for r in group)
            else sum(r.outside_initiation or 0 for r in group),
            dict(sorted(sum((Counter(r.interventions) for r in group), Counter()).items())),
            dict(sorted(sum((Counter(r.violations) for r in group), Counter()).items())),
            sum(r.mean_speed * r.episodes for r in group) / episodes,
            sum(r.time_to_goal * n for r, n in zip(group, goals, strict=True)
                if r.time_to_goal is not None) / reached if reached else None,
            steps, 1000 * wall / max(steps, 1),
            sum(r.shield_share * w for r, w in zip(group, walls, strict=True)) / wall
            if wall else 0.0))
    return _with_overhead(combined)


def _with_overhead(rows: list[Row]) -> list[Row]:
    """Each shielded row's overhead against its unshielded twin of the same run: what the
    shield costs per step beyond a pass-through that still watches the monitors."""
    def shield_ms(r: Row) -> float:
        return r.shield_share * r.ms_per_step

    twins = {(r.scenario, r.algo): r for r in rows if not r.shielded}
    return [replace(r, overhead=(shield_ms(r) - shield_ms(twins[r.scenario, r.algo]))
                    / r.ms_per_step)
            if r.shielded and (r.scenario, r.algo) in twins and r.ms_per_step else r
            for r in rows]


def jobs(scenarios: Sequence[str], seeds: int, first_seed: int,
         algos: Sequence[str] = ALGO_NAMES, shields: Sequence[bool] = (True, False)
         ) -> list[Job]:
    """Every scenario × algo × shield setting × seed."""
    return [Job(name, algo, shielded, first_seed + i) for name, algo, shielded, i in
            itertools.product(scenarios, algos, shields, range(seeds))]


def filmed(todo: Sequence[Job]) -> set[Job]:
    """The episode per scenario that `write_outputs` keeps a GIF of: its first shielded
    job (the first algo's, the first seed's), its first job where none is shielded."""
    first: dict[str, Job] = {}
    for job in sorted(todo, key=lambda j: not j.shielded):  # stable: shielded jobs first
        first.setdefault(job.scenario, job)
    return set(first.values())


def run(setup: Setup, todo: Sequence[Job], backend: Backend | None = None,
        progress: Callable[[EpisodeResult], None] | None = None, record: bool = False,
        film: Collection[Job] = ()) -> list[EpisodeResult]:
    """Every job's episode on `backend` (default: this process), in job order, with its
    trace if `record` and a GIF for the jobs in `film`; `progress` is called as each one
    finishes."""
    done: dict[int, EpisodeResult] = {}
    for i, result in (backend or local())(partial(_episode, setup, record, frozenset(film)),
                                          todo):
        done[i] = result
        if progress:
            progress(result)
    return [done[i] for i in range(len(todo))]  # a job the backend lost: KeyError


def _episode(setup: Setup, record: bool, film: frozenset[Job], job: Job) -> EpisodeResult:
    """`run_episode` as a backend's task (picklable: a module function)."""
    return run_episode(setup, job, record, job in film)


def render(rows: Sequence[Row], shield: str) -> list[str]:
    """One small table per scenario: a line per algo and shield setting."""
    lines: list[str] = []
    for name, grouped in itertools.groupby(rows, key=lambda r: r.scenario):
        group_rows = list(grouped)
        lines += [f"== {name}: {scenario(name).description}",
                  f"  {'algo':<5} {'shield':<11} {'success':>7} {'coll.':>5} {'red':>4} "
                  f"{'speed':>6} {'to goal':>7}  interventions / violations"]
        for r in group_rows:
            setting = shield if r.shielded else "off"
            to_goal = "-" if r.time_to_goal is None else f"{r.time_to_goal:.1f} s"
            act = ", ".join(f"{p} {n}" for p, n in r.interventions.items()) or "none"
            bad = ", ".join(f"{p} {n}" for p, n in r.violations.items()) or "none"
            lines.append(f"  {r.algo:<5} {setting:<11} {r.success_rate:>7.0%} "
                         f"{r.collisions:>5} {r.red_light_crossings:>4} "
                         f"{r.mean_speed:>4.1f} m/s {to_goal:>7}  {act} / {bad}")
        outside = [f"{r.algo} {shield if r.shielded else 'off'} {r.outside_initiation}"
                   for r in group_rows if r.outside_initiation is not None]
        if outside:
            lines.append("  options begun outside their initiation set: " + ", ".join(outside))
        costs = [f"{r.algo} {r.overhead:.1%} of {r.ms_per_step:.1f} ms" for r in group_rows
                 if r.overhead is not None]
        if costs:
            lines.append(f"  shield overhead per step, against pass-through: {', '.join(costs)}")
    return lines


def write_outputs(out: Path, spec: Spec, results: Sequence[EpisodeResult],
                  rows: Sequence[Row], shield: str) -> list[Path]:
    """results.json, episodes.csv (what ended each episode: which seeds failed, and
    how), a Parquet trace per episode (the spec's signals and the controls sent, one row
    per policy step: `hprl-ltl monitor` reads it), a GIF per filmed episode and
    campaign.png."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out.mkdir(parents=True, exist_ok=True)
    results_json = json.dumps([{**r.as_dict(), "shield": shield} for r in rows], indent=1)
    written = [_replace(out / "results.json", lambda tmp: tmp.write_text(results_json)),
               _replace(out / "episodes.csv", partial(_episodes_csv, results))]
    columns = [*spec.observations, *spec.controls]
    for r in results:
        j = r.job
        name = f"{j.algo}_{'shielded' if j.shielded else 'unshielded'}_{j.seed}"
        path = out / "traces" / j.scenario / f"{name}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        table = pa.table({c: [row[c] for row in r.outcome.trace] for c in columns})
        written.append(_replace(path, partial(pq.write_table, table)))
        if r.gif is not None:
            path = out / "gifs" / j.scenario / f"{name}.gif"
            path.parent.mkdir(parents=True, exist_ok=True)
            written.append(_replace(path, partial(Path.write_bytes, data=r.gif)))
    written.append(_plot(out / "campaign.png", rows))
    return written


def read_outputs(out: Path) -> tuple[list[Row], str, list[Job]]:
    """What `write_outputs` wrote to `out`: its rows, the shield's label (proved or
    unproved) and the jobs of its episodes (ValueError naming the file that is missing
    or is not a campaign's)."""
    from pydantic import TypeAdapter, ValidationError

    if out.exists() and not out.is_dir():
        raise ValueError(f"{out}: not a folder (`hprl run --out DIR` writes a folder)")
    results, episodes = out / "results.json", out / "episodes.csv"
    try:
        text = results.read_text(encoding="utf-8")
        with episodes.open(newline="", encoding="utf-8") as stream:
            done = [Job(e["scenario"], e["algo"], e["shielded"] == "True", int(e["seed"]))
                    for e in csv.DictReader(stream)]
    except OSError as err:
        raise ValueError(f"cannot read {err.filename}: {err.strerror}") from None
    except (ValueError, KeyError) as err:
        raise ValueError(f"{episodes}: not the output of `hprl run --out` ({err})") from None
    try:
        rows = TypeAdapter(list[Row]).validate_json(text, strict=True)
    except ValidationError as err:
        first = err.errors()[0]
        where = ".".join(map(str, first["loc"]))
        raise ValueError(f"{results}: not the output of `hprl run --out` "
                         f"({f'row {where}: ' if where else ''}{first['msg']})") from None
    labels = {entry.get("shield") for entry in json.loads(text)}
    if labels not in ({"proved"}, {"unproved"}):
        raise ValueError(f"{results}: not the output of `hprl run --out` (shield labels "
                         f"{sorted(map(str, labels))})")
    counted = sum(r.episodes for r in rows)
    if counted != len(done):
        raise ValueError(f"{out}: not the output of `hprl run --out` ({len(done)} episodes "
                         f"in episodes.csv, {counted} in results.json)")
    return rows, labels.pop(), done


def _episodes_csv(results: Sequence[EpisodeResult], path: Path) -> None:
    """One line per episode: its job, what ended it, world time and distance driven."""
    with path.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(["scenario", "algo", "shielded", "seed", "end", "time_s",
                         "distance_m", "tasks_done", "outside_initiation"])
        for r in results:
            o = r.outcome
            writer.writerow([r.job.scenario, r.job.algo, r.job.shielded, r.job.seed, o.end,
                             f"{o.time:.1f}", f"{o.distance:.1f}", o.tasks_done,
                             o.outside_initiation])


def _replace(path: Path, write: Callable[[Path], object]) -> Path:
    """`write` a file beside `path` (same suffix, for writers that go by it), then move
    it there: no half-written output is left as if complete."""
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    try:
        write(tmp)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _plot(path: Path, rows: Sequence[Row]) -> Path:
    """Bars per scenario: success and collisions, shielded beside unshielded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r.scenario for r in rows))
    fig, axes = plt.subplots(2, 1, figsize=(max(8.0, 1.1 * len(names)), 7), sharex=True)
    ran = {(r.algo, r.shielded) for r in rows}  # a bar only for what was run
    settings = [s for s in itertools.product(ALGO_NAMES, (True, False)) if s in ran]
    width = 0.8 / len(settings)
    for k, (algo, shielded) in enumerate(settings):
        picked = {r.scenario: r for r in rows if (r.algo, r.shielded) == (algo, shielded)}
        xs = [i + (k - (len(settings) - 1) / 2) * width for i in range(len(names))]
        label = f"{algo} {'shielded' if shielded else 'unshielded'}"
        axes[0].bar(xs, [100 * picked[n].success_rate if n in picked else 0 for n in names],
                    width, label=label)
        axes[1].bar(xs, [picked[n].collisions / picked[n].episodes if n in picked else 0
                         for n in names], width, label=label)
    axes[0].set_ylabel("success [%]")
    axes[1].set_ylabel("collisions per episode")
    axes[1].set_xticks(range(len(names)), names, rotation=30, ha="right")
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    try:
        return _replace(path, lambda tmp: fig.savefig(tmp, dpi=120))
    finally:
        plt.close(fig)
