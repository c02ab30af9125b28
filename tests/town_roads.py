"""A town road with spawned traffic, stepped as the env steps it: what the traffic tests
run their fast paths and highway-env's own code on."""

from __future__ import annotations

import numpy as np

from hprl.agents.town.density import Spawner
from hprl.agents.town.world import TownRoad

FRAME = 1 / 15  # s, the env's simulation step


def traffic_road(vehicles: int, frames: int, seed: int, indexed: bool = True) -> TownRoad:
    """`vehicles` spawned cars on a road of `seed`, after `frames` frames."""
    road = TownRoad(np_random=np.random.default_rng(seed), indexed=indexed)
    road.spawner = Spawner(road, vehicles)
    road.spawner.populate()
    for _ in range(frames):
        road.act()
        road.step(FRAME)
        road.signals.update(FRAME)
    return road
