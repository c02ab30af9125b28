"""Driving-world pieces highway-env lacks: a physically limited ego car, pinned IDM traffic,
traffic lights with a signal controller, and a red-light runner.

A light works through highway-env's own leader search: `Road.neighbour_vehicles` treats any
non-`Landmark` object on a lane as a stopped leader, so a non-solid `StopLine` obstacle that
sits on the lane while the light is not green makes IDM cars stop at it, and a car that
drives through it is not crashed (docs/agents.md, NOTES "highway-env 1.12.1").
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import LaneIndex, Road
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Obstacle

from hprl.agents.control import Control

LightState = Literal["green", "yellow", "red"]

#: IDM constants as highway-env 1.12.1 ships them. `IntersectionEnv` reset overwrites them on
#: `IDMVehicle` itself (10→7, 3→6, −5→−3), so our traffic pins them on a subclass.
IDM_DEFAULTS: dict[str, float] = {
    "DISTANCE_WANTED": 10.0,
    "COMFORT_ACC_MAX": 3.0,
    "COMFORT_ACC_MIN": -5.0,
}


@contextmanager
def preserved_idm_constants() -> Iterator[dict[str, float]]:
    """Snapshot `IDMVehicle`'s mutable class constants and restore them on exit.

    Wrap any highway-env code known to mutate them (e.g. `IntersectionEnv.reset`) so the
    rest of the process sees the values it had before.
    """
    snapshot = {name: float(getattr(IDMVehicle, name)) for name in IDM_DEFAULTS}
    try:
        yield snapshot
    finally:
        for name, value in snapshot.items():
            setattr(IDMVehicle, name, value)


def nearby_lane_index(vehicle: Vehicle) -> LaneIndex:
    """Closest lane among the vehicle's current road segment and its successors.

    Same rule as `RoadNetwork.get_closest_lane_index` (distance plus heading error), but over
    a handful of lanes instead of the whole network: the whole-network search is most of a
    step at an intersection, and it can snap a car onto a crossing lane.
    """
    graph = vehicle.road.network.graph
    if vehicle.lane_index is None:
        return vehicle.road.network.get_closest_lane_index(vehicle.position, vehicle.heading)
    _from, _to, _ = vehicle.lane_index
    candidates = [(_from, _to, i) for i in range(len(graph[_from][_to]))]
    candidates += [(_to, nxt, i) for nxt, lanes in graph.get(_to, {}).items()
                   for i in range(len(lanes))]
    return min(candidates, key=lambda index: vehicle.road.network.get_lane(index)
               .distance_with_heading(vehicle.position, vehicle.heading))


class _LocalLaneTracking(Vehicle):
    """Updates `lane_index` with `nearby_lane_index` after each integration step."""

    def on_state_update(self) -> None:
        if self.road:
            self.lane_index = nearby_lane_index(self)
            self.lane = self.road.network.get_lane(self.lane_index)


class _NoReverse(Vehicle):
    """Speed never goes negative (no reverse gear): braking stops the car, it does not back
    it up (highway-env lets speed fall to -40 m/s; IDM queues crept backwards into the car
    behind)."""

    speed: float

    def step(self, dt: float) -> None:
        super().step(dt)
        self.speed = max(self.speed, 0.0)


class EgoVehicle(_NoReverse, _LocalLaneTracking):
    """The agent's car: a bicycle model driven by a `Control`, re-evaluated every sim frame."""

    def __init__(self, road: Road, position: Sequence[float], heading: float = 0.0,
                 speed: float = 0.0) -> None:
        super().__init__(road, position, heading, speed)
        self.control = Control()

    def act(self, action: dict[str, float] | str | None = None) -> None:
        """Turn the held `Control` into highway-env's (acceleration, steering) each frame."""
        super().act({"acceleration": self.control.acceleration(self.speed),
                     "steering": self.control.steering_angle})


class Traffic(_NoReverse, _LocalLaneTracking, IDMVehicle):
    """IDM traffic with the library's default constants pinned, immune to global mutation,
    and no reverse gear."""

    DISTANCE_WANTED = IDM_DEFAULTS["DISTANCE_WANTED"]
    COMFORT_ACC_MAX = IDM_DEFAULTS["COMFORT_ACC_MAX"]
    COMFORT_ACC_MIN = IDM_DEFAULTS["COMFORT_ACC_MIN"]

    def __init__(self, road: Road, position: Sequence[float], heading: float = 0.0,
                 speed: float = 0.0, **kwargs: Any) -> None:
        kwargs.setdefault("enable_lane_change", False)
        super().__init__(road, position, heading, speed, **kwargs)


class StopLine(Obstacle):
    """A thin non-solid obstacle across a lane at a light's stop line."""

    LENGTH = 0.5
    WIDTH = AbstractLane.DEFAULT_WIDTH

    def __init__(self, road: Road, position: Sequence[float], heading: float = 0.0) -> None:
        super().__init__(road, position, heading)
        self.solid = False

    @classmethod
    def at_end_of(cls, road: Road, lane_index: LaneIndex) -> StopLine:
        """The line across the end of `lane_index`, where a light's or a give-way stop is."""
        lane = road.network.get_lane(lane_index)
        s = float(lane.length) - cls.LENGTH
        return cls(road, lane.position(s, 0.0), float(lane.heading_at(s)))


class RedLightRunner(Traffic):
    """IDM traffic that does not see stop lines, so it drives through red lights."""

    def act(self, action: dict[str, float] | str | None = None) -> None:
        objects = self.road.objects
        self.road.objects = [o for o in objects if not isinstance(o, StopLine)]
        try:
            super().act(action)
        finally:
            self.road.objects = objects


@dataclass(frozen=True)
class Phase:
    """Durations [s] of one light's cycle, starting at green."""

    green: float = 20.0
    yellow: float = 3.0
    red: float = 20.0

    def __post_init__(self) -> None:
        if min(self.green, self.yellow, self.red) < 0 or self.cycle <= 0:
            raise ValueError(f"phase durations must be non-negative with a positive cycle: {self}")

    @property
    def cycle(self) -> float:
        return self.green + self.yellow + self.red

    def state_at(self, t: float) -> LightState:
        """Light state `t` seconds after the cycle started."""
        t = t % self.cycle
        if t < self.green:
            return "green"
        return "yellow" if t < self.green + self.yellow else "red"


@dataclass
class TrafficLight:
    """A light controlling the end of one lane (its stop line)."""

    lane_index: LaneIndex
    phase: Phase
    offset: float = 0.0  # s into the cycle at time 0
    stop_line: StopLine | None = field(default=None, repr=False)

    def state(self, t: float) -> LightState:
        return self.phase.state_at(t + self.offset)

    def stop_s(self, road: Road) -> float:
        """Longitudinal coordinate of the stop line on its lane [m]."""
        return float(road.network.get_lane(self.lane_index).length) - StopLine.LENGTH


class SignalController:
    """Keeps each light's `StopLine` on the road exactly while the light is not green."""

    def __init__(self, road: Road, lights: Sequence[TrafficLight]) -> None:
        self.road = road
        self.lights = list(lights)
        self.time = 0.0
        for light in self.lights:
            light.stop_line = StopLine.at_end_of(road, light.lane_index)
        self.update(0.0)

    def update(self, dt: float) -> None:
        """Advance the clock by `dt` seconds and show/hide the stop lines."""
        self.time += dt
        for light in self.lights:
            line = light.stop_line
            present = line in self.road.objects
            if light.state(self.time) == "green":
                if present:
                    self.road.objects.remove(line)
            elif not present:
                self.road.objects.append(line)

    def light_for(self, lane_index: LaneIndex | None) -> TrafficLight | None:
        """The light at the end of `lane_index`, if there is one."""
        return next((light for light in self.lights if light.lane_index == lane_index), None)

    def state_for(self, lane_index: LaneIndex | None) -> LightState:
        """State of the light governing `lane_index`; "green" where there is none."""
        light = self.light_for(lane_index)
        return "green" if light is None else light.state(self.time)


def lane_gap(a: Vehicle, b: Vehicle | Obstacle, lane: AbstractLane) -> float:
    """Bumper-to-bumper longitudinal gap from `a` to `b` along `lane` [m] (negative: overlap)."""
    s_a = lane.local_coordinates(a.position)[0]
    s_b = lane.local_coordinates(b.position)[0]
    return float(abs(s_b - s_a) - (a.LENGTH + b.LENGTH) / 2)


def wrap_angle(angle: float) -> float:
    """Angle wrapped to [-π, π)."""
    return float((angle + np.pi) % (2 * np.pi) - np.pi)
