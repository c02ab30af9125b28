"""The program-triggered agents of Fig. 2a: the task's options (drive_straight and
left_turn) trained from scratch, each on its own option env (`training.build_model`), and
the program P triggering them on the task.

Accounting (ours): the program's env steps are the sum of its options' training steps,
half of the budget each; the point after T steps scores P with both options' weights
after T/2 steps each. The program itself is not learnt, so it costs no env steps.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from functools import partial
from pathlib import Path

from stable_baselines3.common.base_class import BaseAlgorithm

from hprl.agents.baselines.curves import Point, Snapshots, score
from hprl.agents.baselines.task import TASK, TIME_LIMIT, Tracker
from hprl.agents.campaign import start
from hprl.agents.program.driver import Policy, Program

#: the options the task's mission triggers
TASK_OPTIONS = ("drive_straight", "left_turn")


def train_options(budget: int, seed: int, every: int
                  ) -> dict[str, tuple[BaseAlgorithm, Snapshots]]:
    """Each task option trained budget/2 env steps from `seed`, its weights every
    every/2 (the program's point at `every` has both)."""
    from hprl.agents.training import build_model

    out = {}
    for name in TASK_OPTIONS:
        model = build_model(name, "dqn", seed)
        snapshots = Snapshots(every // len(TASK_OPTIONS))
        model.learn(total_timesteps=budget // len(TASK_OPTIONS), callback=snapshots)
        out[name] = model, snapshots
    return out


def curve(options: Mapping[str, tuple[BaseAlgorithm, Snapshots]], program: Program,
          seeds: Iterable[int]) -> list[Point]:
    """P scored with each round of the options' snapshots (k-th of each), at the sum of
    their training steps."""
    seeds = tuple(seeds)
    points = []
    rounds = zip(*(snapshots.taken for _, snapshots in options.values()), strict=True)
    for taken in rounds:
        for (model, _), (_, state) in zip(options.values(), taken, strict=True):
            model.policy.load_state_dict(state)
        points.append(score(sum(steps for steps, _ in taken), partial(play, program), seeds))
    return points


def play(program: Program, seed: int) -> Tracker:
    """One task episode of `program` (the shield included, as the paper's HPRL runs)."""
    env, obs, mission = start(TASK, seed)
    tracker = Tracker.at(env)
    policy_hz = int(env.config["policy_frequency"])
    program.run(env, obs, mission, seed, max_time=TIME_LIMIT / policy_hz, observe=tracker)
    return tracker


def program_for(spec_path: Path, proofs: Path, require_proof: bool,
                policies: Mapping[str, Policy]) -> Program:
    """P with the spec's proved core and shield (`require_proof=False`: run unproved)."""
    import warnings

    from hprl.agents.program.core import load_core, load_shield
    from hprl.ltl.spec import load_spec

    spec = load_spec(spec_path)
    core = load_core(proofs, spec, require_proof)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the unproved shield's warning: the caller says
        shield = load_shield(proofs, spec, require_proof)
    return Program(spec, core, shield, policies)
