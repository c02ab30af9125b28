"""A uniform grid over the town for highway-env's O(n²) leader search, with its semantics.

highway-env's `Road.neighbour_vehicles` tests every vehicle and object against every lane
it searches: at 120 cars that was most of a step. Each lane knows the cells its `on_lane`
region can touch (computed once from its geometry, padded), and once per frame each
vehicle is listed with the lanes of its cell, so the leader search runs highway-env's own
code on only the vehicles in a lane's cells: a superset of what can match, visited in the
road's order, so results, ties included, are highway-env's. (The other O(n²) pass,
collisions, is `collisions.collision_pairs`.)
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from functools import cache

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import LaneIndex, RoadNetwork
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Landmark, RoadObject

Cell = tuple[int, int]
#: what a leader search is asked: the lane, and whether connected lanes are searched too
Search = tuple[LaneIndex, bool]

#: m, side of a grid cell (ours: about two car lengths; a lane of 100 m touches ~20 cells)
CELL = 10.0
#: m, highway-env's `on_lane` margin in the leader search, and its longitudinal reach
#: (`AbstractLane.VEHICLE_LENGTH` before and after the lane)
SEARCH_MARGIN = 1.0
#: m between samples along a lane when its cells are computed
SAMPLE_STEP = 1.0


def _cells_around(point: np.ndarray, radius: float) -> set[Cell]:
    """Cells of every point within `radius` (a square, so a superset) of `point`."""
    lo = np.floor((point - radius) / CELL).astype(int)
    hi = np.floor((point + radius) / CELL).astype(int)
    return {(i, j) for i in range(lo[0], hi[0] + 1) for j in range(lo[1], hi[1] + 1)}


def lane_cells(lane: AbstractLane) -> frozenset[Cell]:
    """Every cell a point `lane.on_lane(point, margin=SEARCH_MARGIN)` accepts can lie in:
    samples along the centre line (extended by the lane's longitudinal reach), each
    padded by the half width plus the margin plus half a sample step."""
    reach = AbstractLane.VEHICLE_LENGTH
    cells: set[Cell] = set()
    for s in np.arange(-reach, lane.length + reach + SAMPLE_STEP, SAMPLE_STEP):
        radius = float(lane.width_at(s)) / 2 + SEARCH_MARGIN + SAMPLE_STEP
        cells |= _cells_around(np.asarray(lane.position(s, 0.0)), radius)
    return frozenset(cells)


@cache
def lanes_by_cell(network: RoadNetwork) -> dict[Cell, tuple[int, ...]]:
    """Cell -> ids of the network's lanes whose `lane_cells` hold it (once per network)."""
    found: dict[Cell, list[int]] = defaultdict(list)
    for ends in network.graph.values():
        for lanes in ends.values():
            for lane in lanes:
                for cell in lane_cells(lane):
                    found[cell].append(id(lane))
    return {cell: tuple(ids) for cell, ids in found.items()}


def search_lanes(network: RoadNetwork, index: LaneIndex, connected: bool
                 ) -> list[tuple[AbstractLane, float]]:
    """(lane, offset into `index`'s frame) of each lane `Road.neighbour_vehicles` searches
    for `index`, in its order: the lane; with connected lanes on, the next lanes, then the
    previous ones (same lane id, else the first)."""
    _from, _to, _id = index
    lane = network.get_lane(index)
    lanes: list[tuple[AbstractLane, float]] = [(lane, 0.0)]
    if connected:
        for nxt in network.graph.get(_to, {}).values():
            if nxt:
                lanes.append((nxt[_id] if _id < len(nxt) else nxt[0], float(lane.length)))
        for to_dict in network.graph.values():
            prev = to_dict.get(_from)
            if prev:
                back = prev[_id] if _id < len(prev) else prev[0]
                lanes.append((back, -float(back.length)))
    return lanes


class Grid:
    """Each lane's candidate vehicles (those in its cells) for one frame; the lanes of
    each cell cached for the network's life."""

    def __init__(self, network: RoadNetwork) -> None:
        self.network = network
        self._search: dict[Search, list[tuple[AbstractLane, float]]] = {}
        self.vehicles: list[Vehicle] = []
        self._candidates: dict[int, list[int]] = {}
        self._members: dict[int, list[tuple[int, float]]] = {}
        self._along: dict[Search, list[tuple[float, Vehicle]]] = {}
        self._objects: dict[Search, dict[int, tuple[RoadObject, bytes, float | None]]] = {}

    def rebuild(self, vehicles: Sequence[Vehicle]) -> None:
        """Give each lane the `vehicles` in its cells, in their order."""
        self.vehicles = list(vehicles)
        self._members, self._along = {}, {}
        candidates: dict[int, list[int]] = defaultdict(list)
        if self.vehicles:
            lanes = lanes_by_cell(self.network)
            cells = np.floor(np.array([v.position for v in self.vehicles]) / CELL).astype(int)
            for k, (i, j) in enumerate(cells.tolist()):
                for lane in lanes.get((i, j), ()):
                    candidates[lane].append(k)
        self._candidates = dict(candidates)

    def on_lane(self, lane: AbstractLane) -> list[tuple[int, float]]:
        """(position in `vehicles`, s on `lane`) of every vehicle that
        `lane.on_lane(·, margin=SEARCH_MARGIN)` accepts, in road order; once a frame."""
        members = self._members.get(id(lane))
        if members is None:
            members = []
            for k in self._candidates.get(id(lane), ()):
                vehicle = self.vehicles[k]
                s, lat = lane.local_coordinates(vehicle.position)
                if lane.on_lane(vehicle.position, s, lat, margin=SEARCH_MARGIN):
                    members.append((k, s))
            self._members[id(lane)] = members
        return members

    def along(self, index: LaneIndex, connected: bool) -> list[tuple[float, Vehicle]]:
        """(s in `index`'s frame, vehicle) of every vehicle on a lane `search_lanes` gives
        (s from the first such lane), in road order; once a frame."""
        key = (index, connected)
        found = self._along.get(key)
        if found is None:
            first: dict[int, float] = {}  # road position -> s in the lane's frame
            for lane, offset in self.search(index, connected):
                for k, s_other in self.on_lane(lane):
                    first.setdefault(k, s_other + offset)
            found = self._along[key] = [(first[k], self.vehicles[k]) for k in sorted(first)]
        return found

    def objects_along(self, index: LaneIndex, connected: bool,
                      objects: Sequence[RoadObject]) -> list[tuple[float, RoadObject]]:
        """(s in `index`'s frame, object) of each of `objects` but landmarks that the
        first searched lane whose `on_lane(·, margin=SEARCH_MARGIN)` accepts it gives, in
        their order; each object's s cached while it stays where it is (objects rarely
        move, but come and go during a frame)."""
        key = (index, connected)
        known = self._objects.get(key)
        if known is None:
            known = self._objects[key] = {}
        found: list[tuple[float, RoadObject]] = []
        for obj in objects:
            if isinstance(obj, Landmark):
                continue
            where = np.asarray(obj.position, dtype=float).tobytes()
            cached = known.get(id(obj))
            if cached is None or cached[0] is not obj or cached[1] != where:
                cached = known[id(obj)] = (obj, where, self._object_s(key, obj))
            if cached[2] is not None:
                found.append((cached[2], obj))
        return found

    def _object_s(self, key: Search, obj: RoadObject) -> float | None:
        for lane, offset in self.search(*key):
            s, lat = lane.local_coordinates(obj.position)
            if lane.on_lane(obj.position, s, lat, margin=SEARCH_MARGIN):
                return float(s + offset)
        return None

    def search(self, index: LaneIndex, connected: bool) -> list[tuple[AbstractLane, float]]:
        """`search_lanes`, cached for the network's life."""
        key = (index, connected)
        found = self._search.get(key)
        if found is None:
            found = self._search[key] = search_lanes(self.network, index, connected)
        return found
