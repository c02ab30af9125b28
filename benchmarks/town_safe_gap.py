"""How often the town drive_straight agents drive closer to the lead than the spec's
SAFE_GAP_LON (property 2), the issue's bar: the gap stays at or above it in ≥ 99.5% of
the steps of normal driving.

Every policy step of each episode counts, the last one too: the step at which the gap
falls below SAFE_GAP_LON is the one where the program takes over (the option ends
there), so a short share means the agent's own driving, or a braking lead, brought the
car into the gap the shield guards.

    .venv/bin/python benchmarks/town_safe_gap.py [--episodes N] [--first-seed S]
"""

from __future__ import annotations

import argparse

from hprl.agents.catalog import ALGO_NAMES
from hprl.agents.models import load_model, model_path
from hprl.agents.rewards import spec_const
from hprl.agents.town.option_envs.drive_straight import TownDriveStraight
from hprl.agents.town.perception import route_lead_gap
from hprl.agents.training import learner_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--first-seed", type=int, default=1000)
    args = parser.parse_args()
    safe = spec_const("SAFE_GAP_LON")
    for algo in ALGO_NAMES:
        if not model_path("drive_straight", algo).is_file():
            print(f"drive_straight {algo}: no town model shipped")
            continue
        model = load_model("drive_straight", algo)
        env = learner_env("drive_straight", algo)
        raw = env.unwrapped
        assert isinstance(raw, TownDriveStraight)
        steps = close = handed_back = 0
        for i in range(args.episodes):
            obs, _ = env.reset(seed=args.first_seed + i)
            done = False
            while not done:
                action, _ = model.predict(obs, deterministic=True)
                obs, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
                steps += 1
                close += route_lead_gap(raw.road, raw.ego) < safe
            handed_back += bool(info["to_program"])
        share = 100 * (steps - close) / steps
        print(f"drive_straight {algo}: {steps} steps over {args.episodes} episodes, gap >= "
              f"{safe:g} m in {share:.2f}% ({close} steps below; {handed_back} hand-backs "
              f"to the program); bar >= 99.5%: {'met' if share >= 99.5 else 'not met'}")


if __name__ == "__main__":
    main()
