"""Lane tracking that follows the route.

The whole-network search (`RoadNetwork.get_closest_lane_index`) and the successor search of
`world.nearby_lane_index` both pick whichever lane fits position and heading best, so at a
junction entry a car turning left is put on the straight connector, and where an exit lane
ends beside the opposite approach it can land on the opposite-direction lane. Here the
candidates are only the current lane, its neighbours in the same road segment (lane
changes, drift), and the next lane of the vehicle's route; candidates heading the other
way (more than 90° off the vehicle) are never taken.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import LaneIndex, RoadNetwork

from hprl.agents.town.routes import Route


def next_on_route(route: Route, leg: int) -> LaneIndex | None:
    """The first route lane after `route[leg]` on another road segment."""
    segment = route[leg][:2]
    return next((lane for lane in route[leg + 1:] if lane[:2] != segment), None)


def lanes_after(route: Route, leg: int) -> Iterator[LaneIndex]:
    """The route's lanes after `route[leg]`, one per following road segment, in order
    (`next_on_route` again and again)."""
    while (ahead := next_on_route(route, leg)) is not None:
        yield ahead
        leg = route.index(ahead, leg)


#: highway-env's weight of the heading error in `AbstractLane.distance_with_heading`
HEADING_WEIGHT = 1.0


def fit(lane: AbstractLane, position: np.ndarray, heading: float) -> float | None:
    """`lane.distance_with_heading(position, heading)`, or None where the heading is more
    than 90° off the lane's: highway-env's formula on the one (s, lateral) and heading
    error it needs (it would work both out twice, ~3 µs a candidate lane)."""
    s, r = lane.local_coordinates(position)
    angle = lane.local_angle(heading, s)
    if not abs(angle) < np.pi / 2:
        return None
    return float(abs(r) + max(s - lane.length, 0) + max(0 - s, 0)
                 + HEADING_WEIGHT * np.abs(angle))


def track(network: RoadNetwork, route: Route, leg: int, current: LaneIndex,
          position: np.ndarray, heading: float,
          routed_only: Collection[LaneIndex] = ()) -> tuple[LaneIndex, int]:
    """(lane the vehicle is on, index of the route lane reached so far); a lane of
    `routed_only` (the passing lane) is a candidate only where the route goes on it: a car
    that drifts into the oncoming lane stays on its own lane, off its centre."""
    _from, _to, _ = current
    candidates = [(_from, _to, i) for i in range(len(network.graph[_from][_to]))]
    candidates = [c for c in candidates
                  if c == current or c not in routed_only or c in route[leg:]]
    ahead = next_on_route(route, leg)
    if ahead is not None:
        candidates.append(ahead)
    scored = []
    for index in candidates:
        distance = fit(network.get_lane(index), position, heading)
        if distance is not None:
            scored.append((distance, index))
    lane_index = min(scored)[1] if scored else current
    if lane_index in route[leg:]:
        leg = route.index(lane_index, leg)
    return lane_index, leg
