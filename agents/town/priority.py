"""Junction priority, the paper's rule (Section 4.3, property 4) on the town's junctions.

`in_junction` (J_e,v) holds when the ego is on the way through a junction (its approach lane
or a connector) and so is another vehicle whose movement conflicts with the ego's and who
may move: a vehicle held at its red light is not a rival. Between the two, the one that
entered the junction box first goes first; if neither has entered (or both in the same
frame), the one nearer, along its own path, to the start of the conflict zone goes first;
an exact tie goes to the other vehicle (the ego waits). Against several rivals the ego
goes first only if it goes first against each.
"""

from __future__ import annotations

import math

from highway_env.road.road import LaneIndex

from hprl.agents.town.map import Junction, Movement
from hprl.agents.town.tracking import next_on_route
from hprl.agents.town.world import RouteFollowing, TownRoad
from hprl.agents.world import LightState


def own_light(road: TownRoad, vehicle: RouteFollowing) -> LightState:
    """The light of the vehicle's approach lane until its front bumper crosses the stop
    line; "green" where no light governs it (the spec's `light` has no "none")."""
    light = road.signals.light_for(vehicle.lane_index)
    if light is None:
        return "green"
    s = road.network.get_lane(vehicle.lane_index).local_coordinates(vehicle.position)[0]
    if s + vehicle.LENGTH / 2 >= light.stop_s(road):
        return "green"
    return light.state(road.signals.time)


def movement_ahead(road: TownRoad, vehicle: RouteFollowing) -> tuple[Junction, Movement] | None:
    """The junction movement the vehicle is on, or approaching on its approach lane."""
    town = road.town
    inside = town.by_connector.get(vehicle.lane_index)
    if inside is not None or vehicle.lane_index not in town.by_approach:
        return inside
    connector = next_on_route(vehicle.route_plan, vehicle.leg)
    return None if connector is None else town.by_connector.get(connector)


def distance_to(road: TownRoad, vehicle: RouteFollowing, connector: LaneIndex,
                s_zone: float) -> float:
    """Path length from the vehicle to `s_zone` on `connector` [m] (negative once past)."""
    lane = road.network.get_lane(vehicle.lane_index)
    s = float(lane.local_coordinates(vehicle.position)[0])
    if vehicle.lane_index == connector:
        return s_zone - s
    return float(lane.length) - s + s_zone


def rivals(road: TownRoad, ego: RouteFollowing) -> list[tuple[RouteFollowing, bool]]:
    """(vehicle, whether the ego goes first) for every vehicle the ego must negotiate
    with at its junction: conflicting movement, allowed to move."""
    mine = movement_ahead(road, ego)
    if mine is None:
        return []
    junction, movement = mine
    found = []
    for other in road.vehicles:
        if other is ego or not isinstance(other, RouteFollowing):
            continue
        theirs = movement_ahead(road, other)
        if theirs is None or theirs[0] is not junction:
            continue
        zone = road.conflicts.get((movement.connector, theirs[1].connector))
        if zone is None or own_light(road, other) == "red":
            continue
        key_ego = (ego.entered.get(junction.name, math.inf),
                   distance_to(road, ego, movement.connector, zone.s_first))
        key_other = (other.entered.get(junction.name, math.inf),
                     distance_to(road, other, theirs[1].connector, zone.s_second))
        found.append((other, key_ego < key_other))
    return found


def junction_signals(road: TownRoad, ego: RouteFollowing) -> tuple[bool, int, int]:
    """(in_junction, priority_ego, priority_other) of the ego against its rivals."""
    found = rivals(road, ego)
    if not found:
        return False, 0, 0
    ego_first = all(first for _, first in found)
    return True, int(ego_first), int(not ego_first)
