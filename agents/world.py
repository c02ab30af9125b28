"""Driving-world pieces highway-env lacks: a physically limited ego car (the bicycle model
driven by a `Control`), pinned IDM traffic, traffic lights with a signal controller, a
red-light runner, and the lane coordinates the envs read.

A light works through highway-env's own leader search: `Road.neighbour_vehicles` treats any
non-`Landmark` object on a lane as a stopped leader, so a non-solid `StopLine` obstacle that
sits on the lane while the light is not green makes IDM cars stop at it, and a car that
drives through it is not crashed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import LaneIndex, Road
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Obstacle

from hprl.agents.control import Control, acceleration, steering_angle

LightState = Literal["green", "yellow", "red"]

#: IDM constants as highway-env 1.12.1 ships them. highway-env's `IntersectionEnv` reset
#: overwrites them on `IDMVehicle` itself (10→7, 3→6, −5→−3), so our traffic pins them on a
#: subclass: nothing else a process runs changes how the town's cars drive.
IDM_DEFAULTS: dict[str, float] = {
    "DISTANCE_WANTED": 10.0,
    "COMFORT_ACC_MAX": 3.0,
    "COMFORT_ACC_MIN": -5.0,
}


class _NoReverse(Vehicle):
    """Speed never goes negative (no reverse gear): braking stops the car, it does not back
    it up (highway-env lets speed fall to -40 m/s; IDM queues crept backwards into the car
    behind)."""

    speed: float

    def step(self, dt: float) -> None:
        super().step(dt)
        self.speed = max(self.speed, 0.0)


class EgoVehicle(_NoReverse):
    """The agent's car: a bicycle model driven by a `Control`, re-evaluated every sim frame."""

    def __init__(self, road: Road, position: Sequence[float], heading: float = 0.0,
                 speed: float = 0.0) -> None:
        super().__init__(road, position, heading, speed)
        self.control = Control()

    def act(self, action: dict[str, float] | str | None = None) -> None:
        """Turn the held `Control` into highway-env's (acceleration, steering) each frame."""
        super().act({"acceleration": acceleration(self.control, self.speed),
                     "steering": steering_angle(self.control)})


class Traffic(_NoReverse, IDMVehicle):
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
    def s_on(cls, lane: AbstractLane) -> float:
        """s of the line across the end of `lane` (its centre; the one place that says
        where a stop line is)."""
        return float(lane.length) - cls.LENGTH

    @classmethod
    def at_end_of(cls, road: Road, lane_index: LaneIndex) -> StopLine:
        """The line across the end of `lane_index`, where a light's or a give-way stop is."""
        lane = road.network.get_lane(lane_index)
        s = cls.s_on(lane)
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
        return StopLine.s_on(road.network.get_lane(self.lane_index))


class SignalController:
    """Keeps each light's `StopLine` on the road exactly while the light is not green."""

    def __init__(self, road: Road, lights: Sequence[TrafficLight]) -> None:
        self.road = road
        self.lights = list(lights)
        #: lane -> its (first) light: every car asks for its own light several times a frame
        self._by_lane: dict[LaneIndex, TrafficLight] = {}
        for light in self.lights:
            self._by_lane.setdefault(light.lane_index, light)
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
        return None if lane_index is None else self._by_lane.get(lane_index)

    def state_for(self, lane_index: LaneIndex | None) -> LightState:
        """State of the light governing `lane_index`; "green" where there is none."""
        light = self.light_for(lane_index)
        return "green" if light is None else light.state(self.time)


def lane_state(lane: AbstractLane, vehicle: Vehicle) -> tuple[float, float, float]:
    """(s, lateral offset, heading error) of `vehicle` on `lane` (+lateral and +heading are
    rightwards): the lane coordinates every observation and handover reads."""
    s, lat = lane.local_coordinates(vehicle.position)
    return float(s), float(lat), wrap_angle(vehicle.heading - float(lane.heading_at(s)))


def lane_pose(lane: AbstractLane, s: float, lat: float = 0.0,
              heading_error: float = 0.0) -> tuple[np.ndarray, float]:
    """(position, heading) at lane coordinates (s, lat) with a heading error: `lane_state`
    the other way round, where a vehicle is placed."""
    return (np.array(lane.position(s, lat), dtype=float),
            float(lane.heading_at(s)) + heading_error)


def wrap_angle(angle: float) -> float:
    """Angle wrapped to [-π, π)."""
    return float((angle + np.pi) % (2 * np.pi) - np.pi)
