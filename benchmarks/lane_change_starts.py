"""Success by kind of start on the lane-change envs: a constant action against the shipped
DQN and DDPG, on the same seeds.

A start is loose (a lead 15-40 m ahead), or tight and then queued (the ego at rest behind
the stopped lead, QUEUED_GAP) or moving (TIGHT_GAP), each with or without the pair of
cars in the target lane. Which kinds a constant steer solves says what the envs ask of a
policy that a constant cannot give (docs/performance.md, "Agents").
Run: .venv/bin/python benchmarks/lane_change_starts.py [--episodes N] [--first-seed S]
     [--throttle T] [--steer S]
"""

from __future__ import annotations

import argparse
from collections import Counter
from typing import Any

import numpy as np

from hprl.agents.models import load_model
from hprl.agents.town.learning import make_town_env
from hprl.agents.town.option_envs.lane_change import _TownLaneChange

KINDS = ("loose", "queued, pair", "queued, none", "moving, pair", "moving, none")


def kind(env: _TownLaneChange) -> str:
    """The kind of the start `env` was just reset to."""
    if not env.tight:
        return "loose"
    pair = "pair" if len(env.road.vehicles) > 2 else "none"  # the ego, the lead, a pair
    return f"{'queued' if env.queued else 'moving'}, {pair}"


def run(name: str, algo: str | None, action: np.ndarray, episodes: int,
        first_seed: int) -> dict[str, Counter[str]]:
    """Per kind: episodes, successes, collisions, of the model `algo` (None: `action`)."""
    model = None if algo is None else load_model(name, algo)
    env: Any = make_town_env(name, algo)
    tally: dict[str, Counter[str]] = {k: Counter() for k in KINDS}
    for seed in range(first_seed, first_seed + episodes):
        obs, info = env.reset(seed=seed)
        counts = tally[kind(env.unwrapped)]
        done = False
        while not done:
            act = action if model is None else model.predict(obs, deterministic=True)[0]
            obs, _, terminated, truncated, info = env.step(act)
            done = terminated or truncated
        counts["n"] += 1
        counts["success"] += bool(info["success"])
        counts["crash"] += bool(info["crashed"])
    env.close()
    return tally


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=400)
    parser.add_argument("--first-seed", type=int, default=777001)
    parser.add_argument("--throttle", type=float, default=0.45)
    parser.add_argument("--steer", type=float, default=0.15,
                        help="magnitude; towards the target lane")
    args = parser.parse_args()
    for name, side in (("change_left_lane", -1.0), ("change_right_lane", 1.0)):
        action = np.array([args.throttle, side * args.steer], dtype=np.float32)
        print(f"{name}, {args.episodes} episodes from {args.first_seed}: success % "
              "(collisions) per kind of start")
        print(f"  {'policy':<16}" + "".join(f"{k:>16}" for k in KINDS))
        for label, algo in ((f"({action[0]:.2f}, {action[1]:.2f})", None), ("dqn", "dqn"),
                            ("ddpg", "ddpg")):
            tally = run(name, algo, action, args.episodes, args.first_seed)
            cells = [f"{100 * c['success'] / c['n']:.0f} ({c['crash']}/{c['n']})" if c["n"]
                     else "-" for c in (tally[k] for k in KINDS)]
            print(f"  {label:<16}" + "".join(f"{cell:>16}" for cell in cells), flush=True)


if __name__ == "__main__":
    main()
