"""Scenario events on the town: a control loss kicks and slips the ego and takes its
controls away for a while; an obstacle lies on a lane from the start or appears mid-run,
the ego's perception sees it and traffic stops behind it; bad descriptions are refused."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.vehicle.objects import Obstacle

from hprl.agents.control import Control
from hprl.agents.town.env import TownEnv
from hprl.agents.town.events import EventError, ObstacleAt, parse_events
from hprl.agents.town.perception import route_lead_gap
from hprl.agents.town.priority import own_light
from hprl.agents.town.traffic import TownRedLightRunner
from hprl.agents.town.world import TownTraffic
from hprl.agents.world import StopLine

THROTTLE = np.array([0.5, 0.0])


def _env(events: list[dict[str, object]]) -> TownEnv:
    env = TownEnv(config={"events": events, "route": ("S.s", "U.e"), "start_s": 5.0})
    env.reset(seed=0)
    return env


def test_control_loss_kicks_slips_and_takes_the_controls_away() -> None:
    env = _env([{"kind": "control_loss", "at": 1.0, "heading": 0.3, "slip": 0.8,
                 "lost": 1.0}])
    for _ in range(4):  # 0.8 s: nothing yet
        env.step(THROTTLE)
    heading, position = env.ego.heading, env.ego.position.copy()
    env.step(THROTTLE)  # passes 1.0 s
    assert env.ego.heading - heading == pytest.approx(0.3, abs=0.05)
    right = np.array([-np.sin(heading), np.cos(heading)])
    assert float(np.dot(env.ego.position - position, right)) == pytest.approx(0.8, abs=0.2)
    for _ in range(4):  # lost: the throttle is ignored, the ego coasts
        env.step(THROTTLE)
        assert env.ego.control == Control()
    env.step(THROTTLE)
    env.step(THROTTLE)
    assert env.ego.control.throttle == pytest.approx(0.5)  # back in control


@pytest.mark.parametrize("at", [0.0, 2.0])
def test_an_obstacle_lies_ahead_from_the_start_or_appears_mid_run(at: float) -> None:
    lane = ("S.s.src", "S.s.app", 0)  # the ego's feed lane, it starts 5 m in
    env = _env([{"kind": "obstacle", "lane": list(lane), "s": 45.0, "at": at}])
    def obstacles() -> int:
        return sum(not isinstance(o, StopLine) for o in env.road.objects)

    assert obstacles() == (1 if at == 0.0 else 0)
    gaps = []
    for _ in range(15):
        env.step(np.array([0.0, 0.0]))
        gaps.append(route_lead_gap(env.road, env.ego))
    assert max(gaps) > 150.0 if at else max(gaps) < 45.0  # none before it appears
    assert min(gaps) < 45.0 and obstacles() == 1  # then the ego's perception sees it


def test_traffic_stops_behind_an_obstacle() -> None:
    lane = ("L.a", "L.b", 0)
    env = _env([{"kind": "obstacle", "lane": list(lane), "s": 80.0}])
    road = env.road
    car = road.add(TownTraffic, road.planner.route(lane, road.town.exits["U.e"]), 10.0, 10.0,
                   target_speed=10.0)
    for _ in range(60):
        env.step(np.array([0.0, 0.0]))
    assert not car.crashed and car.speed < 0.5
    assert road.network.get_lane(lane).local_coordinates(car.position)[0] < 80.0 - car.LENGTH


@pytest.mark.parametrize(("event", "message"), [
    ({"kind": "flood"}, "kind must be one of"),
    ({"kind": "control_loss"}, "control_loss event:"),
    ({"kind": "control_loss", "at": 1.0, "spin": 2}, "unknown field(s) spin"),
    ({"kind": "obstacle", "lane": ["L.a", "L.b", 0], "s": 3.0, "at": -1.0}, "at must be"),
])
def test_bad_event_descriptions_are_refused(event: dict[str, object], message: str) -> None:
    with pytest.raises(EventError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse_events([event])


def test_events_as_values_pass_through() -> None:
    event = ObstacleAt(("L.a", "L.b", 0), 10.0)
    assert parse_events([event]) == [event]


def test_a_vehicle_meets_the_ego_at_its_junction_as_it_may_go() -> None:
    """`ego_within`: placed once the ego is that close to its line and its light is not
    red, `to_line` m short of its own line; a red runner does not stop there."""
    env = TownEnv(config={"events": [{"kind": "vehicle", "route": ["S.w", "U.e"],
                                      "junction": "S", "to_line": 30.0, "speed": 10.0,
                                      "runs_red": True, "ego_within": 20.0}],
                          "route": ("S.s", "S.n"), "start_s": 5.0, "signal_start": 0.0})
    env.reset(seed=0)
    assert len(env.road.vehicles) == 1  # not yet: the ego is far from its line
    while env.ego.to_stop_line() > 20.0 or own_light(env.road, env.ego) == "red":
        env.step(THROTTLE)
    env.step(THROTTLE)
    runner = next(v for v in env.road.vehicles if v is not env.ego)
    assert isinstance(runner, TownRedLightRunner) and runner.lane_index[0] == "S.w.app"
    assert 25.0 < runner.to_stop_line() <= 30.0
    assert own_light(env.road, runner) == "red"
    for _ in range(15):
        env.road.vehicles = [runner]  # the runner alone: it does not stop at its red
        env.step(np.array([0.0, 0.0]))
    assert runner.to_stop_line() < 0.0


def test_a_lead_brakes_and_an_obstacle_appears_ahead_of_the_ego() -> None:
    env = _env([{"kind": "lead_brakes", "gap": 12.0, "at": 1.0, "brake_to": 0.0,
                 "hold": 30.0, "speed": 8.0},
                {"kind": "obstacle_ahead", "ahead": 35.0, "at": 2.0}])
    leads = [v for v in env.road.vehicles if v is not env.ego]
    assert len(leads) == 1 and leads[0].speed == 8.0
    assert route_lead_gap(env.road, env.ego) == pytest.approx(12.0, abs=0.5)
    def obstacles() -> list[Obstacle]:
        return [o for o in env.road.objects if isinstance(o, Obstacle)
                and not isinstance(o, StopLine)]

    while not obstacles():
        env.step(np.array([0.0, 0.0]))
    (obstacle,) = obstacles()
    forward = [np.cos(env.ego.heading), np.sin(env.ego.heading)]
    ahead = float(np.dot(obstacle.position - env.ego.position, forward))
    assert 35.0 < ahead < 45.0  # centre to centre: 35 m past the ego's bumper, two halves
    for _ in range(10):  # 4 s: the lead has braked to a stop
        env.step(np.array([0.0, 0.0]))
    assert leads[0].speed < 0.5


def test_an_obstacle_that_appears_ahead_never_lands_on_a_car() -> None:
    """drive_straight's start may put a lead ahead of the ego; an obstacle appearing
    30-45 m ahead was placed on it (passing seeds 3 and 17: the car crashed into it and
    the wreck held the oncoming lane). Scenarios whose events place what the ego meets
    start without a car ahead of it on its lane."""
    from hprl.agents.campaign import start
    from hprl.agents.control import EMERGENCY_STOP
    from hprl.agents.scenarios import scenario

    for name, seed in (("passing", 3), ("passing", 17), ("obstacle_sudden", 3)):
        env, _, _ = start(scenario(name), seed)
        lane = env.road.network.get_lane(env.ego.lane_index)
        s_ego = lane.local_coordinates(env.ego.position)[0]
        assert not [v for v in env.road.vehicles if v.lane_index == env.ego.lane_index
                    and lane.local_coordinates(v.position)[0] > s_ego], (name, seed)
        for _ in range(15):  # 3 s: the obstacle is out
            env.step(EMERGENCY_STOP)
        assert not [v for v in env.road.vehicles if v.crashed], (name, seed)
