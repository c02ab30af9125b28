"""A shipped agent driving behind the shield: episodes with the spec's monitors watching.

The shield (`hprl.shield.ShieldWrapper`) sits on the raw manoeuvre env, below the
learner's wrappers, so the agent sees exactly the env it was trained on while every
action it takes passes the shield; the spec's own monitors step on each observation and
the control sent, so a violation would show whatever the shield claims.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from stable_baselines3.common.base_class import BaseAlgorithm

from hprl.ltl.spec import Spec
from hprl.monitors import SpecMonitor, Verdict
from hprl.shield import Shield
from hprl.shield.wrappers import ShieldWrapper

from .envs import SPECS, learner_view, make_env
from .perception import Perception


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


def run_shielded(model: BaseAlgorithm, name: str, algo: str, spec: Spec, shield: Shield,
                 episodes: int, first_seed: int = 0) -> ShieldedResult:
    """`episodes` deterministic episodes of a shipped agent behind `shield`."""
    torch.set_num_threads(1)
    raw = make_env(name)
    perceive = Perception(raw)
    guarded = ShieldWrapper(raw, shield, observe=perceive)
    env = learner_view(guarded, algo, SPECS[name][2])
    successes = collisions = steps = interventions = violations = 0
    for i in range(episodes):
        obs, info = env.reset(seed=first_seed + i)
        monitor = SpecMonitor(spec)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            seen = {k: v for k, v in perceive().items() if k in spec.observations}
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
    env.close()
    return ShieldedResult(name, algo, episodes, successes / episodes, collisions / episodes,
                          steps, interventions, violations)
