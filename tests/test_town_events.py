"""Scenario events on the town: a control loss kicks and slips the ego and takes its
controls away for a while; an obstacle lies on a lane from the start or appears mid-run,
the ego's perception sees it and traffic stops behind it; bad descriptions are refused."""

from __future__ import annotations

import numpy as np
import pytest

from hprl.agents.control import Control
from hprl.agents.town.env import TownEnv
from hprl.agents.town.events import EventError, ObstacleAt, parse_events
from hprl.agents.town.perception import route_lead_gap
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
