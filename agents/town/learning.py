"""The town option envs as learners see them: gymnasium ids `hprl/town-<name>-v0` with the
manoeuvre's time limit, and the learner's wrappers, where the DQN grid includes Table 1's
range ends (`envs.GridAction`; the scene envs keep bin centres for the shipped models).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from hprl.agents.envs import SPECS, GridAction, check_name, learner_view
from hprl.agents.town.manoeuvres import TOWN_OPTIONS


def town_env_id(name: str) -> str:
    """Gymnasium id of a town option env, e.g. "hprl/town-drive_straight-v0"."""
    check_name(name, "town")
    return f"hprl/town-{name}-v0"


for _name, _cls in TOWN_OPTIONS.items():
    if town_env_id(_name) not in gym.registry:
        gym.register(town_env_id(_name), entry_point=_cls, max_episode_steps=_cls.TIME_LIMIT)


def make_town_env(name: str, algo: str | None = None,
                  config: dict[str, Any] | None = None) -> gym.Env[Any, Any]:
    """A town option env (raw with `algo=None`, else in the learner's wrappers)."""
    env = gym.make(town_env_id(name), config=config or {})
    bins = TOWN_OPTIONS[name].DQN_BINS or SPECS[name][2]
    return env if algo is None else learner_view(env, algo, bins, GridAction)
