"""`idm.QuickIDM` is highway-env's IDM car without numpy's scalar clip: its clip is
`np.clip` bit for bit, and its steering and IDM acceleration are highway-env's for every
car of a dense town, also where the clips bind (standing, fast, far off the lane centre)."""

from __future__ import annotations

import math

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle

from hprl.agents.town.density import Spawner
from hprl.agents.town.idm import clip
from hprl.agents.town.world import TownRoad

#: speeds [m/s] and heading errors [rad] each car is also put at
SPEEDS = (0.0, 0.004, 2.0, 15.0, 60.0)
HEADING_ERRORS = (-2.0, -0.4, 0.0, 0.4, 2.0)


def _bits(x: float) -> bytes:
    return np.float64(x).tobytes()


def test_clip_is_numpys_bit_for_bit() -> None:
    values = [-0.0, 0.0, math.nan, math.inf, -math.inf, 1.0, -1.0,
              *np.random.default_rng(0).normal(scale=3.0, size=500)]
    bounds = [(-1, 1), (0, 20), (-math.pi / 4, math.pi / 4), (0.0, 0.0), (-0.0, 0.0),
              (0.0, -0.0), (1.0, -1.0), (-6.0, 6.0)]
    for low, high in bounds:
        for x in values:
            for value in (float(x), np.float64(x)):
                expected = np.clip(value, low, high)
                got = clip(value, low, high)
                assert type(got) is type(expected) and _bits(got) == _bits(expected)


def test_steering_and_acceleration_are_highway_envs() -> None:
    road = TownRoad(np_random=np.random.default_rng(2))
    road.spawner = Spawner(road, 80)
    road.spawner.populate()
    for _ in range(45):
        road.act()
        road.step(1 / 15)
        road.signals.update(1 / 15)
    checked = 0
    for car in road.vehicles:
        speed, heading = car.speed, car.heading
        front, _ = road.neighbour_vehicles(car, car.lane_index)
        for v in SPEEDS:
            for error in HEADING_ERRORS:
                car.speed, car.heading = v, heading + error
                for lane in {car.lane_index, car.target_lane_index}:
                    assert _bits(car.steering_control(lane)) == _bits(
                        ControlledVehicle.steering_control(car, lane))
                for leader in (front, None):
                    assert _bits(car.acceleration(car, leader)) == _bits(
                        IDMVehicle.acceleration(car, car, leader))
                checked += 1
        car.speed, car.heading = speed, heading
    assert checked > 1500
