"""Town traffic over 170 s (two signal cycles): IDM cars on routes from every entry obey
the lights at S, do not collide (queues spill back across lane ends), and all leave the map
at their exits (no deadlock). Giving way is tested on its own in test_town_signals."""

from __future__ import annotations

import numpy as np

from hprl.agents.town.traffic import GiveWayTraffic
from hprl.agents.town.world import TownRoad, TownTraffic
from hprl.agents.world import StopLine


def test_mixed_traffic_obeys_lights_without_collisions_and_arrives() -> None:
    rng = np.random.default_rng(3)
    road = TownRoad(signal_start=5.0)
    town = road.town
    cars = []
    for entry in town.entries:
        for s in (5.0, 35.0):
            exit_ = str(rng.choice([e for e in town.exits if e != entry]))
            cars.append(road.add(GiveWayTraffic, road.planner.between(entry, exit_), s, 8.0,
                                 target_speed=9.0))
    lights = {light.lane_index: light for light in road.signals.lights}

    def front_past_stop_line(car: GiveWayTraffic) -> bool | None:
        """Whether the front bumper is past the stop line (None: not on a lit approach)."""
        if car.lane_index not in lights:
            return None
        lane = road.network.get_lane(car.lane_index)
        s = lane.local_coordinates(car.position)[0]
        return bool(s + car.LENGTH / 2 >= lane.length - StopLine.LENGTH)

    before = {id(car): front_past_stop_line(car) for car in cars}
    crossings = 0
    for _ in range(170 * 15):
        road.act()
        road.step(1 / 15)
        for car in road.vehicles:
            assert not car.crashed
            now = front_past_stop_line(car)
            if before.get(id(car)) is False and now:
                crossings += 1
                assert lights[car.lane_index].state(road.signals.time) != "red"
            before[id(car)] = now
        road.signals.update(1 / 15)
    assert crossings >= 4
    assert road.vehicles == []  # all reached their exits and left: no deadlock


def test_at_the_taper_the_car_behind_lets_the_one_ahead_in() -> None:
    """Two cars side by side on the link, the right one (its lane tapers into the left)
    a little behind: it follows the left one through the merge instead of driving into
    it, and the left one keeps its speed."""
    road = TownRoad()
    left, right = ("L.a", "L.b", 0), ("L.a", "L.b", 1)
    exit_ = road.town.exits["U.e"]
    ahead = road.add(TownTraffic, road.planner.route(left, exit_), 100.0, 9.0, target_speed=9.0)
    behind = road.add(TownTraffic, road.planner.route(right, exit_), 98.0, 9.0,
                      target_speed=9.0)
    merged = ("U.w.app", "U.w.stop", 0)
    for _ in range(12 * 15):
        road.act()
        road.step(1 / 15)
        assert not (ahead.crashed or behind.crashed)
        if behind.lane_index == merged:
            break
    assert behind.lane_index == merged
    # the link runs east: the one ahead is still ahead by more than a car, at its speed
    assert ahead.position[0] - behind.position[0] > ahead.LENGTH and ahead.speed > 8.5
