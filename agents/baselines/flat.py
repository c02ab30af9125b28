"""The flat DQN of Fig. 2a: one SB3 DQN over the whole task (`task.IntersectionTask`),
with the options' hyper-parameters (`dqn_config`) or its own tuned ones
(`benchmarks/tune_baselines.py`), learning what the program knows by rule too (stop for
red, go on green)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
from stable_baselines3 import DQN

from hprl.agents.baselines.curves import Snapshots
from hprl.agents.baselines.task import IntersectionTask, Tracker
from hprl.agents.training import hyperparams

if TYPE_CHECKING:
    from hprl.agents.baselines.hdqn import MetaEnv


def train_flat(budget: int, seed: int, every: int,
               overrides: Mapping[str, float] | None = None) -> tuple[DQN, Snapshots]:
    """A flat DQN trained `budget` env steps from `seed`, its weights every `every`;
    `overrides`: hyper-parameters in place of `dqn_config`'s (`training.hyperparams`)."""
    model = DQN("MlpPolicy", IntersectionTask(), seed=seed, verbose=0,
                **hyperparams("dqn", overrides))
    snapshots = Snapshots(every)
    model.learn(total_timesteps=budget, callback=snapshots)
    return model, snapshots


def play(model: DQN, env: IntersectionTask | MetaEnv, seed: int) -> Tracker:
    """One greedy task episode of `model` on `env` (or `hdqn.MetaEnv`): its tracker."""
    obs, _ = env.reset(seed=seed)
    done = False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(np.int64(action))
        done = terminated or truncated
    return env.tracker
