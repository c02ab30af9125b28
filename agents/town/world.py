"""The town world: a highway-env `Road` on the town map with its signals, and vehicles
that follow routes (lane tracking by `tracking.track`, junction entry times recorded).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from functools import cache
from typing import TYPE_CHECKING, Any, TypeVar, cast

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import LaneIndex, Road
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import RoadObject

from hprl.agents.town.collisions import collision_pairs
from hprl.agents.town.conflicts import Conflicts, junction_conflicts
from hprl.agents.town.idm import QuickIDM
from hprl.agents.town.map import Town, build_town
from hprl.agents.town.routes import Planner, Route
from hprl.agents.town.signals import PLANS, PROTECTED, SignalPlan, opposing, plan_signals
from hprl.agents.town.spatial import Grid
from hprl.agents.town.tracking import lanes_after, next_on_route, track
from hprl.agents.world import EgoVehicle, SignalController, StopLine, Traffic, lane_pose

if TYPE_CHECKING:
    from hprl.agents.town.density import Spawner

_V = TypeVar("_V", bound="RouteFollowing")
_T = TypeVar("_T")


def short_of_line(approach: AbstractLane, gap: float) -> float:
    """s on `approach` of a car's centre with its front bumper `gap` m short of the stop
    line (where drive_straight hands over, a turn starts, a red light stops it)."""
    return float(approach.length - StopLine.LENGTH - Vehicle.LENGTH / 2 - gap)


def merges_first(road: TownRoad, vehicle: RouteFollowing, other: RouteFollowing) -> bool:
    """Whether `vehicle` goes before `other` where their lanes of the link's taper meet:
    one order over the two lanes, so nobody waits in a circle. Once a vehicle's front is
    past where the lanes meet (`Merge.conflict_s`) it has gone: before any vehicle not
    yet there, and in road order among those there. Before that, the one that came onto
    its taper lane first goes first (a vehicle not yet on the taper comes last), ties to
    the lower lane id: the zipper, which lets a car standing on one lane in ahead of the
    stream on the other."""
    def key(v: RouteFollowing) -> tuple[bool, float, int]:
        merge = road.town.merges.get(v.lane_index)
        if merge is None:
            return False, math.inf, 0
        s = float(v.lane.local_coordinates(v.position)[0])
        gone = s + v.LENGTH / 2 >= merge.conflict_s
        return gone, -s if gone else v.on_lane_since, int(v.lane_index[2])

    (gone, a, lane), (other_gone, b, other_lane) = key(vehicle), key(other)
    if gone != other_gone:
        return gone
    return (a, lane) < (b, other_lane)


class TownModel:
    """What never changes on the town: map, route planner, conflict matrices, signal plans.

    Computing it takes ~0.1 s, so envs share one (`town_model()`); nothing mutates it.
    """

    def __init__(self, town: Town) -> None:
        self.town = town
        self.planner = Planner(town)
        self.conflicts: Conflicts = frozenset()
        #: plan kind (`signals.PLANS`) -> junction -> its signal plan
        self.plans: dict[str, dict[str, SignalPlan]] = {kind: {} for kind in PLANS}
        #: approach pairs that face each other at a signalised junction (permissive lefts)
        self.opposing: set[frozenset[LaneIndex]] = set()
        for name, junction in town.junctions.items():
            matrix = junction_conflicts(town, junction)
            self.conflicts |= matrix
            if junction.signalised:
                for kind in PLANS:
                    self.plans[kind][name] = plan_signals(junction, matrix, kind)
                self.opposing |= opposing(junction, matrix)


@cache
def town_model() -> TownModel:
    """The shared model of the town map."""
    return TownModel(build_town())


class TownRoad(Road):
    """A road on the town map with its own vehicles and signal controller.

    `signals.time` is the world clock (advanced by the env's `signals.update`).
    """

    vehicles: list[Vehicle]

    def __init__(self, model: TownModel | None = None,
                 np_random: np.random.Generator | None = None, signal_start: float = 0.0,
                 indexed: bool = True, signal_plan: str = PROTECTED) -> None:
        self.model = model or town_model()
        self.town, self.planner = self.model.town, self.model.planner
        self.conflicts = self.model.conflicts
        super().__init__(network=self.town.network, np_random=np_random,
                         neighbour_vehicles_connected_lanes=True)
        if signal_plan not in self.model.plans:
            raise ValueError(f"unknown signal plan {signal_plan!r}; expected one of: "
                             f"{', '.join(PLANS)}")
        self.signal_plan = signal_plan
        self.signals = SignalController(self, [
            light for plan in self.model.plans[signal_plan].values()
            for light in plan.lights(signal_start)])
        #: the fast paths: spatial index of the searches (`spatial.Grid`), the IDM act
        #: without numpy's scalar clip (`idm.QuickIDM`); False: highway-env's own code
        self.indexed = indexed
        self.grid = Grid(self.network)
        self._grid_stale = True
        self._memo: dict[Callable[[TownRoad], Any], Any] = {}
        self._give_way_lines: dict[LaneIndex, StopLine] = {}
        #: keeps the traffic density (`density.Spawner`), if any
        self.spawner: Spawner | None = None

    def give_way_line(self, index: LaneIndex) -> StopLine:
        """The stop line a car waits at on approach `index` when it must give way (one per
        approach, put on the road only while that car decides: `GiveWayTraffic.act`)."""
        line = self._give_way_lines.get(index)
        if line is None:
            line = self._give_way_lines[index] = StopLine.at_end_of(self, index)
        return line

    def moved(self) -> None:
        """Vehicles were added, removed or moved: re-index before the next search, and
        forget what `memo` computed from them."""
        self._grid_stale = True
        self._memo.clear()

    def memo(self, compute: Callable[[TownRoad], _T]) -> _T:
        """`compute(self)`, computed once until the vehicles next move (`moved`): for what
        every car asks each frame about the others (who approaches which junction)."""
        if compute not in self._memo:
            self._memo[compute] = compute(self)
        return cast(_T, self._memo[compute])

    def _fresh_grid(self) -> Grid:
        if self._grid_stale:
            self.grid.rebuild(self.vehicles)
            self._grid_stale = False
        return self.grid

    def act(self) -> None:
        self.moved()  # positions may have been set by hand since the last step
        super().act()

    def neighbour_vehicles(self, vehicle: Vehicle, lane_index: LaneIndex | None = None
                           ) -> tuple[RoadObject | None, RoadObject | None]:
        """highway-env's leader search (`Road.neighbour_vehicles`: the first searched lane
        a vehicle or object is on gives its s; the nearest ahead and behind win, ties to
        the later one ahead and the earlier one behind), with the vehicles on the searched
        lanes taken from the grid once a frame; objects, which change during `act`, are
        read as they are. A car in the link's taper also waits for the vehicles ahead
        of it on the other lane (`_zipper`)."""
        lane_index = lane_index or vehicle.lane_index
        if not self.indexed or not lane_index:
            front, rear = super().neighbour_vehicles(vehicle, lane_index)
        else:
            front, rear = self._indexed_neighbours(vehicle, lane_index)
        if isinstance(vehicle, TownTraffic) and lane_index == vehicle.lane_index:
            front = self._zipper(vehicle, front)
        return front, rear

    def _zipper(self, car: TownTraffic, front: RoadObject | None) -> RoadObject | None:
        """The leader of a car in the link's taper by the zipper rule (`merges_first`):
        the nearest of what is ahead of it on its lane and the next lane of its route,
        and the vehicles on the other lane that go before it, counted from where the
        lanes meet (`lane_distance_to`). highway-env's search goes by position, so near
        the tip it also returns a car of the other lane that waits for this one: both
        would wait. Without the rule a dense stream on one lane never lets a car
        standing on the other one in."""
        merge = self.town.merges.get(car.lane_index)
        if merge is None:
            return front
        s = car.lane.local_coordinates(car.position)[0]
        own = {car.lane_index, next_on_route(car.route_plan, car.leg)}
        found: list[RoadObject] = [] if front is None else [front]
        if isinstance(front, RouteFollowing) and front.lane_index == merge.partner:
            found = [o for o in self.objects if car.lane.on_lane(o.position)
                     and car.lane.local_coordinates(o.position)[0] > s]
            found += [v for v in self.vehicles if v.lane_index in own and v is not car
                      and car.lane_distance_to(v) > 0]
        found += [v for v in self.vehicles if v.lane_index == merge.partner
                  and merges_first(self, v, car)]
        return min(found, key=car.lane_distance_to, default=None)

    def _indexed_neighbours(self, vehicle: Vehicle, lane_index: LaneIndex
                            ) -> tuple[RoadObject | None, RoadObject | None]:
        """highway-env's search on the grid's candidates."""
        grid = self._fresh_grid()
        connected = self.neighbour_vehicles_connected_lanes
        s = self.network.get_lane(lane_index).local_coordinates(vehicle.position)[0]
        candidates: list[tuple[float, RoadObject]] = [
            *grid.along(lane_index, connected),
            *grid.objects_along(lane_index, connected, self.objects)]
        front = rear = None
        s_front = s_rear = 0.0
        for s_other, other in candidates:
            if other is vehicle:
                continue
            if s <= s_other and (front is None or s_other <= s_front):
                front, s_front = other, s_other
            if s_other < s and (rear is None or s_other > s_rear):
                rear, s_rear = other, s_other
        return front, rear

    def step(self, dt: float) -> None:
        """Step every vehicle and check collisions (`Road.step`'s, on nearby pairs when
        indexed); traffic at the end of its route leaves the map (the sinks have no
        successor, and cars driving on past a lane's end lose their leader), and the
        spawner, if any, starts new cars at the entries."""
        if self.indexed:
            for vehicle in self.vehicles:
                vehicle.step(dt)
            self.moved()
            for vehicle, other in collision_pairs(self.vehicles, self.objects, dt):
                vehicle.handle_collisions(other, dt)
        else:
            super().step(dt)
        self.vehicles = [v for v in self.vehicles
                         if not (isinstance(v, TownTraffic) and v.arrived())]
        if self.spawner is not None:
            self.spawner.refill()
        self.moved()

    def add(self, cls: type[_V], route: Route, s: float, speed: float, lat: float = 0.0,
            heading_error: float = 0.0, leg: int = 0, **kwargs: Any) -> _V:
        """Put a route-following vehicle on `route[leg]` at lane coordinates (s, lat)."""
        position, heading = lane_pose(self.network.get_lane(route[leg]), s, lat, heading_error)
        vehicle = cls(self, position, heading, speed, **kwargs)
        vehicle.follow(route, leg)
        self.vehicles.append(vehicle)
        self.moved()
        return vehicle


class RouteFollowing(Vehicle):
    """A vehicle on a route: tracked lane, route progress, and the times it arrived at and
    entered each junction (for priority: `priority.rivals`)."""

    #: m, front bumper to the stop line from where a vehicle has arrived at its junction
    #: (ours: IDM traffic that gives way stands with its centre DISTANCE_WANTED = 10 m
    #: behind the line object, its front ~7.3 m short; drive_straight hands over 2 m short)
    ARRIVAL = 10.0

    road: TownRoad
    route_plan: Route
    leg: int

    @property
    def direction(self) -> np.ndarray:
        """highway-env's (cos, sin) of the heading, kept while the heading is the same
        object (IDM asks for it, and for `velocity`, several times a frame; a float is
        replaced, never changed, when the car turns); read-only, so no caller can alter
        the kept one."""
        kept: tuple[float, np.ndarray] | None = self.__dict__.get("_direction")
        if kept is None or kept[0] is not self.heading:
            value = super().direction
            value.flags.writeable = False
            kept = self.__dict__["_direction"] = (self.heading, value)
        return kept[1]

    @property
    def velocity(self) -> np.ndarray:
        """highway-env's speed times direction, kept like `direction`."""
        kept: tuple[float, float, np.ndarray] | None = self.__dict__.get("_velocity")
        if kept is None or kept[0] is not self.speed or kept[1] is not self.heading:
            value = super().velocity
            value.flags.writeable = False
            kept = self.__dict__["_velocity"] = (self.speed, self.heading, value)
        return kept[2]

    def follow(self, route: Route, leg: int = 0) -> None:
        """Start following `route` from `route[leg]` (where the vehicle is)."""
        self.route_plan, self.leg = tuple(route), leg
        #: junction name -> world time [s] the vehicle first came within ARRIVAL of its
        #: stop line / its front bumper first crossed the line into the box
        self.arrived_at: dict[str, float] = {}
        self.entered: dict[str, float] = {}
        #: junctions it entered with its light red: it ran the red (`priority.rivals`)
        self.ran_red: set[str] = set()
        self.lane_index = route[leg]
        self.lane = self.road.network.get_lane(self.lane_index)
        #: world time [s] it came onto the lane it is on (the order in a taper: `merges_first`)
        self.on_lane_since = float(self.road.signals.time)

    def arrived(self) -> bool:
        """On the route's last lane, within a car length of its end."""
        if self.lane_index != self.route_plan[-1]:
            return False
        s = self.lane.local_coordinates(self.position)[0]
        return bool(s >= self.lane.length - self.LENGTH)

    def to_stop_line(self) -> float:
        """m from the front bumper to the stop line of the approach lane it is on (negative
        past it); inf off the approaches."""
        if self.lane_index not in self.road.town.by_approach:
            return float("inf")
        return short_of_line(self.lane, 0.0) - float(
            self.lane.local_coordinates(self.position)[0])

    def on_state_update(self) -> None:
        before = self.lane_index
        self.lane_index, self.leg = track(self.road.network, self.route_plan, self.leg,
                                          self.lane_index, self.position, self.heading,
                                          self.road.town.passing)
        self.lane = self.road.network.get_lane(self.lane_index)
        now, town = self.road.signals.time, self.road.town
        if self.lane_index != before:
            self.on_lane_since = float(now)
        inside = town.by_connector.get(self.lane_index)
        junction = inside[0] if inside is not None else town.by_approach.get(self.lane_index)
        if junction is None:
            return
        to_line = self.to_stop_line()  # inf on a connector
        if (inside is not None or to_line <= 0.0) and junction.name not in self.entered:
            self.entered[junction.name] = now  # the box begins at the stop line
            approach = self.lane_index if inside is None else inside[1].approach
            if self.road.signals.state_for(approach) == "red":
                self.ran_red.add(junction.name)
        if inside is not None or to_line <= self.ARRIVAL:
            self.arrived_at.setdefault(junction.name, now)


class TownEgo(RouteFollowing, EgoVehicle):
    """The agent's `Control`-driven car on a route."""


class TownTraffic(QuickIDM, RouteFollowing, Traffic):
    """IDM traffic on a route (steers along the route's lanes, segment by segment). In the
    link's taper highway-env's leader search goes by position, so a car follows the one
    ahead on the lane it merges with (tests/test_town_traffic.py)."""

    #: lanes of the route ahead of its own that `lane_distance_to` measures along: the
    #: leader search looks one lane past the lane it searches, the next one's included
    ROUTE_AHEAD = 2

    def lane_distance_to(self, other: RoadObject, lane: AbstractLane | None = None) -> float:
        """highway-env's signed distance to `other` along this car's lane (centre to
        centre), but along the route for an object on one of the next ROUTE_AHEAD lanes
        of its route, and from where the lanes meet for a vehicle on the lane its lane
        merges with (`TownRoad._zipper`). In its own lane's frame a car that drives off on
        the exit lane of a turn moves across the frame and reads as standing a few metres
        ahead: IDM, which gets it as the leader from the connector's search, would wait
        behind it for good."""
        if lane is not None or other is None or other.lane_index == self.lane_index:
            return cast(float, super().lane_distance_to(other, lane))
        s = float(self.lane.local_coordinates(self.position)[0])
        merge = self.road.town.merges.get(self.lane_index)
        if merge is not None and other.lane_index == merge.partner:
            return max(cast(float, super().lane_distance_to(other)),
                       merge.conflict_s - s + other.LENGTH / 2)
        offset = float(self.lane.length) - s
        for index in itertools.islice(lanes_after(self.route_plan, self.leg), self.ROUTE_AHEAD):
            ahead = self.road.network.get_lane(index)
            if other.lane_index == index:
                return offset + float(ahead.local_coordinates(other.position)[0])
            offset += float(ahead.length)
        return cast(float, super().lane_distance_to(other))

    def follow(self, route: Route, leg: int = 0) -> None:
        super().follow(route, leg)
        self.target_lane_index = route[leg]
        # highway-env's ControlledVehicle consumes one lane per road segment.
        segments: dict[tuple[str, str], LaneIndex] = {}
        for lane in route[leg:]:
            segments[lane[:2]] = lane
        self.route = list(segments.values())
