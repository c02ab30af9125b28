"""Passing on U's two-way arm: where a pass ends, and how much of the passing lane stays
free of oncoming traffic until it has.

A pass is two lane changes through the passing lane (`Town.passing`, laid over the
oncoming lane): out around what blocks the ego on its lane, back once the ego is
RETURN_MARGIN past it. What the pass needs of the oncoming lane is the spec's clearance,
`target_gap >= C_EPS` (property 5, and the proved core's `may_change_lane`), read on the
passing lane as the free length left between the end of the pass and the nearest oncoming
car when the ego gets there, each oncoming car driving on at its speed meanwhile and the ego
at the pace PASS_ACCEL / PASS_SPEED. On that pace the reading stays level while the pass
goes on (the ego gains on the end as the car does), and it only grows if the ego goes
faster; so a pass that began with clearance keeps it, and the shield never has to stop
the ego in the oncoming lane, as long as every oncoming car that matters is in sight when
the pass begins and holds its speed (a car that speeds up, or comes into sight from the
map's edge, can make the shield hold a pass begun: `benchmarks/passing_holds.py`).
"""

from __future__ import annotations

import math

from highway_env.road.road import LaneIndex
from highway_env.vehicle.objects import RoadObject

from hprl.agents.perception import CAP
from hprl.agents.town.world import TownEgo, TownRoad
from hprl.agents.world import StopLine

#: m between the front of what the ego passes and the ego's rear where it may begin to
#: change back (ours: a car length, so the lane it returns to is clear behind it)
RETURN_MARGIN = 5.0
#: m of road a lane change covers (ours: the longest of the shipped options' changes on
#: the link, 11.6 m over 39 changes, with a margin)
CHANGE_LENGTH = 16.0
#: the pace a pass is planned on (ours, below what the options drive: the lane changes
#: accelerate from rest at throttle 0.3 or more, 1.2 m/s², and drive_straight holds 8 m/s)
PASS_ACCEL = 1.0  # m/s²
PASS_SPEED = 5.0  # m/s
#: m ahead of the ego's front bumper within which something on its lane is one it passes
#: (ours: what holds it up is within the spec's SAFE_GAP_LON, 15 m; more counts a car that
#: drives off ahead)
REACH = 20.0


def on_lane(road: TownRoad, lane: LaneIndex, ego: TownEgo) -> list[RoadObject]:
    """Vehicles tracked on `lane` and obstacles lying on it, the ego left out."""
    geometry = road.network.get_lane(lane)
    found: list[RoadObject] = [v for v in road.vehicles if v is not ego and v.lane_index == lane]
    return found + [o for o in road.objects
                    if not isinstance(o, StopLine) and geometry.on_lane(o.position, margin=0.5)]


def return_s(road: TownRoad, ego: TownEgo, base: LaneIndex) -> float:
    """Where on `base` (the lane a pass returns to) the ego's centre may begin the change
    back: RETURN_MARGIN clear of the front of what it passes, the nearest thing on `base`
    not yet cleared within REACH ahead and any others that follow it closer than a car
    length and the margin (a queue of them); the ego's own place once it has cleared
    everything."""
    lane = road.network.get_lane(base)
    s_ego = float(lane.local_coordinates(ego.position)[0])
    rear, front = s_ego - ego.LENGTH / 2, s_ego + ego.LENGTH / 2
    spans = sorted((float(lane.local_coordinates(o.position)[0]) - o.LENGTH / 2,
                    float(lane.local_coordinates(o.position)[0]) + o.LENGTH / 2)
                   for o in on_lane(road, base, ego))
    end = None
    for start, stop in spans:
        if stop + RETURN_MARGIN <= rear:
            continue  # cleared
        if end is None:
            if start > front + REACH:
                break
            end = stop
        elif start < end + RETURN_MARGIN + ego.LENGTH:
            end = max(end, stop)
        else:
            break
    return s_ego if end is None else end + RETURN_MARGIN + ego.LENGTH / 2


def pass_time(speed: float, distance: float) -> float:
    """s the ego takes over `distance` m from `speed` m/s at the planned pace: accelerating
    at PASS_ACCEL up to PASS_SPEED, then holding it (or its own speed, if higher)."""
    if speed >= PASS_SPEED:
        return distance / speed
    accelerating = (PASS_SPEED**2 - speed**2) / (2 * PASS_ACCEL)  # m
    if distance <= accelerating:
        return (math.sqrt(speed**2 + 2 * PASS_ACCEL * distance) - speed) / PASS_ACCEL
    return (PASS_SPEED - speed) / PASS_ACCEL + (distance - accelerating) / PASS_SPEED


def oncoming_clearance(road: TownRoad, ego: TownEgo, passing: LaneIndex,
                       after: float = 0.0) -> float:
    """The passing lane's free length for the pass [m, at most CAP]: from the ego's front
    bumper at the end of the pass (back on its lane, CHANGE_LENGTH past `return_s`) to the
    front bumper of the nearest oncoming car ahead when the ego gets there, the pass
    beginning `after` s from now with the ego at rest until then (the trigger's reading:
    the lane change enters the observation a policy step after the trigger)."""
    base = road.town.passing[passing]
    lane = road.network.get_lane(passing)
    s_ego = float(lane.local_coordinates(ego.position)[0])
    end = max(return_s(road, ego, base) + CHANGE_LENGTH, s_ego)
    time = after + pass_time(float(ego.speed), end - s_ego)
    free = CAP
    for car in (v for v in road.vehicles if v.lane_index in road.town.oncoming[base]):
        s = float(lane.local_coordinates(car.position)[0])
        if s + car.LENGTH / 2 > s_ego - ego.LENGTH / 2:  # not yet past the ego
            free = min(free, s - car.LENGTH / 2 - float(car.speed) * time
                       - (end + ego.LENGTH / 2))
    return max(free, 0.0)
