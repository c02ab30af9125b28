"""Traffic density: N rule-abiding cars on random routes, kept at N by respawning at the
map's edge.

`Spawner(road, count)` places `count` `GiveWayTraffic` cars (they stop at red and give
way at junctions) on random routes between the town's boundary points (`Town.boundary`),
spread over the lanes those routes use outside the junction boxes, each at a speed from
which IDM can stop behind the car ahead and, on an approach, at its stop line. A car that
reaches its exit leaves the map (`TownRoad.step`); `refill()` then starts a new one at the
start of a random boundary entry lane as soon as that lane's start is clear. The routes
use 5,280 m of lane outside the junction boxes: at 120 cars that is one car per 44 m, a
quarter of the jam density of highway-env's IDM (cars stop 10 m apart, centre to
centre); at most 440 cars fit CLEARANCE apart, and `populate` places no more.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from highway_env.road.road import LaneIndex
from highway_env.vehicle.kinematics import Vehicle

from hprl.agents.town.routes import Route
from hprl.agents.town.traffic import GiveWayTraffic
from hprl.agents.town.world import TownRoad, short_of_line

#: m, least centre distance between a new car and a vehicle heading the same way (ours:
#: IDM's 10 m standstill distance plus 2 m)
CLEARANCE = 12.0
#: m, least centre distance to any vehicle (a car's width and 1 m: cars side by side on
#: neighbouring lanes, 4 m apart, are fine)
APART = 3.0
#: m kept free of new cars around the `around` vehicles (ours: the ego's emergency stop
#: from 15 m/s, 14 m, twice, plus a car length)
AROUND = 35.0
#: rad, headings closer than this count as the same way
SAME_WAY = 0.5
#: m/s², the deceleration a placed car's speed is chosen to stop with (IDM's comfortable
#: braking, highway-env's COMFORT_ACC_MIN)
STOP_DECEL = 5.0
#: s, IDM's time headway (highway-env's TIME_WANTED): a placed car's speed keeps it
#: behind the car ahead
HEADWAY = 1.5
#: draws of a place for one car before `populate` gives the car up (ours)
MAX_DRAWS = 200


class Spawner:
    """Keeps `count` traffic cars on the town; placement is drawn from `road.np_random`,
    so a seeded road gives the same traffic."""

    def __init__(self, road: TownRoad, count: int, around: Sequence[Vehicle] = ()) -> None:
        """`around`: vehicles no car is placed within AROUND m of (the ego, its lead)."""
        if count < 0:
            raise ValueError(f"vehicles must be >= 0, not {count}")
        self.road, self.count = road, count
        self.around = list(around)
        town = road.town
        self.routes = [road.planner.between(entry, exit_) for entry in town.boundary
                       for exit_ in town.boundary if exit_ != entry]
        self.entries = [town.entries[name] for name in town.boundary]
        #: lanes a car may be placed on (outside the junction boxes), and the routes
        #: through each
        self.through: dict[LaneIndex, list[Route]] = {}
        for route in self.routes:
            for lane in route:
                if lane not in town.by_connector:
                    self.through.setdefault(lane, []).append(route)
        self.lanes = sorted(self.through)

    def traffic(self) -> list[GiveWayTraffic]:
        return [v for v in self.road.vehicles if isinstance(v, GiveWayTraffic)]

    def populate(self) -> int:
        """Place the missing cars, then give each the speed it can stop from (`_settle`);
        how many were placed. Places are drawn as N points with gaps of at least CLEARANCE
        on the town's lanes laid end to end (uniform among such layouts; N at most what
        the lanes hold that far apart); a place that is not `_clear` of cars on other lanes
        is drawn again anywhere, up to MAX_DRAWS times (a car is left out where none is
        found)."""
        rng = self.road.np_random
        lengths = np.array([self.road.network.get_lane(lane).length for lane in self.lanes])
        total = float(lengths.sum())
        # no more than fit CLEARANCE apart: the rest start later (`refill`)
        missing = min(self.count - len(self.traffic()), int(total // CLEARANCE))
        free = total - missing * CLEARANCE
        spread = np.sort(rng.uniform(0.0, free, missing)) + CLEARANCE * np.arange(missing)
        ends = np.cumsum(lengths)
        placed: list[GiveWayTraffic] = []
        for x in spread:
            k = min(int(np.searchsorted(ends, x, side="right")), len(self.lanes) - 1)
            place = (self.lanes[k], float(x - (ends[k] - lengths[k])))
            for _ in range(MAX_DRAWS):
                if self._clear(*place):
                    placed.append(self._add(*place))
                    break
                k = int(rng.integers(len(self.lanes)))
                place = (self.lanes[k], float(rng.uniform(0.0, lengths[k])))
        for car in placed:
            self._settle(car)
        return len(placed)

    def refill(self) -> None:
        """Start a car at each clear entry while cars are missing, on a random route from
        there (entries in a random order, one car each a frame)."""
        missing = self.count - len(self.traffic())
        rng = self.road.np_random
        for entry in rng.permutation(len(self.entries))[:missing]:
            start = self.entries[int(entry)]
            if self._clear(start, 0.0):
                self._settle(self._add(start, 0.0))

    def _clear(self, index: LaneIndex, s: float) -> bool:
        """Whether a car at `s` on `index` is APART from every vehicle, CLEARANCE from
        those heading its way, and a car length short of a stop line."""
        lane = self.road.network.get_lane(index)
        if index in self.road.town.by_approach and s > short_of_line(lane, Vehicle.LENGTH / 2):
            return False  # at or past the stop line
        point, heading = lane.position(s, 0.0), float(lane.heading_at(s))
        if any(np.linalg.norm(v.position - point) < AROUND for v in self.around):
            return False
        others = self.road.vehicles
        if not others:
            return True
        d = np.linalg.norm(np.array([v.position for v in others]) - point, axis=1)
        turn = np.array([v.heading for v in others]) - heading
        same_way = np.abs((turn + np.pi) % (2 * np.pi) - np.pi) < SAME_WAY
        return not bool(np.any((d < APART) | ((d < CLEARANCE) & same_way)))

    def _add(self, lane: LaneIndex, s: float) -> GiveWayTraffic:
        """A car at rest at `s` on `lane`, on a random route through the lane, cruising at
        its lanes' limits."""
        routes = self.through[lane]
        route = routes[int(self.road.np_random.integers(len(routes)))]
        return self.road.add(GiveWayTraffic, route, s, 0.0, leg=route.index(lane),
                             target_speed=self.road.network.get_lane(lane).speed_limit)

    def _settle(self, car: GiveWayTraffic) -> None:
        """The speed IDM keeps behind the car's leader (standstill gap plus a time headway)
        and can stop from, comfortably, behind it and, on an approach, at the stop line."""
        room = np.inf
        front, _ = self.road.neighbour_vehicles(car, car.lane_index)
        if front is not None:
            room = car.lane_distance_to(front) - car.DISTANCE_WANTED
        room = max(float(min(room, car.to_stop_line())), 0.0)
        car.speed = float(min(car.lane.speed_limit, np.sqrt(2 * STOP_DECEL * room),
                              room / HEADWAY))
