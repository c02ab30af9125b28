"""Junction priority, the paper's rule (Section 4.3, property 4) on the town's junctions.

`in_junction` (J_e,v) holds when the ego is on the way through a junction (its approach lane
or a connector) and so is another vehicle whose movement conflicts with the ego's and who
may move: a vehicle held at its red light is not a rival, but one that is running its red
(`runs_red`: it could stop short of the line only by braking harder than RUNNING_DECEL) is,
and it goes first, since it will not give way, also in the box it entered at red
(`RouteFollowing.ran_red`), where its own light no longer governs it. Who goes first is
one order over all vehicles at the junction, so waiting never goes round in a circle
(four cars arriving together at an unsignalised junction would otherwise each wait for
the next): the one
that entered the junction box first (its front bumper crossed the stop line); else the
one that arrived first (front bumper within
`RouteFollowing.ARRIVAL` of its stop line); else the one nearer, along its path, to its
stop line; else the one on the approach that comes first in the junction's fixed order
(`Junction.approaches`). Two vehicles on different approaches never tie, so exactly one
of any two rivals goes first. Against several rivals the ego goes first only if it goes
first against each.

Under a permissive signal plan (`signals.PERMISSIVE`: opposing approaches green together)
a left turn gives way to the oncoming traffic it crosses (`yields`), whatever the order:
to the first vehicle of the opposing approach, or one already in the box, unless it is
more than `ACCEPTED_GAP` away. Only those first vehicles hold it, so a left turn queued
on each side never waits for the straight car behind the other.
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
    if light is None or vehicle.to_stop_line() <= 0.0:
        return "green"
    return light.state(road.signals.time)


#: m/s², the braking a vehicle at its red would need, beyond which it is taken to run
#: the red (ours: IDM traffic approaching a red needs at most 1.7 m/s², measured from 8,
#: 10 and 15 m/s; a runner at 10 m/s is seen from 17 m, 1.7 s before its line)
RUNNING_DECEL = 3.0


def runs_red(road: TownRoad, vehicle: RouteFollowing) -> bool:
    """Whether the vehicle is short of its red stop line and too fast to stop there."""
    return (own_light(road, vehicle) == "red"
            and float(vehicle.speed) ** 2 > 2 * RUNNING_DECEL * vehicle.to_stop_line())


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


def order(road: TownRoad, vehicle: RouteFollowing, junction: Junction,
          movement: Movement) -> tuple[float, float, float, int]:
    """The vehicle's place in the junction's order (smaller goes first): entered, arrived,
    distance to the connector, approach rank."""
    return (vehicle.entered.get(junction.name, math.inf),
            vehicle.arrived_at.get(junction.name, math.inf),
            distance_to(road, vehicle, movement.connector, 0.0),
            junction.rank[movement.approach])


#: s to its junction beyond which an oncoming vehicle does not hold a permissive left turn
#: (ours: the critical gap of a permissive left turn, about 4-5 s in traffic engineering)
ACCEPTED_GAP = 5.0
#: m/s under which a vehicle counts as standing (its time to the junction is then none)
STANDING = 0.1


def yields(road: TownRoad, junction: Junction, vehicle: RouteFollowing, movement: Movement,
           other: RouteFollowing, their_movement: Movement) -> bool:
    """Whether `vehicle`, short of its line on a permissive left turn (`movement`), gives
    way to `other` on `their_movement`: oncoming, not turning left, the first on its
    approach or already in the box, and within `ACCEPTED_GAP` of the junction. A left turn
    in the box has gone: it is not held there, in the others' way."""
    if (movement.turn != "left" or their_movement.turn == "left" or frozenset(
            (movement.approach, their_movement.approach)) not in road.model.opposing
            or junction.name in vehicle.entered):
        return False
    if junction.name in other.entered:
        return True
    ahead = distance_to(road, other, their_movement.connector, 0.0)
    if any(
            v is not other and v.lane_index == other.lane_index
            and distance_to(road, v, their_movement.connector, 0.0) < ahead
            for v, _ in road.memo(approaching).get(junction.name, ())):
        return False  # queued behind another car: that one holds the turn, if any
    return float(other.speed) > STANDING and ahead / float(other.speed) < ACCEPTED_GAP


def goes_first(road: TownRoad, junction: Junction, vehicle: RouteFollowing,
               movement: Movement, other: RouteFollowing, their_movement: Movement) -> bool:
    """Whether `vehicle` goes before `other`: a permissive left turn yields, else the
    junction's one order."""
    if yields(road, junction, vehicle, movement, other, their_movement):
        return False
    if yields(road, junction, other, their_movement, vehicle, movement):
        return True
    return (order(road, vehicle, junction, movement)
            < order(road, other, junction, their_movement))


def approaching(road: TownRoad) -> dict[str, list[tuple[RouteFollowing, Movement]]]:
    """Junction name -> (vehicle, its movement) of every route-following vehicle on the
    way through it, in road order (once a frame: `TownRoad.memo`)."""
    found: dict[str, list[tuple[RouteFollowing, Movement]]] = {}
    for vehicle in road.vehicles:
        if isinstance(vehicle, RouteFollowing):
            ahead = movement_ahead(road, vehicle)
            if ahead is not None:
                found.setdefault(ahead[0].name, []).append((vehicle, ahead[1]))
    return found


def rivals(road: TownRoad, ego: RouteFollowing) -> list[tuple[RouteFollowing, bool]]:
    """(vehicle, whether the ego goes first) for every vehicle the ego must negotiate
    with at its junction: conflicting movement, allowed to move."""
    mine = movement_ahead(road, ego)
    if mine is None:
        return []
    junction, movement = mine
    found = []
    for other, their_movement in road.memo(approaching).get(junction.name, ()):
        if other is ego:
            continue
        if (movement.connector, their_movement.connector) not in road.conflicts:
            continue
        if own_light(road, other) == "red":
            if runs_red(road, other):
                found.append((other, False))
            continue
        if junction.name in other.ran_red:  # past its line, its light no longer says
            found.append((other, False))
            continue
        found.append((other, goes_first(road, junction, ego, movement, other,
                                        their_movement)))
    return found


def junction_signals(road: TownRoad, ego: RouteFollowing) -> tuple[bool, int, int]:
    """(in_junction, priority_ego, priority_other) of the ego against its rivals:
    J_e,v holds while a rival that goes before the ego is on its way through the
    junction (property 4 holds the ego until J_e,v ends: "until vehicles of higher
    priority have cleared it"). A rival the ego goes before does not make it hold: were
    J_e,v to last while any rival is near, a held ego and the rivals giving way to it
    would wait for each other for good."""
    found = rivals(road, ego)
    if not found:
        return False, 0, 0
    ego_first = all(first for _, first in found)
    return not ego_first, int(ego_first), int(not ego_first)
