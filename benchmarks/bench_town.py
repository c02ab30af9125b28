"""Env steps per CPU-second on the town option envs: numpy paper observation vs
highway-env's Kinematics observation, same envs, seeds and actions, same run.

Run: .venv/bin/python benchmarks/bench_town.py [--steps N]   (bar: ratio >= 3x)
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from hprl.agents.town.learning import TOWN_OPTIONS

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
    print(f"{'town option env':<18} {'numpy obs':>10} {'Kinematics':>11} {'ratio':>6}"
          "   (steps/CPU-s)")
    worst = float("inf")
    for name, cls in TOWN_OPTIONS.items():
        fast = steps_per_cpu_second(lambda c=cls: c(), args.steps)
        slow = steps_per_cpu_second(lambda c=cls: c(config=KINEMATICS), args.steps)
        worst = min(worst, fast / slow)
        print(f"{name:<18} {fast:>10.0f} {slow:>11.0f} {fast / slow:>5.1f}x", flush=True)
    print(f"worst ratio {worst:.1f}x: bar (>= 3x) {'met' if worst >= 3 else 'MISSED'}")


if __name__ == "__main__":
    main()
