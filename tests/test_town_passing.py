"""Passing on U's two-way arm: where the pass returns, and the oncoming clearance the
lane change into the passing lane reads as `target_gap` (`town/passing.py`)."""

from __future__ import annotations

import numpy as np
import pytest
from benchmark_scripts import ROOT, load_benchmark
from highway_env.vehicle.objects import Obstacle

from hprl.agents import campaign
from hprl.agents.perception import CAP
from hprl.agents.town import events, passing
from hprl.agents.town.perception import clearance
from hprl.agents.town.traffic import GiveWayTraffic
from hprl.agents.town.world import TownEgo, TownRoad

OBSTACLE_S = 60.0  # m along the east arm


def scene(oncoming_s: float | None, speed: float = 8.0) -> tuple[TownRoad, TownEgo]:
    """The ego at rest on the east arm 15 m (bumper gap) behind a stopped car, and one
    oncoming car `oncoming_s` m along the arm (its s on the passing lane) at `speed`."""
    road = TownRoad()
    route = road.planner.between("U.s", "U.e")
    east = road.town.exits["U.e"]
    lane = road.network.get_lane(east)
    ego = road.add(TownEgo, route, OBSTACLE_S - 15.0 - TownEgo.LENGTH, 0.0,
                   leg=route.index(east))
    road.objects.append(Obstacle(road, lane.position(OBSTACLE_S, 0.0), 0.0))
    if oncoming_s is not None:
        west = road.planner.between("U.e", "U.s")
        first = road.network.get_lane(west[0])  # the feed lane, then the approach
        along = lane.length - oncoming_s  # from the arm's far end, westbound
        leg, s = (0, along) if along < first.length else (1, along - first.length)
        road.add(GiveWayTraffic, west, s, speed, leg=leg, target_speed=speed)
    return road, ego


def passing_lane(road: TownRoad) -> tuple[str, str, int]:
    return next(iter(road.town.passing))


def test_the_pass_returns_past_what_blocks_the_ego() -> None:
    road, ego = scene(None)
    base = road.town.passing[passing_lane(road)]
    back = passing.return_s(road, ego, base)
    assert back == pytest.approx(OBSTACLE_S + Obstacle.LENGTH / 2 + passing.RETURN_MARGIN
                                 + ego.LENGTH / 2)
    assert clearance(road, ego, passing_lane(road)) == CAP  # nothing oncoming


@pytest.mark.parametrize("speed", [0.0, 4.0, 7.0])
def test_the_clearance_stays_level_while_the_ego_keeps_the_planned_pace(speed: float) -> None:
    """A pass begun with clearance keeps it: with the ego on the planned pace (from rest,
    PASS_ACCEL up to PASS_SPEED) and the oncoming car at its speed, the reading does not
    change until the ego is back; stopped, the ego loses it at the car's speed."""
    road, ego = scene(190.0, speed)
    lane = passing_lane(road)
    base = road.network.get_lane(road.town.passing[lane])
    car = next(v for v in road.vehicles if v is not ego)
    start = clearance(road, ego, lane)
    assert 0.0 < start < CAP
    s0, car0 = base.local_coordinates(ego.position)[0], car.position.copy()
    back = passing.return_s(road, ego, road.town.passing[lane])
    for t in np.arange(0.2, 12.0, 0.2):
        v = min(passing.PASS_SPEED, passing.PASS_ACCEL * t)
        t_acc = passing.PASS_SPEED / passing.PASS_ACCEL
        s = (0.5 * passing.PASS_ACCEL * t * t if t <= t_acc else
             0.5 * passing.PASS_SPEED * t_acc + passing.PASS_SPEED * (t - t_acc))
        if s0 + s >= back:
            break
        ego.position, ego.speed = base.position(s0 + s, -2.0), v  # half-way out
        car.position = car0 + np.array([-speed * t, 0.0])
        assert clearance(road, ego, lane) == pytest.approx(start, abs=1e-6), t
    else:
        pytest.fail("the ego never reached the return point")
    ego.position, ego.speed = base.position(s0, 0.0), 0.0  # held: the car comes on
    car.position = car0 + np.array([-speed * 1.0, 0.0])
    assert clearance(road, ego, lane) == pytest.approx(max(start - speed * 1.0, 0.0))


@pytest.mark.parametrize("target", ["passing", "link"])
def test_the_triggers_reading_is_what_the_shield_reads_a_step_on(target: str) -> None:
    """The program triggers a lane change on `clearance(..., after=step)`: what the
    shield reads a policy step later, when the change first enters its observation,
    with the ego held at rest meanwhile and the other car holding its speed (passing
    seed 40016: without it a pass triggered 1.6 m above C_eps was held at once)."""
    step = 0.2
    if target == "passing":
        road, ego = scene(190.0, 8.0)
        lane = passing_lane(road)
    else:  # a car coming up from behind on the link's other lane
        road = TownRoad()
        route = road.planner.between("S.w", "U.e")
        ego = road.add(TownEgo, route, 60.0, 0.0, leg=route.index(("L.a", "L.b", 0)))
        road.add(GiveWayTraffic, road.planner.route(("L.a", "L.b", 1), route[-1]), 20.0,
                 12.0, target_speed=12.0)
        lane = ("L.a", "L.b", 1)
    car = next(v for v in road.vehicles if v is not ego)
    ahead = clearance(road, ego, lane, after=step)
    assert 0.0 < ahead < clearance(road, ego, lane) < CAP
    car.position = car.position + car.velocity * step
    assert clearance(road, ego, lane) == pytest.approx(ahead, abs=1e-6)


def test_the_clearance_shrinks_with_the_oncoming_car_nearer_or_faster() -> None:
    readings = {(s, v): clearance(*(lambda r, e: (r, e, passing_lane(r)))(*scene(s, v)))
                for s in (120.0, 160.0, 190.0) for v in (6.0, 9.0)}
    for v in (6.0, 9.0):
        assert readings[(120.0, v)] <= readings[(160.0, v)] <= readings[(190.0, v)]
    for s in (120.0, 160.0, 190.0):
        assert readings[(s, 9.0)] <= readings[(s, 6.0)]
    assert readings[(120.0, 9.0)] == 0.0  # 120 m is not enough at 9 m/s
    alongside = clearance(*(lambda r, e: (r, e, passing_lane(r)))(
        *scene(OBSTACLE_S - 15.0 - TownEgo.LENGTH)))
    assert alongside == 0.0


def test_oncoming_cars_that_speed_up_make_the_shield_hold_a_pass_begun_on_its_prediction(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """benchmarks/passing_holds.py, seed 40000: the pass begins on the prediction that
    the oncoming cars hold their speed; the scenario's cars do, and the pass goes on
    unheld; cars that speed up to the lane's limit (rule-abiding, outside the
    prediction) make the shield hold it once begun."""
    bench = load_benchmark("passing_holds", monkeypatch)
    setup = campaign.Setup(ROOT / "specs" / "driving.ltl", ROOT / "proofs", False)
    for seed in (40_000, 40_016):  # 40016: triggered one step's closing above C_eps
        held_speed = bench.episode(setup, "dqn", seed)
        assert held_speed.end == "goal" and held_speed.began is not None, seed
        assert not held_speed.held, seed
    # put back after the test: accelerating() replaces it for every later episode
    monkeypatch.setattr(events.Schedule, "_add_vehicle", events.Schedule._add_vehicle)
    bench.accelerating()
    speeding = bench.episode(setup, "dqn", 40_000)
    assert speeding.began is not None and speeding.held > 0
    near, far = bench.sight(6.5, 8.0)
    assert CAP > far > near > 0.0
