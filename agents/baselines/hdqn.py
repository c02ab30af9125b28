"""The hierarchical DQN of Fig. 2a: a learned meta-controller (an SB3 DQN) choosing, at
each option boundary, which option runs next, where the program P would decide by rule
(the paper: h-DQN "learns to choose between the straight DQN and the Right Turn DQN").

Its meta-actions are the task's two options, run by their trained policies until the
option's own end (its sub-goal, `TownOptionEnv.goal_reached`; drive_straight's
hand-back, `program_takes_over`; its time limit) or the task's, and a hold (ours: our
drive_straight cannot brake, the program holds it at a red; the meta-controller must
learn to). The env steps counted are the low-level steps its options ran
(`EnvStepClock`), so its curve is on the same axis as the flat DQN's.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

from hprl.agents.baselines.curves import Snapshots
from hprl.agents.baselines.task import IntersectionTask, Tracker
from hprl.agents.control import EMERGENCY_STOP
from hprl.agents.program.driver import Policy, as_control
from hprl.agents.training import hyperparams

HOLD = "hold"
#: the meta-controller's choices: the task's options, then the hold
META_ACTIONS = ("drive_straight", "left_turn", HOLD)
HOLD_STEPS = 5  # policy steps a hold lasts (ours: 1 s at 5 Hz)


class MetaEnv(gym.Env[np.ndarray, np.int64]):
    """The task seen by the meta-controller: the task's observation at each option
    boundary; a step runs the chosen option to its end, its reward the task's over the
    option's steps, `info["env_steps"]` how many (`env_steps`: all so far)."""

    def __init__(self, policies: Mapping[str, Policy]) -> None:
        self.task = IntersectionTask()
        self.policies = policies
        self.action_space = spaces.Discrete(len(META_ACTIONS))
        self.observation_space = self.task.observation_space
        self.env_steps = 0  # low-level steps run since construction, all episodes

    @property
    def tracker(self) -> Tracker:
        return self.task.tracker

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        return self.task.reset(seed=seed, options=options)

    def step(self, action: np.int64) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        name = META_ACTIONS[int(action)]
        if name != HOLD:
            try:
                obs = self.task.hand_to(name)
            except StopIteration:  # a turn with its junction behind: nothing to run
                name = HOLD
        total, steps = 0.0, 0
        while True:
            env = self.task.world
            control = (EMERGENCY_STOP if name == HOLD
                       else as_control(self.policies[name](env, obs)))
            reward, terminated, truncated = self.task.advance(control)
            total, steps = total + reward, steps + 1
            if terminated or truncated or self._option_ends(name, steps):
                break
            obs = env.observation_type.observe()
        self.env_steps += steps
        return (self.task.observe(), total, terminated, truncated,
                {**self.task.info(), "env_steps": steps})

    def _option_ends(self, name: str, steps: int) -> bool:
        """The option's end: its sub-goal, drive_straight's hand-back, its time limit."""
        env = self.task.world
        if name == HOLD:
            return steps >= HOLD_STEPS
        return bool(env.goal_reached() or steps >= env.TIME_LIMIT
                    or (env.sets.to_program is not None and env.program_takes_over()))


class EnvStepClock(BaseCallback):
    """SB3 counts a meta-step as one step; this makes its count (the budget, ε's
    schedule, learning starts, the snapshots) the env steps the options ran."""

    def _on_step(self) -> bool:
        infos = self.locals["infos"]
        self.model.num_timesteps += sum(int(i["env_steps"]) for i in infos) - len(infos)
        return True


def train_hdqn(policies: Mapping[str, Policy], budget: int, seed: int, every: int,
               overrides: Mapping[str, float] | None = None) -> tuple[DQN, Snapshots]:
    """A meta-controller over `policies` trained `budget` env steps from `seed`, with the
    options' hyper-parameters (`dqn_config`) or `overrides` of them
    (`training.hyperparams`); its weights every `every` env steps."""
    model = DQN("MlpPolicy", MetaEnv(policies), seed=seed, verbose=0,
                **hyperparams("dqn", overrides))
    snapshots = Snapshots(every)
    model.learn(total_timesteps=budget, callback=CallbackList([EnvStepClock(), snapshots]))
    return model, snapshots
