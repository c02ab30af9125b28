"""Hand-built road states for the agents tests."""

from __future__ import annotations

from hprl.agents.envs import ManoeuvreEnv, make_env


def scene(name: str, seed: int = 0) -> ManoeuvreEnv:
    """A reset manoeuvre env with every other vehicle removed: tests place actors by hand."""
    env = make_env(name).unwrapped
    assert isinstance(env, ManoeuvreEnv)
    env.reset(seed=seed)
    env.road.vehicles = [env.ego]
    return env
