"""highway-env's IDM car (`IDMVehicle.act`, its `acceleration` and `ControlledVehicle.
steering_control`) without numpy's scalar `np.clip`.

A car's act clips seven scalars; `np.clip` on one float costs ~5 µs of dispatch, about a
third of the car's whole act. `clip` below is numpy's clip loop written out (NaN passes,
a bound replaces x only when x is strictly past it, so signed zeros come out as numpy's)
and returns the same `np.float64`, so every later operation sees the same type and bits.
The methods are highway-env 1.12.1's, line for line, with that clip; they run only on an
indexed road (`TownRoad.indexed`): the reference road runs highway-env's own, and
tests/test_town_density.py checks both give the same trajectories.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from highway_env import utils
from highway_env.road.road import LaneIndex
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import RoadObject

#: bounds of highway-env's steering controller: the arcsine arguments and the heading
#: command it allows (±45°)
UNIT = 1.0
MAX_HEADING_COMMAND = np.pi / 4


def clip(x: float, low: float, high: float) -> np.float64:
    """`np.clip(x, low, high)` of one float, bit for bit."""
    if x != x:  # NaN
        return np.float64(x)
    if x < low:
        x = low
    if x > high:
        x = high
    return np.float64(x)


def _indexed(vehicle: Vehicle) -> bool:
    return bool(getattr(vehicle.road, "indexed", False))


class QuickIDM(IDMVehicle):
    """IDM traffic whose act, IDM acceleration and steering run without `np.clip` on an
    indexed road; with lane changes on (MOBIL) the act is highway-env's."""

    def act(self, action: dict[str, float] | str | None = None) -> None:
        if not _indexed(self) or self.enable_lane_change:
            super().act(action)
            return
        if self.crashed:
            return
        self.follow_road()
        steering = clip(self.steering_control(self.target_lane_index),
                        -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE)
        front, rear = self.road.neighbour_vehicles(self, self.lane_index)
        accel = self.acceleration(ego_vehicle=self, front_vehicle=front, rear_vehicle=rear)
        if self.lane_index != self.target_lane_index:
            front, rear = self.road.neighbour_vehicles(self, self.target_lane_index)
            accel = min(accel, self.acceleration(ego_vehicle=self, front_vehicle=front,
                                                 rear_vehicle=rear))
        Vehicle.act(self, {"steering": steering,
                           "acceleration": clip(accel, -self.ACC_MAX, self.ACC_MAX)})

    def acceleration(self, ego_vehicle: ControlledVehicle, front_vehicle: RoadObject | None
                     = None, rear_vehicle: RoadObject | None = None) -> float:
        if not _indexed(self):
            return cast(float, super().acceleration(ego_vehicle, front_vehicle, rear_vehicle))
        if not ego_vehicle or not isinstance(ego_vehicle, Vehicle):
            return 0
        target: Any = getattr(ego_vehicle, "target_speed", 0)
        if ego_vehicle.lane and ego_vehicle.lane.speed_limit is not None:
            target = clip(target, 0, ego_vehicle.lane.speed_limit)
        accel = self.COMFORT_ACC_MAX * (1 - np.power(
            max(ego_vehicle.speed, 0) / abs(utils.not_zero(target)), self.DELTA))
        if front_vehicle:
            d = ego_vehicle.lane_distance_to(front_vehicle)
            accel -= self.COMFORT_ACC_MAX * np.power(
                self.desired_gap(ego_vehicle, front_vehicle) / utils.not_zero(d), 2)
        return accel  # type: ignore[no-any-return]

    def steering_control(self, target_lane_index: LaneIndex) -> float:
        if not _indexed(self):
            return cast(float, super().steering_control(target_lane_index))
        target_lane = self.road.network.get_lane(target_lane_index)
        lane_coords = target_lane.local_coordinates(self.position)
        lane_next_coords = lane_coords[0] + self.speed * self.TAU_PURSUIT
        lane_future_heading = target_lane.heading_at(lane_next_coords)
        lateral_speed_command = -self.KP_LATERAL * lane_coords[1]
        heading_command = np.arcsin(
            clip(lateral_speed_command / utils.not_zero(self.speed), -UNIT, UNIT))
        heading_ref = lane_future_heading + clip(
            heading_command, -MAX_HEADING_COMMAND, MAX_HEADING_COMMAND)
        heading_rate_command = self.KP_HEADING * utils.wrap_to_pi(heading_ref - self.heading)
        slip_angle = np.arcsin(clip(
            self.LENGTH / 2 / utils.not_zero(self.speed) * heading_rate_command, -UNIT, UNIT))
        steering_angle = np.arctan(2 * np.tan(slip_angle))
        return float(clip(steering_angle, -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE))
