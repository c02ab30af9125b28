"""The spec's signals (specs/driving.ltl): their names and types, and the geometry they are
read with (`town.perception.TownPerception` reads them on the town).

Conventions (docs/agents.md): distances are bumper-to-bumper metres capped at `CAP` = 200 m
when nothing is there; lanes are read in the ego lane's frame (+lateral is to the right).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.vehicle.kinematics import Vehicle

#: m, "nothing there" for distance signals (and the observations' distance bound)
CAP = 200.0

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


#: m off its lane's centre towards the side neighbour beyond which keeping its lane moves
#: the ego away from it (ours: half of SAFE_GAP_LAT)
RECENTRE = 0.5


def returning(offset: float, neighbour: tuple[float, float] | None) -> bool:
    """Whether the ego, `offset` m off its lane's centre (+ = right), is off it towards the
    side neighbour by more than RECENTRE, so that keeping its lane moves it away: the
    manoeuvre L_e/v names (property 3) once a turn or a slip has left it there, which a
    stop beside the neighbour would never end."""
    return bool(neighbour is not None and abs(offset) > RECENTRE
                and np.sign(offset) == np.sign(neighbour[1]))


def target_gap(ego: Vehicle, lane: AbstractLane, others: Iterable[Vehicle],
               after: float = 0.0) -> float:
    """Free length of the target `lane` around the ego: rear car's front bumper to the
    front car's rear bumper (CAP if open, 0 with a car alongside); `after` s from now,
    the ego at rest and the others driving on at their velocities (a trigger's reading
    for the step in which the lane change first enters the observation)."""
    s_e = lane.local_coordinates(ego.position)[0]
    front, rear = s_e + CAP / 2, s_e - CAP / 2
    for v in others:
        point = v.position + v.velocity * after
        s_v, lat_v = lane.local_coordinates(point)
        if not lane.on_lane(point, s_v, lat_v):
            continue
        if abs(s_v - s_e) < (ego.LENGTH + v.LENGTH) / 2:
            return 0.0  # a car alongside: no room at all
        if s_v >= s_e:
            front = min(front, s_v - v.LENGTH / 2)
        else:
            rear = max(rear, s_v + v.LENGTH / 2)
    return float(min(max(front - rear, 0.0), CAP))
