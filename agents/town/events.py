"""Scenario events on the town, scheduled in world time: what the paper's Table 2 scenarios
do to the ego beyond traffic.

- `ControlLoss` (the control-loss scenario): at `at` s the ego's heading is kicked by
  `heading` rad and it slips `slip` m sideways (+: to its right), and for `lost` s its
  controls do nothing (it coasts, wheels straight).
- `ObstacleAt` (obstacle ahead, with and without prior action): a static obstacle, the size
  of a car, on lane `lane` at `s` m, on the road from `at` s (0: from the start, so the
  ego sees it from afar; later: it appears in the ego's path mid-run).
- `ObstacleAhead` (obstacle ahead without prior action): the same obstacle appearing at
  `at` s `ahead` m in front of the ego along its route, wherever the ego then is.
- `VehicleAt` (the junction scenarios, passing's oncoming cars): a car on route (entry,
  exit), `to_line` m short of its approach's stop line along its route at `speed`, that
  gives way by the town's rules or, with `runs_red`, runs its red; placed at `at` s, or
  once the ego is within `ego_within` m of its own stop line and its light is not red (so
  it meets the ego at the junction as the ego goes, wherever the ego started).
- `LeadBrakes` (lead vehicle sudden braking): a car `gap` m ahead of the ego on its route
  at `speed` (default the ego's) that brakes to `brake_to` × its speed at `at` s, for
  `hold` s.

A scenario describes them as data (`parse_events`: dicts with a "kind"), an env takes
them as `TownEnv(config={"events": [...]})`, and `Schedule` applies each once when the
world clock passes its time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from highway_env.road.road import LaneIndex
from highway_env.vehicle.objects import Obstacle

from hprl.agents.control import Control
from hprl.agents.town.perception import lanes_ahead
from hprl.agents.town.priority import own_light
from hprl.agents.town.routes import Route
from hprl.agents.town.traffic import BrakingTraffic, GiveWayTraffic, TownRedLightRunner
from hprl.agents.town.world import TownEgo, TownRoad, short_of_line


@dataclass(frozen=True)
class ControlLoss:
    at: float  # s, world time
    heading: float = 0.0  # rad added to the ego's heading (+: clockwise, to its right)
    slip: float = 0.0  # m the ego is moved sideways (+: to its right)
    lost: float = 0.0  # s its controls do nothing


@dataclass(frozen=True)
class ObstacleAt:
    lane: LaneIndex
    s: float  # m along the lane
    at: float = 0.0  # s, world time it appears


@dataclass(frozen=True)
class VehicleAt:
    route: tuple[str, str]  # (entry, exit) boundary points
    to_line: float  # m, front bumper short of its approach's stop line
    speed: float  # m/s
    runs_red: bool = False
    at: float = 0.0  # s, world time it appears (unless `ego_within` is given)
    ego_within: float | None = None  # m: appears once the ego is this close to its line
    junction: str | None = None  # on its approach to this junction (default: its first)


@dataclass(frozen=True)
class ObstacleAhead:
    ahead: float  # m from the ego's front bumper to the obstacle, along the ego's route
    at: float  # s, world time it appears


@dataclass(frozen=True)
class LeadBrakes:
    gap: float  # m, bumper gap ahead of the ego when placed
    at: float  # s, world time it brakes
    brake_to: float = 0.0  # × its speed
    hold: float = 6.0  # s it stays slow, then drives on
    speed: float | None = None  # m/s when placed; None: the ego's


Event = ControlLoss | ObstacleAt | ObstacleAhead | VehicleAt | LeadBrakes
#: s: the world clock adds 1/15 s a frame, so 15 frames make 0.9999999999999999 s
TIME_TOLERANCE = 1e-9
KINDS: dict[str, type[Event]] = {
    "control_loss": ControlLoss, "obstacle": ObstacleAt, "obstacle_ahead": ObstacleAhead,
    "vehicle": VehicleAt, "lead_brakes": LeadBrakes}


class EventError(ValueError):
    """A scenario event that cannot be built (unknown kind, missing or bad field)."""


def parse_events(items: Sequence[Mapping[str, Any] | Event]) -> list[Event]:
    """Events from their descriptions: {"kind": "control_loss", "at": 3.0, ...} or
    {"kind": "obstacle", "lane": ["L.a", "L.b", 0], "s": 80.0, "at": 0.0}."""
    events: list[Event] = []
    for item in items:
        if isinstance(item, ControlLoss | ObstacleAt | ObstacleAhead | VehicleAt | LeadBrakes):
            events.append(item)
            continue
        args = dict(item)
        kind = args.pop("kind", None)
        if kind not in KINDS:
            raise EventError(f"event {dict(item)}: kind must be one of {', '.join(KINDS)}")
        cls = KINDS[kind]
        names = {f.name for f in fields(cls)}
        if unknown := set(args) - names:
            raise EventError(f"{kind} event: unknown field(s) {', '.join(sorted(unknown))}; "
                             f"expected {', '.join(sorted(names))}")
        for key in ("lane", "route"):
            if key in args:
                args[key] = tuple(args[key])
        try:
            event = cls(**args)
        except TypeError as err:
            raise EventError(f"{kind} event: {err}") from None
        if event.at < 0 or not np.isfinite(event.at):
            raise EventError(f"{kind} event: at must be a time >= 0 s, not {event.at}")
        events.append(event)
    return events


class Schedule:
    """Applies events once when their time (or, for a `VehicleAt` with `ego_within`, the
    ego's approach) has come; a lead that brakes is placed at once."""

    def __init__(self, road: TownRoad, ego: TownEgo, events: Sequence[Event]) -> None:
        self.road, self.ego = road, ego
        self.pending = sorted(events, key=lambda e: e.at)
        self.lost_until = -np.inf
        for event in self.pending:  # bad lanes and routes fail now, not mid-run
            if isinstance(event, ObstacleAt):
                road.network.get_lane(event.lane)
            elif isinstance(event, VehicleAt):
                self._approach(event)
        if any(isinstance(e, ObstacleAhead | LeadBrakes) for e in self.pending):
            self._clear_ahead()  # what the ego meets is the scenario's, not a random lead
        for event in [e for e in self.pending if isinstance(e, LeadBrakes)]:
            self.pending.remove(event)
            self._add_braking_lead(event)
        self.apply()

    def _clear_ahead(self) -> None:
        """No vehicle ahead of the ego on its lane (an obstacle appearing ahead of the ego
        was placed on a lead drive_straight's start had put there: the two crashed)."""
        ego = self.ego
        lane = self.road.network.get_lane(ego.lane_index)
        s_ego = float(lane.local_coordinates(ego.position)[0])
        self.road.vehicles = [v for v in self.road.vehicles if v is ego
                              or v.lane_index != ego.lane_index
                              or float(lane.local_coordinates(v.position)[0]) < s_ego]

    def _due(self, event: Event, now: float) -> bool:
        """Its time has come; a vehicle that meets the ego waits until the ego is near
        its line and may go (its light not red), so it meets it at the junction."""
        if isinstance(event, VehicleAt) and event.ego_within is not None:
            return (self.ego.to_stop_line() <= event.ego_within
                    and own_light(self.road, self.ego) != "red")
        return event.at <= now

    def apply(self) -> None:
        """Apply every event that is due (call after each policy step)."""
        now = self.road.signals.time + TIME_TOLERANCE
        for event in [e for e in self.pending if self._due(e, now)]:
            self.pending.remove(event)
            if isinstance(event, ObstacleAt):
                lane = self.road.network.get_lane(event.lane)
                self.road.objects.append(Obstacle(self.road, lane.position(event.s, 0.0),
                                                  float(lane.heading_at(event.s))))
            elif isinstance(event, ObstacleAhead):
                self._add_obstacle_ahead(event)
            elif isinstance(event, VehicleAt):
                self._add_vehicle(event)
            elif isinstance(event, ControlLoss):
                self._lose_control(event)
        self.road.moved()

    def _approach(self, event: VehicleAt) -> tuple[Route, int]:
        """The vehicle's route and the leg of its approach to `event.junction`
        (`RouteError` / `EventError` when there is none)."""
        route, town = self.road.planner.between(*event.route), self.road.town
        for leg, lane in enumerate(route):
            junction = town.by_approach.get(lane)
            if junction is not None and event.junction in (None, junction.name):
                return route, leg
        raise EventError(f"vehicle event: route {' -> '.join(event.route)} has no approach "
                         f"to junction {event.junction}")

    def _add_vehicle(self, event: VehicleAt) -> None:
        """`to_line` m short of its approach's stop line along its route (on a lane before
        the approach if the approach is shorter; at the route's start if that is too)."""
        route, leg = self._approach(event)
        s = short_of_line(self.road.network.get_lane(route[leg]), event.to_line)
        while s < 0.0 and leg > 0:
            leg -= 1
            s += float(self.road.network.get_lane(route[leg]).length)
        cls = TownRedLightRunner if event.runs_red else GiveWayTraffic
        self.road.add(cls, route, max(s, 0.0), event.speed, leg=leg, target_speed=event.speed)

    def _add_obstacle_ahead(self, event: ObstacleAhead) -> None:
        """`ahead` m past the ego's front bumper along its route (none past its end)."""
        ego = self.ego
        lane = self.road.network.get_lane(ego.lane_index)
        s = float(lane.local_coordinates(ego.position)[0]) + (ego.LENGTH + Obstacle.LENGTH
                                                                ) / 2 + event.ahead
        for index in lanes_ahead(ego):
            lane = self.road.network.get_lane(index)
            if s < lane.length:
                self.road.objects.append(Obstacle(self.road, lane.position(s, 0.0),
                                                  float(lane.heading_at(s))))
                return
            s -= float(lane.length)

    def _add_braking_lead(self, event: LeadBrakes) -> None:
        """`gap` m ahead of the ego on its lane (none if the lane ends first), where the
        start cleared any car ahead of the ego: the scenario's lead is the one that
        brakes."""
        ego = self.ego
        lane = self.road.network.get_lane(ego.lane_index)
        s = float(lane.local_coordinates(ego.position)[0]) + event.gap + ego.LENGTH
        if s >= lane.length:
            return
        speed = float(ego.speed) if event.speed is None else event.speed
        self.road.add(BrakingTraffic, self.road.planner.route(ego.lane_index,
                                                              ego.route_plan[-1]),
                      s, speed, target_speed=speed, brake_at=event.at,
                      brake_to=event.brake_to * speed, release_at=event.at + event.hold)

    def _lose_control(self, event: ControlLoss) -> None:
        ego = self.ego
        right = np.array([-np.sin(ego.heading), np.cos(ego.heading)])  # y points south
        ego.position = ego.position + event.slip * right
        ego.heading = float(ego.heading + event.heading)
        self.lost_until = self.road.signals.time + event.lost
        if event.lost > 0:
            ego.control = Control()

    def lost(self) -> bool:
        """Whether the ego's controls do nothing now (what it is sent is ignored)."""
        return bool(self.road.signals.time + TIME_TOLERANCE < self.lost_until)
