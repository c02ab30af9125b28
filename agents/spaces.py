"""How an agent acts on the world and sees it: the env's action type (`[throttle, steer]`
inside the manoeuvre's Table 1 range, or a full `Control` from the shield), its observation
type (the manoeuvre's feature tuple, clipped to its bounds), and the learner's wrappers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import DiscretizeAction, RescaleAction, RescaleObservation
from highway_env.envs.common.action import ActionType
from highway_env.envs.common.observation import ObservationType

from hprl.agents.control import Control
from hprl.agents.world import EgoVehicle

if TYPE_CHECKING:
    from hprl.agents.town.env import TownEnv


class ControlAction(ActionType):
    """`[throttle, steer]` within the manoeuvre's restricted range; brake is the shield's."""

    def __init__(self, env: TownEnv, **kwargs: Any) -> None:
        super().__init__(env)
        self.low = np.array([env.THROTTLE[0], env.STEER[0]], dtype=np.float32)
        self.high = np.array([env.THROTTLE[1], env.STEER[1]], dtype=np.float32)

    def space(self) -> spaces.Box:
        return spaces.Box(self.low, self.high, dtype=np.float32)

    @property
    def vehicle_class(self) -> type[EgoVehicle]:
        return EgoVehicle

    def act(self, action: np.ndarray | Control) -> None:
        """Hold the command on the ego; a `Control` passes unrestricted (shield override)."""
        if not isinstance(action, Control):
            throttle, steer = np.clip(np.asarray(action, dtype=np.float64), self.low, self.high)
            action = Control(throttle=float(throttle), steer=float(steer))
        cast(EgoVehicle, self.controlled_vehicle).control = action


class PaperObservation(ObservationType):
    """The paper's feature tuple of the manoeuvre (`features()`), clipped to `OBS_BOUNDS`,
    computed with numpy (not highway-env's pandas `KinematicObservation`)."""

    def __init__(self, env: TownEnv, **kwargs: Any) -> None:
        super().__init__(env)
        self.town_env = env

    def space(self) -> spaces.Box:
        low, high = self.town_env.OBS_BOUNDS
        return spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)

    def observe(self) -> np.ndarray:
        low, high = self.town_env.OBS_BOUNDS
        obs: np.ndarray = np.clip(self.town_env.features(), low, high).astype(np.float32)
        return obs


class GridAction(DiscretizeAction):
    """`DiscretizeAction` on an evenly spaced grid that includes the range ends (Table 1's
    ends are actions), instead of bin centres, which never reach them."""

    def __init__(self, env: gym.Env[Any, Any], bins: tuple[int, ...]) -> None:
        super().__init__(env, bins)
        self.bin_centers = [np.linspace(lo, hi, n)
                            for lo, hi, n in zip(self.low, self.high, self.bins, strict=True)]


def learner_view(env: gym.Env[Any, Any], algo: str, bins: tuple[int, int]) -> gym.Env[Any, Any]:
    """The learner's wrappers: observation rescaled to [-1, 1], then the action either
    discretised on a `bins` grid (`algo="dqn"`, `GridAction`) or rescaled to [-1, 1]²
    (`algo="ddpg"`)."""
    if algo not in ("dqn", "ddpg"):
        raise ValueError(f"unknown algo {algo!r}; expected 'dqn' or 'ddpg'")
    unit = np.ones(env.observation_space.shape or (), dtype=np.float32)
    env = RescaleObservation(env, -unit, unit)
    if algo == "dqn":
        return GridAction(env, bins=bins)
    return RescaleAction(env, -np.ones(2, np.float32), np.ones(2, np.float32))
