"""The town world: a highway-env `Road` on the town map with its signals, and vehicles
that follow routes (lane tracking by `tracking.track`, junction entry times recorded).
"""

from __future__ import annotations

from functools import cache
from typing import Any, TypeVar

import numpy as np
from highway_env.road.road import LaneIndex, Road
from highway_env.vehicle.kinematics import Vehicle

from hprl.agents.town.conflicts import Conflict, junction_conflicts
from hprl.agents.town.map import Town, build_town
from hprl.agents.town.routes import Planner, Route
from hprl.agents.town.signals import SignalPlan, plan_signals
from hprl.agents.town.tracking import track
from hprl.agents.world import EgoVehicle, SignalController, Traffic

_V = TypeVar("_V", bound="RouteFollowing")


class TownModel:
    """What never changes on the town: map, route planner, conflict matrices, signal plans.

    Computing it takes ~0.1 s, so envs share one (`town_model()`); nothing mutates it.
    """

    def __init__(self, town: Town) -> None:
        self.town = town
        self.planner = Planner(town)
        self.conflicts: dict[tuple[LaneIndex, LaneIndex], Conflict] = {}
        self.plans: dict[str, SignalPlan] = {}
        for name, junction in town.junctions.items():
            matrix = junction_conflicts(town, junction)
            self.conflicts.update(matrix)
            if junction.signalised:
                self.plans[name] = plan_signals(junction, matrix)


@cache
def town_model() -> TownModel:
    """The shared model of the town map."""
    return TownModel(build_town())


class TownRoad(Road):
    """A road on the town map with its own vehicles and signal controller.

    `signals.time` is the world clock (advanced by the env's `signals.update`).
    """

    vehicles: list[Vehicle]

    def __init__(self, model: TownModel | None = None,
                 np_random: np.random.Generator | None = None, signal_start: float = 0.0
                 ) -> None:
        self.model = model or town_model()
        self.town, self.planner = self.model.town, self.model.planner
        self.conflicts = self.model.conflicts
        super().__init__(network=self.town.network, np_random=np_random,
                         neighbour_vehicles_connected_lanes=True)
        self.signals = SignalController(self, [light for plan in self.model.plans.values()
                                               for light in plan.lights(signal_start)])

    def step(self, dt: float) -> None:
        """Step every vehicle; traffic at the end of its route leaves the map (the sinks
        have no successor, and cars driving on past a lane's end lose their leader)."""
        super().step(dt)
        self.vehicles = [v for v in self.vehicles
                         if not (isinstance(v, TownTraffic) and v.arrived())]

    def add(self, cls: type[_V], route: Route, s: float, speed: float, lat: float = 0.0,
            heading_error: float = 0.0, leg: int = 0, **kwargs: Any) -> _V:
        """Put a route-following vehicle on `route[leg]` at lane coordinates (s, lat)."""
        lane = self.network.get_lane(route[leg])
        vehicle = cls(self, lane.position(s, lat), float(lane.heading_at(s)) + heading_error,
                      speed, **kwargs)
        vehicle.follow(route, leg)
        self.vehicles.append(vehicle)
        return vehicle


class RouteFollowing(Vehicle):
    """A vehicle on a route: tracked lane, route progress and junction entry times."""

    road: TownRoad
    route_plan: Route
    leg: int

    def follow(self, route: Route, leg: int = 0) -> None:
        """Start following `route` from `route[leg]` (where the vehicle is)."""
        self.route_plan, self.leg = tuple(route), leg
        #: junction name -> world time [s] the vehicle first entered its box
        self.entered: dict[str, float] = {}
        self.lane_index = route[leg]
        self.lane = self.road.network.get_lane(self.lane_index)

    def arrived(self) -> bool:
        """On the route's last lane, within a car length of its end."""
        if self.lane_index != self.route_plan[-1]:
            return False
        s = self.lane.local_coordinates(self.position)[0]
        return bool(s >= self.lane.length - self.LENGTH)

    def on_state_update(self) -> None:
        self.lane_index, self.leg = track(self.road.network, self.route_plan, self.leg,
                                          self.lane_index, self.position, self.heading)
        self.lane = self.road.network.get_lane(self.lane_index)
        inside = self.road.town.by_connector.get(self.lane_index)
        if inside is not None:
            self.entered.setdefault(inside[0].name, self.road.signals.time)


class TownEgo(RouteFollowing, EgoVehicle):
    """The agent's `Control`-driven car on a route."""


class TownTraffic(RouteFollowing, Traffic):
    """IDM traffic on a route (steers along the route's lanes, segment by segment). In the
    link's taper highway-env's leader search goes by position, so a car follows the one
    ahead on the lane it merges with (tests/test_town_traffic.py)."""

    def follow(self, route: Route, leg: int = 0) -> None:
        super().follow(route, leg)
        self.target_lane_index = route[leg]
        # highway-env's ControlledVehicle consumes one lane per road segment.
        segments: dict[tuple[str, str], LaneIndex] = {}
        for lane in route[leg:]:
            segments[lane[:2]] = lane
        self.route = list(segments.values())
