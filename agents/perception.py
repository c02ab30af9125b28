"""Perception: the simulator state as the spec's signals (specs/driving.ltl), one dict a step.

Conventions (all documented in docs/agents.md): distances are bumper-to-bumper metres capped
at `CAP` = 200 m when nothing is there; lanes are read in the ego lane's frame (+lateral is
to the right); junction priority is 1 for the vehicle that goes first and 0 for the other
(first to enter the junction, else nearer to the conflict point, taken as the junction
centre); away from junctions both are 0.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, cast

import gymnasium as gym
import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import LaneIndex
from highway_env.vehicle.kinematics import Vehicle

from hprl.agents.envs import CAP, ManoeuvreEnv

Signals = dict[str, str | float | bool | int]

#: Signal names and Python types, as declared in specs/driving.ltl.
SIGNAL_TYPES: dict[str, type] = {
    "light": str, "speed": float, "dist_lead": float, "lat_gap": float,
    "lane_change": bool, "lane_change_away": bool, "in_junction": bool,
    "priority_ego": int, "priority_other": int, "target_gap": float,
    "throttle": float, "brake": float, "steer": float,
}


def side_neighbour(ego: Vehicle, lane: AbstractLane,
                   others: Iterable[Vehicle]) -> tuple[float, float] | None:
    """(lateral bumper gap, signed lateral offset) of the nearest longitudinally
    overlapping vehicle, in `lane`'s frame; None if there is none."""
    s_e, lat_e = lane.local_coordinates(ego.position)
    best: tuple[float, float] | None = None
    for v in others:
        s_v, lat_v = lane.local_coordinates(v.position)
        if abs(s_v - s_e) >= (ego.LENGTH + v.LENGTH) / 2:
            continue
        gap = max(float(abs(lat_v - lat_e) - (ego.WIDTH + v.WIDTH) / 2), 0.0)
        if best is None or gap < best[0]:
            best = (min(gap, CAP), float(lat_v - lat_e))
    return best


def moving_away(lane_offset: int, neighbour: tuple[float, float] | None) -> bool:
    """Whether a lane change by `lane_offset` lanes (+ = right) is not towards the side
    neighbour (true if there is none)."""
    return bool(neighbour is None or np.sign(lane_offset) != np.sign(neighbour[1]))


def target_gap(ego: Vehicle, lane: AbstractLane, others: Iterable[Vehicle]) -> float:
    """Free length of the target `lane` around the ego: rear car's front bumper to the
    front car's rear bumper (CAP if open, 0 with a car alongside)."""
    s_e = lane.local_coordinates(ego.position)[0]
    front, rear = s_e + CAP / 2, s_e - CAP / 2
    for v in others:
        s_v, lat_v = lane.local_coordinates(v.position)
        if not lane.on_lane(v.position, s_v, lat_v):
            continue
        if abs(s_v - s_e) < (ego.LENGTH + v.LENGTH) / 2:
            return 0.0  # a car alongside: no room at all
        if s_v >= s_e:
            front = min(front, s_v - v.LENGTH / 2)
        else:
            rear = max(rear, s_v + v.LENGTH / 2)
    return float(min(max(front - rear, 0.0), CAP))


class Perception:
    """Reads a manoeuvre env (any wrapper stack) and returns the spec's signals."""

    def __init__(self, env: gym.Env[Any, Any] | ManoeuvreEnv) -> None:
        self.env = cast(ManoeuvreEnv, env.unwrapped)

    def __call__(self) -> Signals:
        env, ego = self.env, self.env.ego
        others = self._others()
        neighbour = side_neighbour(ego, self._ego_lane(), others)
        lane_change = env.target_lane is not None and not env.is_success()
        away = lane_change and moving_away(self._lane_offset(), neighbour)
        in_junction, priority_ego, priority_other = self._junction()
        return {
            "light": env.signals.state_for(ego.lane_index),
            "speed": float(ego.speed),
            "dist_lead": env.lead_gap(),
            "lat_gap": CAP if neighbour is None else neighbour[0],
            "lane_change": bool(lane_change),
            "lane_change_away": bool(away),
            "in_junction": in_junction,
            "priority_ego": priority_ego,
            "priority_other": priority_other,
            "target_gap": (target_gap(ego, env.road.network.get_lane(
                cast(LaneIndex, env.target_lane)), others) if lane_change else CAP),
            "throttle": float(ego.control.throttle),
            "brake": float(ego.control.brake),
            "steer": float(ego.control.steer),
        }

    def _ego_lane(self) -> AbstractLane:
        return self.env.road.network.get_lane(self.env.ego.lane_index)

    def _others(self) -> list[Vehicle]:
        return [v for v in self.env.road.vehicles if v is not self.env.ego]

    def _lane_offset(self) -> int:
        """Lane-index step of the triggered lane change (+1 = to the right)."""
        target = self.env.target_lane
        return 0 if target is None else int(target[2]) - int(self.env.ego.lane_index[2])

    def _junction(self) -> tuple[bool, int, int]:
        """(in_junction, priority_ego, priority_other) against the most relevant other car."""
        env, ego = self.env, self.env.ego
        if not env.on_junction_route(ego):
            return False, 0, 0
        others = [v for v in self._others() if env.on_junction_route(v)]
        if not others:
            return False, 0, 0
        other = min(others, key=lambda v: float(np.linalg.norm(v.position)))
        t_ego, t_other = env.junction_entry.get(id(ego)), env.junction_entry.get(id(other))
        if t_ego is not None or t_other is not None:
            ego_first = t_other is None or (t_ego is not None and t_ego <= t_other)
        else:
            ego_first = np.linalg.norm(ego.position) <= np.linalg.norm(other.position)
        return True, int(ego_first), int(not ego_first)
