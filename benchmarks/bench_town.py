"""Env steps per CPU-second on the town option envs: numpy paper observation vs
highway-env's Kinematics observation, same envs, seeds and actions, same run.

Run: .venv/bin/python benchmarks/bench_town.py [--steps N]   (bar: ratio >= 3x)
"""

from __future__ import annotations

import argparse

from bench_observation import KINEMATICS, steps_per_cpu_second

from hprl.agents.town.manoeuvres import TOWN_OPTIONS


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
