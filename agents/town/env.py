"""The town as a highway-env env: the ego on a route through the town, the lights cycling,
and `config["vehicles"]` rule-abiding traffic cars (`density.Spawner`, 0 by default).

Scenario events (`events.py`: control loss, obstacles) come as `config["events"]`.

`TownEnv` is the world the option envs (`option_envs/`) specialise (start distribution =
initiation set, termination set = sub-goal); on its own it drives a route from one
boundary point to another with the full `Control` range and a route-following
observation, and no task of its own (reward 0), so the world can be stepped, rendered and
benchmarked. Its config keeps highway-env's next-lane leader search on
(`AbstractEnv.reset` copies the config's `neighbour_vehicles_connected_lanes` over the
road at every reset). Episodes end at the goal, on a collision or off the road; the time
limit is the gymnasium `TimeLimit` of the registered option envs (`learning.py`).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.envs.common.observation import observation_factory
from highway_env.road.road import LaneIndex
from highway_env.vehicle.kinematics import Vehicle

from hprl.agents.control import Control
from hprl.agents.perception import CAP, Signals
from hprl.agents.spaces import ControlAction, PaperObservation
from hprl.agents.town.density import Spawner
from hprl.agents.town.events import Schedule, parse_events
from hprl.agents.town.map import WIDTH
from hprl.agents.town.perception import TownPerception, route_lead_gap
from hprl.agents.town.signals import PROTECTED
from hprl.agents.town.world import TownEgo, TownRoad
from hprl.agents.world import SignalController, StopLine, lane_pose, lane_state

#: m past a stop line within which the ego still counts as on the light's lane (for the
#: red-light count)
CAP_BEHIND = 5.0


class TownEnv(AbstractEnv):
    """Ego on `config["route"]` (entry, exit), `config["start_s"]` m into it."""

    THROTTLE: ClassVar[tuple[float, float]] = (0.0, 1.0)
    STEER: ClassVar[tuple[float, float]] = (-1.0, 1.0)
    OBS_NAMES: ClassVar[tuple[str, ...]] = ("dx_centre", "d_angle", "v_ego", "dx_lead")
    OBS_BOUNDS: ClassVar[tuple[tuple[float, ...], tuple[float, ...]]] = (
        (-5.0, -np.pi, 0.0, 0.0), (5.0, np.pi, 25.0, CAP))

    road: TownRoad
    ego: TownEgo
    signals: SignalController
    steps: int  # sim frames so far (AbstractEnv's)

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        config: dict[str, Any] = super().default_config()
        config.update({"observation": {"type": "Paper"}, "simulation_frequency": 15,
                       "policy_frequency": 5, "show_trajectories": False,
                       "route": ("S.s", "U.e"), "start_s": 20.0, "start_speed": 8.0,
                       "signal_start": 0.0, "screen_width": 800, "screen_height": 600,
                       "scaling": 3.0, "vehicles": 0, "events": [],
                       "signal_plan": PROTECTED,  # or PERMISSIVE: `signals.PLANS`
                       "neighbour_vehicles_connected_lanes": True})
        return config

    def define_spaces(self) -> None:
        """The paper's tuple (`features`) and `[throttle, steer]` in the env's ranges;
        `config["observation"]` may name a highway-env observation instead (benchmarks)."""
        obs_config = self.config["observation"]
        self.observation_type = (PaperObservation(self) if obs_config["type"] == "Paper"
                                 else observation_factory(self, obs_config))
        self.action_type = ControlAction(self)
        self.observation_space = self.observation_type.space()
        self.action_space = self.action_type.space()

    def _reset(self) -> None:
        """The start (`_build`), then `config["vehicles"]` traffic cars, none close to the
        ego or to a lead the start placed (a car spawned at rest a few metres ahead of a
        lead at 12 m/s was run into), and the scenario's `config["events"]`
        (`events.parse_events`) scheduled."""
        self.red_light_crossings = 0
        self._build()
        count = int(self.config["vehicles"])
        if count:
            self.road.spawner = Spawner(self.road, count, around=list(self.road.vehicles))
            self.road.spawner.populate()
        self.schedule = Schedule(self.road, self.ego, parse_events(self.config["events"]))

    def _build(self) -> None:
        self.road = TownRoad(np_random=self.np_random,
                             signal_start=float(self.config["signal_start"]),
                             signal_plan=self.config["signal_plan"])
        self.signals = self.road.signals
        route = self.road.planner.between(*self.config["route"])
        self.ego = self.vehicle = self.road.add(
            TownEgo, route, float(self.config["start_s"]), float(self.config["start_speed"]))

    def place(self, vehicle: Vehicle, lane_index: LaneIndex, s: float, lat: float = 0.0,
              heading_error: float = 0.0, speed: float | None = None) -> None:
        """Put `vehicle` at lane coordinates (s, lat) with a heading error: hand-built states."""
        lane = self.road.network.get_lane(lane_index)
        vehicle.position, vehicle.heading = lane_pose(lane, s, lat, heading_error)
        vehicle.lane_index, vehicle.lane = lane_index, lane
        if speed is not None:
            vehicle.speed = speed
        self.road.moved()

    def _simulate(self, action: np.ndarray | Control | None = None) -> None:
        """The sim frames of one policy step, advancing the lights and counting red-light
        crossings; while the ego has lost control what it is sent does nothing, and the
        events whose time has come are applied after the step."""
        if action is not None and self.schedule.lost():
            action = Control()
        if action is not None:
            self.action_type.act(action)
        dt = 1.0 / self.config["simulation_frequency"]
        for _ in range(int(self.config["simulation_frequency"] // self.config["policy_frequency"])):
            before = self._stop_line_progress()
            self.road.act()
            self.road.step(dt)
            self.steps += 1
            after = self._stop_line_progress()
            for light, s0, s1 in zip(self.signals.lights, before, after, strict=True):
                if s0 < 0.0 <= s1 and light.state(self.signals.time) == "red":
                    self.red_light_crossings += 1
            self.signals.update(dt)
        self.schedule.apply()

    def _stop_line_progress(self) -> list[float]:
        """Ego front bumper minus stop line, per light, along the light's lane [m]."""
        progress = []
        for light in self.signals.lights:
            lane = self.road.network.get_lane(light.lane_index)
            s, lat, heading_error = lane_state(lane, self.ego)
            inside = (abs(lat) <= WIDTH / 2 and abs(heading_error) < np.pi / 2
                      and s <= lane.length + CAP_BEHIND)
            progress.append(s + self.ego.LENGTH / 2 - light.stop_s(self.road) if inside else -CAP)
        return progress

    def distance_to_stop_line(self) -> float:
        """Ego front bumper to the stop line of the light ahead on its lane [m], else CAP."""
        light = self.signals.light_for(self.ego.lane_index)
        if light is None:
            return CAP
        gap = -self._stop_line_progress()[self.signals.lights.index(light)]
        return gap if gap >= 0.0 else CAP

    def _lane_coordinates(self) -> tuple[float, float, float]:
        """(s, lateral offset, heading error) on the ego's tracked lane."""
        return lane_state(self.road.network.get_lane(self.ego.lane_index), self.ego)

    def features(self) -> np.ndarray:
        """The observation tuple (unclipped, physical units)."""
        _, lat, d_angle = self._lane_coordinates()
        return np.array([lat, d_angle, self.ego.speed, route_lead_gap(self.road, self.ego)])

    def changing_to(self) -> LaneIndex | None:
        """The lane of the lane change in progress (none but a lane change's, until the
        ego is in it)."""
        return None

    def spec_signals(self) -> Signals:
        """The spec's signals now (`TownPerception`): what a shield observes."""
        return TownPerception(self.road, self.ego)(self.changing_to())

    def nearest_object(self) -> float:
        """Centre distance minus a car length to the nearest other vehicle or object [m]
        (stop lines excluded)."""
        dists = [np.linalg.norm(o.position - self.ego.position) - self.ego.LENGTH
                 for o in self.road.vehicles + self.road.objects
                 if o is not self.ego and not isinstance(o, StopLine)]
        return float(max(min(dists, default=CAP), 0.0))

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

    def failed(self) -> bool:
        """Collision or off the road: both pay r_c (in CARLA, leaving the road hits the kerb)."""
        return bool(self.ego.crashed or self.is_off_road())

    def _reward(self, action: Any) -> float:
        return 0.0  # the world alone has no task; the option envs pay the paper's terms

    def _is_terminated(self) -> bool:
        return bool(self.ego.crashed or self.is_success() or self.is_off_road())

    def _is_truncated(self) -> bool:
        return False  # the registered gymnasium TimeLimit truncates

    def _info(self, obs: Any, action: Any = None) -> dict[str, Any]:
        return {
            "success": self.is_success(),
            "crashed": bool(self.ego.crashed),
            "off_road": self.is_off_road(),
            "speed": float(self.ego.speed),
            "light": self.signals.state_for(self.ego.lane_index),
            "dist_stop_line": self.distance_to_stop_line(),
            "red_light_crossings": self.red_light_crossings,
        }
