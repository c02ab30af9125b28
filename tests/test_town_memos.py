"""What the town's cars keep or work out once instead of asking highway-env again is what
highway-env answers, bit for bit: each car's direction and velocity (kept while heading
and speed stay the same), the route tracker's lane fit, and the vehicles by lane."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.vehicle.kinematics import Vehicle
from town_roads import traffic_road

from hprl.agents.town.tracking import fit
from hprl.agents.town.traffic import by_lane


def test_direction_and_velocity_are_highway_envs_and_follow_the_car() -> None:
    road = traffic_road(80, 0, 4)
    checked = 0
    for _ in range(30):
        for car in road.vehicles:
            for _ in range(2):  # asked again: from the memo
                assert car.direction.tobytes() == Vehicle.direction.fget(car).tobytes()
                assert car.velocity.tobytes() == Vehicle.velocity.fget(car).tobytes()
            checked += 1
        road.act()
        road.step(1 / 15)
        road.signals.update(1 / 15)
    assert checked > 2000
    car = road.vehicles[0]
    for change in ({"speed": car.speed + 1.0}, {"heading": car.heading + 0.5}):  # by hand
        assert car.velocity is car.velocity  # kept ...
        vars(car).update(change)  # ... then stale
        assert car.direction.tobytes() == Vehicle.direction.fget(car).tobytes()
        assert car.velocity.tobytes() == Vehicle.velocity.fget(car).tobytes()
    with pytest.raises(ValueError):
        car.direction[0] = 0.0  # nobody can change the kept array


def test_the_lane_fit_is_highway_envs_distance_with_heading() -> None:
    road = traffic_road(80, 30, 4)
    rng = np.random.default_rng(0)
    checked = 0
    for car in road.vehicles:
        _from, _to, _ = car.lane_index
        for index in [car.lane_index, *((_to, nxt, 0) for nxt in road.network.graph.get(_to, {}))]:
            lane = road.network.get_lane(index)
            for error in (0.0, *rng.uniform(-np.pi, np.pi, 6)):
                heading = car.heading + error
                on = abs(lane.local_angle(heading, lane.local_coordinates(car.position)[0]))
                expected = (lane.distance_with_heading(car.position, heading)
                            if on < np.pi / 2 else None)
                got = fit(lane, car.position, heading)
                assert (got is None) == (expected is None)
                if expected is not None:
                    assert np.float64(got).tobytes() == np.float64(expected).tobytes()
                checked += 1
    assert checked > 500


def test_vehicles_by_lane_in_road_order() -> None:
    road = traffic_road(80, 15, 4)
    lanes = by_lane(road)
    assert sum(map(len, lanes.values())) == len(road.vehicles)
    for index, cars in lanes.items():
        assert cars == [v for v in road.vehicles if v.lane_index == index]
