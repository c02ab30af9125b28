"""Env steps per CPU-second: numpy paper observation vs highway-env's Kinematics observation.

Same manoeuvre env, same seeds, same action sequence; only the observation differs.
Run: .venv/bin/python benchmarks/bench_observation.py [--steps N]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from hprl.agents.catalog import NAMES
from hprl.agents.envs import make_env

KINEMATICS: dict[str, Any] = {"observation": {"type": "Kinematics"}}


def steps_per_cpu_second(make: Callable[[], gym.Env[Any, Any]], steps: int) -> float:
    """Median over 3 repeats of env steps per process CPU-second (random actions)."""
    rates = []
    for repeat in range(3):
        env = make()
        rng = np.random.default_rng(repeat)
        env.reset(seed=repeat)
        low, high = env.action_space.low, env.action_space.high  # type: ignore[attr-defined]
        actions = rng.uniform(low, high, size=(steps, len(low)))
        episode = repeat
        start = time.process_time()
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                episode += 3
                env.reset(seed=episode)
        rates.append(steps / (time.process_time() - start))
        env.close()
    return float(np.median(rates))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=1000, help="steps per measurement")
    args = parser.parse_args()
    print(f"{'env':<18} {'numpy obs':>10} {'Kinematics':>11} {'ratio':>6}   (steps/CPU-s)")
    for name in NAMES:
        fast = steps_per_cpu_second(lambda n=name: make_env(n), args.steps)
        slow = steps_per_cpu_second(lambda n=name: make_env(n, config=KINEMATICS), args.steps)
        print(f"{name:<18} {fast:>10.0f} {slow:>11.0f} {fast / slow:>5.1f}x", flush=True)


if __name__ == "__main__":
    main()
