"""`collisions.collision_pairs` skips only pairs highway-env's collision test finds apart:
in crowded scenes (cars at all headings and speeds, overlapping, side by side, solid and
non-solid obstacles) every pair that test finds touching or about to touch is kept, in
the road's order, and an indexed road's collision pass crashes, hits and pushes exactly
the vehicles highway-env's own `Road.step` does."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Obstacle, RoadObject

from hprl.agents.town.collisions import collision_pairs
from hprl.agents.town.world import TownRoad
from hprl.agents.world import StopLine

DT = 1 / 15
#: m, side of the square the scene's vehicles are dropped in (about 1 per 20 m²)
SIDE = 40.0
CARS = 80


def _scene(seed: int, indexed: bool) -> TownRoad:
    rng = np.random.default_rng(seed)
    road = TownRoad(np_random=np.random.default_rng(seed), indexed=indexed)
    road.vehicles = []  # the scene, not the town's traffic
    for _ in range(CARS):
        car = Vehicle(road, rng.uniform(0.0, SIDE, 2), float(rng.uniform(-np.pi, np.pi)),
                      float(rng.choice([0.0, 3.0, 15.0, 40.0])))
        car.act({"steering": float(rng.uniform(-0.3, 0.3)),
                 "acceleration": float(rng.uniform(-3, 3))})
        road.vehicles.append(car)
    for _ in range(6):
        cls = StopLine if rng.random() < 0.5 else Obstacle
        road.objects.append(cls(road, rng.uniform(0.0, SIDE, 2),
                                float(rng.uniform(-np.pi, np.pi))))
    return road


@pytest.mark.parametrize("seed", range(4))
def test_every_touching_pair_is_kept_in_road_order(seed: int) -> None:
    road = _scene(seed, True)
    kept = [(id(a), id(b)) for a, b in collision_pairs(road.vehicles, road.objects, DT)]
    touching = []
    for i, car in enumerate(road.vehicles):
        others: list[RoadObject] = [*road.vehicles[i + 1:], *road.objects]
        for other in others:
            intersecting, will_intersect, _ = car._is_colliding(other, DT)
            if intersecting or will_intersect:
                touching.append((id(car), id(other)))
    assert len(touching) > 20
    assert set(touching) <= set(kept)
    order = {pair: k for k, pair in enumerate(kept)}
    assert [order[pair] for pair in touching] == sorted(order[pair] for pair in touching)
    assert len(kept) < len(road.vehicles) * (len(road.vehicles) + len(road.objects)) / 20


@pytest.mark.parametrize("seed", range(4))
def test_crashes_hits_and_impacts_are_highway_envs(seed: int) -> None:
    indexed, stock = _scene(seed, True), _scene(seed, False)
    for _ in range(3):
        for road in (indexed, stock):
            road.step(DT)
    def state(road: TownRoad) -> np.ndarray:
        return np.array([[*v.position, v.heading, v.speed, v.crashed, v.hit,
                          *(v.impact if v.impact is not None else (np.nan, np.nan))]
                         for v in [*road.vehicles, *road.objects]])
    assert np.array_equal(state(indexed), state(stock), equal_nan=True)
    assert state(stock)[:, 4].sum() > 10  # crashed
