"""What the three methods of Fig. 2a share: the learner's state copied every so many
environment steps during training (`Snapshots`), scored afterwards on held-out task
episodes (`Point`), so every curve is measured alike at the same steps."""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from hprl.agents.baselines.task import Tracker


@dataclass(frozen=True)
class Point:
    """A method's greedy score after `steps` environment steps of training."""

    steps: int
    mean_return: float
    success_rate: float


class Snapshots(BaseCallback):
    """Copies of the policy's weights each time the model's step count passes a multiple
    of `every` (h-DQN's clock counts env steps: `hdqn.EnvStepClock`)."""

    def __init__(self, every: int) -> None:
        super().__init__()
        if every <= 0:
            raise ValueError(f"snapshot period must be positive, got {every}")
        self.every = every
        self.taken: list[tuple[int, dict[str, Any]]] = []

    def _on_step(self) -> bool:
        while self.model.num_timesteps >= (len(self.taken) + 1) * self.every:
            steps = (len(self.taken) + 1) * self.every
            self.taken.append((steps, copy.deepcopy(self.model.policy.state_dict())))
        return True


def curve(snapshots: Snapshots, load: Callable[[dict[str, Any]], object],
          play: Callable[[int], Tracker], seeds: Iterable[int]) -> list[Point]:
    """Each snapshot put into the learner (`load`) and scored on `seeds`."""
    seeds = tuple(seeds)
    points = []
    for steps, state in snapshots.taken:
        load(state)
        points.append(score(steps, play, seeds))
    return points


def score(steps: int, play: Callable[[int], Tracker], seeds: Iterable[int]) -> Point:
    """The mean return and success rate of `play`'s episodes, one per seed."""
    done = [play(seed) for seed in seeds]
    return Point(steps, float(np.mean([t.total for t in done])),
                 float(np.mean([t.success for t in done])))
