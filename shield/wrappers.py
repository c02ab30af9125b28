"""The shield around a gymnasium env: every action goes through `Shield.step`.

`ShieldWrapper` sits directly on the manoeuvre env (below any learner wrapper such as
discretisation or rescaling), so what it sees is the env's own action — `[throttle, steer]`
in physical units, or a `Control` — and what it sends is a `Control`, which the envs take
unrestricted (that is how the paper's emergency stop reaches the car). `observe` reads the
spec's observations from the env each step (e.g. `hprl.agents.TownPerception`); the shield's
decision goes into `info["shield"]`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from .control import Control
from .runtime import Shield


def as_control(action: Any) -> Control:
    """The env's action as a `Control`: a `Control` as it is, `[throttle, steer]` else."""
    if isinstance(action, Control):
        return action
    throttle, steer = np.asarray(action, dtype=np.float64).reshape(2)
    return Control(throttle=float(throttle), steer=float(steer))


class ShieldWrapper(gym.Wrapper[Any, Any, Any, Any]):
    """Filters actions through a shield and reports interventions in `info["shield"]`."""

    def __init__(self, env: gym.Env[Any, Any], shield: Shield,
                 observe: Callable[[], Mapping[str, object]],
                 to_control: Callable[[Any], Control] = as_control) -> None:
        super().__init__(env)
        self.shield = shield
        self.observe = observe
        self.to_control = to_control
        self.interventions = 0

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        self.shield.reset()
        self.interventions = 0
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        proposed = self.to_control(action)
        decision = self.shield.step(self.observe(), proposed)
        self.interventions += bool(decision.interventions)
        obs, reward, terminated, truncated, info = self.env.step(decision.control)
        info["shield"] = {"interventions": decision.interventions,
                          "proposed": proposed, "sent": decision.control}
        return obs, reward, terminated, truncated, info
