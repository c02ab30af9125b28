"""How far outside its connector a right turn runs: the shipped right_turn models (DQN and
DDPG) from their option env's starts (front bumper 0-2 m short of the line, 0-10 m/s: the
trigger box), on the town's map, the widest outward offset from the connector's centre
line of the ego's centre and of its outer front corner (beyond the half-width it has when
aligned with the lane).

Run: .venv/bin/python benchmarks/right_turn_swing.py [--episodes 200] [--first-seed 50000]

A right turn that starts fast and steers little at first runs wide of the connector's
9 m arc, and its heading lags the lane's, so its outer front corner reaches farther still.
The car on the approach beside the turn's end is a lane width (4 m) away, centre to
centre: `conflicts.RIGHT_TURN_SWING` is what the conflict matrix allows for the wide run.
"""

from __future__ import annotations

import argparse

import numpy as np

from hprl.agents.models import load_model
from hprl.agents.training import learner_env

BANDS = ((0.0, 4.0), (4.0, 7.0), (7.0, 10.0))  # m/s at the start: [low, high), the last closed


def swings(algo: str, episodes: int, first_seed: int) -> np.ndarray:
    """Per episode: (start speed, widest outward offset of the centre, of the outer front
    corner beyond the half-width), in m/s and m."""
    model = load_model("right_turn", algo)
    env = learner_env("right_turn", algo)
    rows = []
    for seed in range(first_seed, first_seed + episodes):
        obs, _ = env.reset(seed=seed)
        base = env.unwrapped
        ego, town = base.ego, base.road.town
        start, centre, corner, done = float(ego.speed), 0.0, 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
            if ego.lane_index not in town.by_connector:
                continue
            lane = base.road.network.get_lane(ego.lane_index)
            centre = max(centre, -float(lane.local_coordinates(ego.position)[1]))
            heading = np.array([np.cos(ego.heading), np.sin(ego.heading)])
            left = np.array([heading[1], -heading[0]])  # the outside of a right turn
            front = ego.position + heading * ego.LENGTH / 2 + left * ego.WIDTH / 2
            s, lateral = lane.local_coordinates(front)
            if 0.0 <= s <= lane.length:
                corner = max(corner, -float(lateral) - ego.WIDTH / 2)
        rows.append((start, centre, corner))
    env.close()
    return np.array(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--first-seed", type=int, default=50_000)
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    print("algo  start speed   episodes  centre outside (max, mean)  corner beyond (max)")
    for algo in ("dqn", "ddpg"):
        rows = swings(algo, args.episodes, args.first_seed)
        for low, high in BANDS:
            upper = rows[:, 0] <= high if (low, high) == BANDS[-1] else rows[:, 0] < high
            band = rows[(rows[:, 0] >= low) & upper]
            if len(band):
                print(f"{algo:<5} {low:4.0f}-{high:<4.0f} m/s {len(band):9d}  "
                      f"{band[:, 1].max():10.2f} m {band[:, 1].mean():6.2f} m  "
                      f"{band[:, 2].max():15.2f} m")


if __name__ == "__main__":
    main()
