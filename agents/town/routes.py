"""Routes: lane-index sequences over the town's lane graph, planned by Dijkstra.

The lane graph is computed from geometry, not from node names: lane B follows lane A where B
starts at A's end with the same heading, and a lane change links two parallel neighbours of
one road segment. A route is the sequence of lanes a vehicle is on, so a lane change appears
as two consecutive lanes of the same segment. networkx is not a highway-env dependency, so
the planner is a small heap-based Dijkstra.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from itertools import count

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import LaneIndex, RoadNetwork

from hprl.agents.town.map import WIDTH, Town

Route = tuple[LaneIndex, ...]

#: Cost of one lane change, in metres of driving (ours): long enough that routes change
#: lanes only when they must, short against any detour.
LANE_CHANGE_COST = 30.0
_JOIN = 0.1  # m, end-to-start distance under which two lanes connect
_ALIGNED = 0.3  # rad, heading difference under which two lanes connect / are parallel


class RouteError(ValueError):
    """No route between the requested lanes or points."""


@dataclass(frozen=True)
class Edge:
    to: LaneIndex
    cost: float  # m
    lane_change: bool


def _heading_gap(a: float, b: float) -> float:
    return float(abs((a - b + np.pi) % (2 * np.pi) - np.pi))


def lane_graph(network: RoadNetwork) -> dict[LaneIndex, list[Edge]]:
    """Successor and lane-change edges of every lane; following a lane costs its length."""
    lanes = {(a, b, i): lane for a, tos in network.graph.items() for b, ls in tos.items()
             for i, lane in enumerate(ls)}
    graph: dict[LaneIndex, list[Edge]] = {index: [] for index in lanes}
    for (a, b, i), lane in lanes.items():
        end, heading = lane.position(lane.length, 0.0), float(lane.heading_at(lane.length))
        for nxt, nxt_lanes in network.graph.get(b, {}).items():
            for j, other in enumerate(nxt_lanes):
                if (np.linalg.norm(other.position(0.0, 0.0) - end) < _JOIN
                        and _heading_gap(float(other.heading_at(0.0)), heading) < _ALIGNED):
                    graph[(a, b, i)].append(Edge((b, nxt, j), float(lane.length), False))
        for j in (i - 1, i + 1):
            side = lanes.get((a, b, j))
            if side is not None and _parallel_neighbours(lane, side):
                graph[(a, b, i)].append(Edge((a, b, j), LANE_CHANGE_COST, True))
    return graph


def _parallel_neighbours(lane: AbstractLane, side: AbstractLane) -> bool:
    """Same heading along the whole lane and one lane width apart (not a taper)."""
    for s in (0.0, lane.length):
        _, lat = side.local_coordinates(lane.position(s, 0.0))
        if abs(abs(lat) - WIDTH) > 0.1 or _heading_gap(
                float(lane.heading_at(s)), float(side.heading_at(s))) > 1e-3:
            return False
    return True


def shortest_route(graph: dict[LaneIndex, list[Edge]], start: LaneIndex,
                   goal: LaneIndex) -> Route:
    """The cheapest lane sequence from `start` to `goal` (both included)."""
    for lane in (start, goal):
        if lane not in graph:
            raise RouteError(f"no lane {lane} in the town")
    tie = count()
    queue: list[tuple[float, int, LaneIndex]] = [(0.0, next(tie), start)]
    best = {start: 0.0}
    parent: dict[LaneIndex, LaneIndex] = {}
    while queue:
        cost, _, lane = heapq.heappop(queue)
        if lane == goal:
            route = [lane]
            while route[-1] != start:
                route.append(parent[route[-1]])
            return tuple(reversed(route))
        if cost > best[lane]:
            continue
        for edge in graph[lane]:
            new = cost + edge.cost
            if new < best.get(edge.to, np.inf):
                best[edge.to], parent[edge.to] = new, lane
                heapq.heappush(queue, (new, next(tie), edge.to))
    raise RouteError(f"no route from {start} to {goal}")


class Planner:
    """Plans routes on one town; the lane graph is built once."""

    def __init__(self, town: Town) -> None:
        self.town = town
        self.graph = lane_graph(town.network)

    def route(self, start: LaneIndex, goal: LaneIndex) -> Route:
        return shortest_route(self.graph, start, goal)

    def between(self, entry: str, exit_: str) -> Route:
        """Route from a named point's entry lane to another's exit lane, e.g. ("S.s", "U.e")."""
        for point, table in ((entry, self.town.entries), (exit_, self.town.exits)):
            if point not in table:
                raise RouteError(f"no point {point!r} on the town; expected one of "
                                 f"{', '.join(sorted(table))}")
        return self.route(self.town.entries[entry], self.town.exits[exit_])
