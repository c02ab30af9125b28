"""The town option envs by name and as learners see them: gymnasium ids
`hprl/town-<name>-v0` with the option's time limit, the learner's wrappers
(`spaces.learner_view`: the DQN grid includes Table 1's range ends), and the shield below
them when one is given.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym

from hprl.agents.catalog import check_name
from hprl.agents.spaces import learner_view
from hprl.agents.town.option_envs.base import TownOptionEnv
from hprl.agents.town.option_envs.crossing import (
    TownLeftTurn,
    TownRightTurn,
    TownStraightThrough,
)
from hprl.agents.town.option_envs.drive_straight import TownDriveStraight
from hprl.agents.town.option_envs.lane_change import TownChangeLeftLane, TownChangeRightLane

if TYPE_CHECKING:
    from hprl.shield.runtime import Shield

#: The option envs by agent name (`catalog.TOWN_NAMES`).
TOWN_OPTIONS: dict[str, type[TownOptionEnv]] = {cls.NAME: cls for cls in (
    TownDriveStraight, TownLeftTurn, TownRightTurn, TownChangeLeftLane, TownChangeRightLane,
    TownStraightThrough)}


def town_env_id(name: str) -> str:
    """Gymnasium id of a town option env, e.g. "hprl/town-drive_straight-v0"."""
    check_name(name)
    return f"hprl/town-{name}-v0"


for _name, _cls in TOWN_OPTIONS.items():
    if town_env_id(_name) not in gym.registry:
        gym.register(town_env_id(_name), entry_point=_cls, max_episode_steps=_cls.TIME_LIMIT)


def make_town_env(name: str, algo: str | None = None, config: dict[str, Any] | None = None,
                  shield: Shield | None = None) -> gym.Env[Any, Any]:
    """The town option env of agent `name` (`hprl.agents.make_env`).

    `algo=None` leaves the raw env (physical units, `[throttle, steer]` actions or a
    `Control`); `algo="dqn"`/`"ddpg"` adds the learner's wrappers, the ones the shipped
    models were trained behind. `config`: `TownEnv` settings (e.g. {"vehicles": 40}).
    With `shield`, every action passes `shield` (`hprl.shield.ShieldWrapper`, below the
    learner's wrappers, so the agent sees the env it was trained on) with the spec's
    signals read from the town (`TownEnv.spec_signals`); its decision is in
    `info["shield"]`."""
    env = gym.make(town_env_id(name), config=config or {})
    if shield is not None:
        from hprl.shield.wrappers import ShieldWrapper

        env = ShieldWrapper(env, shield, observe=cast(TownOptionEnv, env.unwrapped).spec_signals)
    return env if algo is None else learner_view(env, algo, TOWN_OPTIONS[name].DQN_BINS)
