"""Untrained baselines on the town option envs: a uniformly random policy and the best
constant action swept over Table 1's ranges (success rate and mean return per option).

The issue's bar: each scores at least 40 points (success %) below the trained agent on every
manoeuvre. The best constant is chosen on its own block of seeds (`--select-seed`, by
default the block after the scored one) and scored on the scored seeds, as the trained
models were chosen on validation seeds and scored on held-out ones: the best of K × K
constants on the seeds it is scored on is biased upwards by that choice (its score there
is printed too, as "on its own seeds"). The trained columns evaluate each town model found
in `--models` (default the shipped `agents/models/<option>_<algo>.zip`) on the scored
seeds, and print its margin over the better baseline.
Run: .venv/bin/python benchmarks/bench_town_baselines.py [--episodes N] [--grid K]
     [--first-seed S] [--select-seed S]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hprl.agents.models import load_model
from hprl.agents.town.learning import TOWN_OPTIONS
from hprl.agents.town.option_envs.base import TownOptionEnv
from hprl.agents.training import evaluate

Policy = Callable[[np.random.Generator], np.ndarray]


def score(env: TownOptionEnv, policy: Policy, episodes: int, limit: int,
          first_seed: int) -> tuple[float, float]:
    """(success %, mean return) over episodes seeded first_seed, first_seed + 1, ..."""
    successes, returns = 0, []
    for seed in range(first_seed, first_seed + episodes):
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        total, info = 0.0, {}
        for _ in range(limit):
            _, reward, terminated, _, info = env.step(policy(rng))
            total += float(reward)
            if terminated:
                break
        successes += bool(info["success"])
        returns.append(total)
    return 100.0 * successes / episodes, float(np.mean(returns))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--grid", type=int, default=5, help="constants per action axis")
    parser.add_argument("--first-seed", type=int, default=1000,
                        help="seed of the first scored episode (the same for every policy)")
    parser.add_argument("--select-seed", type=int, default=None,
                        help="seed of the first episode the best constant is chosen on "
                             "(default: first seed + episodes, the block after the scored one)")
    parser.add_argument("--options", default=",".join(TOWN_OPTIONS),
                        help="comma-separated option envs (default: all)")
    parser.add_argument("--models", type=Path,
                        default=Path(__file__).resolve().parent.parent / "agents" / "models",
                        help="folder of <option>_<algo>.zip models")
    args = parser.parse_args()
    chosen = args.options.split(",")
    select_seed = (args.first_seed + args.episodes if args.select_seed is None
                   else args.select_seed)
    print(f"{'town option env':<18} {'random %':>9} {'return':>8} {'best const %':>13} "
          f"{'return':>8}  (throttle, steer) on its own seeds")
    for name, cls in ((n, TOWN_OPTIONS[n]) for n in chosen):
        env, limit = cls(), cls.TIME_LIMIT
        low, high = env.action_space.low, env.action_space.high  # type: ignore[attr-defined]
        random = score(env, lambda rng, lo=low, hi=high: rng.uniform(lo, hi), args.episodes,
                       limit, args.first_seed)
        own, best_action = (-1.0, 0.0), np.zeros(2, dtype=np.float32)
        for throttle in np.linspace(low[0], high[0], args.grid):
            for steer in np.linspace(low[1], high[1], args.grid):
                action = np.array([throttle, steer], dtype=np.float32)
                result = score(env, lambda _, a=action: a, args.episodes, limit, select_seed)
                if result > own:
                    own, best_action = result, action
        best = score(env, lambda _, a=best_action: a, args.episodes, limit, args.first_seed)
        trained = []
        for algo in ("dqn", "ddpg"):
            path = args.models / f"{name}_{algo}.zip"
            if path.is_file():
                result = evaluate(load_model(name, algo, path), name, algo,
                                  args.episodes, args.first_seed)
                rate = 100 * result.success_rate
                margin = rate - max(random[0], best[0])
                trained.append(f"{algo} {rate:.0f}% (margin {margin:+.0f}: "
                               f"{'met' if margin >= 40 else 'not met'})")
        print(f"{name:<18} {random[0]:>9.0f} {random[1]:>8.1f} {best[0]:>13.0f} "
              f"{best[1]:>8.1f}  ({best_action[0]:.2f}, {best_action[1]:.2f}) {own[0]:.0f}%  "
              f"{'; '.join(trained) or 'no trained model'}", flush=True)


if __name__ == "__main__":
    main()
