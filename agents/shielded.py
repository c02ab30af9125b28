"""A shipped agent driving behind the shield: episodes with the spec's monitors watching.

The shield sits on the agent's option env below the learner's wrappers
(`make_env(name, algo, shield=...)`), so the agent sees exactly the env it was trained on
while every action it takes passes the shield; the spec's own monitors step on each
observation and the control sent, so a violation would show whatever the shield claims.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import torch
from stable_baselines3.common.base_class import BaseAlgorithm

from hprl.ltl.spec import Spec
from hprl.monitors import SpecMonitor, Verdict
from hprl.shield import Shield

from .town.learning import make_town_env
from .town.option_envs.base import TownOptionEnv


@dataclass(frozen=True)
class ShieldedResult:
    agent: str
    algo: str
    episodes: int
    success_rate: float
    collision_rate: float
    steps: int
    interventions: int  # steps where the shield changed the agent's control
    violations: int  # steps where a spec monitor reported `violated` (should be 0)
    #: episodes that ran out of time, neither reaching the sub-goal nor failing (e.g. held
    #: at a stop by the shield for a whole red)
    timeouts: int


def run_shielded(model: BaseAlgorithm, name: str, algo: str, spec: Spec, shield: Shield,
                 episodes: int, first_seed: int = 0) -> ShieldedResult:
    """`episodes` deterministic episodes of agent `name` behind `shield`, seeded
    `first_seed`, `first_seed + 1`, …"""
    torch.set_num_threads(1)
    env = make_town_env(name, algo, shield=shield)
    town = cast(TownOptionEnv, env.unwrapped)
    successes = collisions = steps = interventions = violations = timeouts = 0
    for i in range(episodes):
        obs, info = env.reset(seed=first_seed + i)
        monitor = SpecMonitor(spec)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            seen = {k: v for k, v in town.spec_signals().items() if k in spec.observations}
            obs, _, terminated, truncated, info = env.step(action)
            sent = info["shield"]["sent"]
            verdicts = monitor.step({**seen, "throttle": sent.throttle, "brake": sent.brake,
                                     "steer": sent.steer})
            steps += 1
            interventions += bool(info["shield"]["interventions"])
            violations += Verdict.VIOLATED in verdicts.values()
            done = terminated or truncated
        successes += bool(info["success"])
        collisions += bool(info["crashed"])
        timeouts += bool(truncated and not terminated)
    env.close()
    return ShieldedResult(name, algo, episodes, successes / episodes, collisions / episodes,
                          steps, interventions, violations, timeouts)
