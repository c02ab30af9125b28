"""The town as a highway-env env: the ego on a route through the town, the lights cycling,
and `config["vehicles"]` rule-abiding traffic cars (`density.Spawner`, 0 by default).

Scenario events (`events.py`: control loss, obstacles) come as `config["events"]`.

`TownEnv` is the world the option-style manoeuvre envs specialise (start distribution =
initiation set, termination set = sub-goal); on its own it drives a route from one
boundary point to another with the full `Control` range and a route-following
observation, so the world can be stepped, rendered and benchmarked. Its config keeps
highway-env's next-lane leader search on (`AbstractEnv.reset` copies the config's
`neighbour_vehicles_connected_lanes` over the road at every reset).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from highway_env.road.road import LaneIndex
from highway_env.vehicle.kinematics import Vehicle

from hprl.agents.control import Control
from hprl.agents.envs import CAP, ManoeuvreEnv
from hprl.agents.town.density import Spawner
from hprl.agents.town.events import Schedule, parse_events
from hprl.agents.town.map import WIDTH
from hprl.agents.town.perception import route_lead_gap
from hprl.agents.town.world import TownEgo, TownRoad
from hprl.agents.world import wrap_angle


class TownEnv(ManoeuvreEnv):
    """Ego on `config["route"]` (entry, exit), `config["start_s"]` m into it."""

    THROTTLE: ClassVar[tuple[float, float]] = (0.0, 1.0)
    STEER: ClassVar[tuple[float, float]] = (-1.0, 1.0)
    OBS_NAMES: ClassVar[tuple[str, ...]] = ("dx_centre", "d_angle", "v_ego", "dx_lead")
    OBS_BOUNDS: ClassVar[tuple[tuple[float, ...], tuple[float, ...]]] = (
        (-5.0, -np.pi, 0.0, 0.0), (5.0, np.pi, 25.0, CAP))

    road: TownRoad
    ego: TownEgo

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        config = super().default_config()
        config.update({"route": ("S.s", "U.e"), "start_s": 20.0, "start_speed": 8.0,
                       "signal_start": 0.0, "screen_width": 800, "screen_height": 600,
                       "scaling": 3.0, "vehicles": 0, "events": [],
                       "neighbour_vehicles_connected_lanes": True})
        return config

    def _reset(self) -> None:
        """The scene (`_build`), then `config["vehicles"]` traffic cars, none close to the
        ego, and the scenario's `config["events"]` (`events.parse_events`) scheduled."""
        super()._reset()
        count = int(self.config["vehicles"])
        if count:
            self.road.spawner = Spawner(self.road, count, around=[self.ego])
            self.road.spawner.populate()
        self.schedule = Schedule(self.road, self.ego, parse_events(self.config["events"]))

    def _simulate(self, action: np.ndarray | Control | None = None) -> None:
        """One policy step; while the ego has lost control what it is sent does nothing,
        and the events whose time has come are applied after the step."""
        if action is not None and self.schedule.lost():
            action = Control()
        super()._simulate(action)
        self.schedule.apply()

    def place(self, vehicle: Vehicle, lane_index: LaneIndex, s: float, lat: float = 0.0,
              heading_error: float = 0.0, speed: float | None = None) -> None:
        super().place(vehicle, lane_index, s, lat, heading_error, speed)
        self.road.moved()

    def _build(self) -> None:
        self.road = TownRoad(np_random=self.np_random,
                             signal_start=float(self.config["signal_start"]))
        self.signals = self.road.signals
        route = self.road.planner.between(*self.config["route"])
        self.ego = self.vehicle = self.road.add(
            TownEgo, route, float(self.config["start_s"]), float(self.config["start_speed"]))

    def _lane_coordinates(self) -> tuple[float, float, float]:
        """(s, lateral offset, heading error) on the ego's tracked lane."""
        lane = self.road.network.get_lane(self.ego.lane_index)
        s, lat = lane.local_coordinates(self.ego.position)
        return float(s), float(lat), wrap_angle(self.ego.heading - float(lane.heading_at(s)))

    def features(self) -> np.ndarray:
        _, lat, d_angle = self._lane_coordinates()
        return np.array([lat, d_angle, self.ego.speed, route_lead_gap(self.road, self.ego)])

    def reward_terms(self) -> dict[str, float]:
        return {}

    def is_success(self) -> bool:
        """At the end of the route's last lane."""
        route, lane = self.ego.route_plan, self.road.network.get_lane(self.ego.lane_index)
        return bool(self.ego.lane_index == route[-1]
                    and self._lane_coordinates()[0] >= lane.length - self.ego.LENGTH)

    def is_off_road(self) -> bool:
        """More than a lane width off the lane centre, or, where the oncoming lane may be
        used for passing (`Town.oncoming`), more than a lane width beyond its centre."""
        lat = self._lane_coordinates()[1]  # + is to the right
        left = 2 * WIDTH if self.ego.lane_index in self.road.town.oncoming else WIDTH
        return bool(lat > WIDTH or lat < -left)
