"""Town traffic that obeys the rules: IDM on a route, stopping at red (the signal's stop
line) and giving way at a junction by the same priority rule the ego's perception uses.

Giving way works like a light: while a conflicting vehicle that may move has priority
(`priority.junction_signals`), a non-solid `StopLine` sits at the end of the car's approach
lane for its own leader search only, so IDM brakes to a stop there. A car already in the
junction box does not stop (it entered first, so it has priority over later entrants).
"""

from __future__ import annotations

import math
from typing import Any

from highway_env.road.road import LaneIndex
from highway_env.vehicle.kinematics import Vehicle

from hprl.agents.town.priority import junction_signals, movement_ahead, rivals
from hprl.agents.town.world import TownRoad, TownTraffic
from hprl.agents.world import RedLightRunner, StopLine


def by_lane(road: TownRoad) -> dict[LaneIndex, list[Vehicle]]:
    """Lane -> the vehicles on it, in road order (once a frame: `TownRoad.memo`)."""
    found: dict[LaneIndex, list[Vehicle]] = {}
    for vehicle in road.vehicles:
        found.setdefault(vehicle.lane_index, []).append(vehicle)
    return found


class GiveWayTraffic(TownTraffic):
    """`TownTraffic` that waits at the stop line for vehicles with priority, and while its
    exit lane has no room for it (it never blocks the junction box: a car stuck in the box
    would hold up every movement it crosses)."""

    #: m of free exit lane a car needs before it enters the box: its length and IDM's
    #: standstill distance
    EXIT_ROOM = TownTraffic.LENGTH + TownTraffic.DISTANCE_WANTED

    def act(self, action: dict[str, float] | str | None = None) -> None:
        objects = self.road.objects
        if self.to_stop_line() <= 0.0:
            # past its line (or not before one) it goes on: a light that turned while
            # its front crossed no longer holds it (its line still lies ahead of the
            # car's centre), it clears the box it has entered, first, as its rivals see
            light = self.road.signals.light_for(self.lane_index)
            if light is not None and light.stop_line in objects:
                self.road.objects = [o for o in objects if o is not light.stop_line]
        elif (line := self._give_way_line()) is not None:
            self.road.objects = [*objects, line]
        try:
            super().act(action)
        finally:
            self.road.objects = objects

    def _give_way_line(self) -> StopLine | None:
        """The stop line to wait at now, short of its line, or None (its turn). In the box
        it waits only for a rival that goes first and entered the box before it: a later
        one (a red-light runner goes first) brakes behind it, and had it waited there the
        two stood in the box for good (red_light_runner seed 40001)."""
        if self.lane_index in self.road.town.by_connector:
            junction = self.road.town.by_connector[self.lane_index][0].name
            mine = self.entered.get(junction, math.inf)
            if all(first or other.entered.get(junction, math.inf) >= mine
                   for other, first in rivals(self.road, self)):
                return None
            return self.road.give_way_line(self.lane_index)
        in_junction, priority_ego, priority_other = junction_signals(self.road, self)
        if not (in_junction and priority_other > priority_ego) and self._exit_has_room():
            return None
        return self.road.give_way_line(self.lane_index)

    def _exit_has_room(self) -> bool:
        """Whether the exit lane of its movement has EXIT_ROOM free at its start."""
        ahead = movement_ahead(self.road, self)
        if ahead is None:
            return True
        exit_lane = self.road.network.get_lane(ahead[1].exit)
        return all(float(exit_lane.local_coordinates(v.position)[0]) - v.LENGTH / 2
                   >= self.EXIT_ROOM for v in self.road.memo(by_lane).get(ahead[1].exit, ())
                   if v is not self)


class BrakingTraffic(GiveWayTraffic):
    """`GiveWayTraffic` that slows to `brake_to` m/s from world time `brake_at` s (IDM brakes
    at up to its ACC_MAX, 6 m/s²) until `release_at` s, then drives on at the speed it
    had: a lead the ego cannot follow blindly, but not one that blocks the road for good."""

    def __init__(self, *args: Any, brake_at: float = 0.0, brake_to: float = 0.0,
                 release_at: float = float("inf"), **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.brake_at, self.brake_to, self.release_at = brake_at, brake_to, release_at
        self.cruise = float(self.target_speed)

    def act(self, action: dict[str, float] | str | None = None) -> None:
        now = self.road.signals.time
        if self.brake_at <= now < self.release_at:
            self.target_speed = self.brake_to
        elif now >= self.release_at:
            self.target_speed = self.cruise
        super().act(action)


class TownRedLightRunner(RedLightRunner, TownTraffic):
    """Route-following traffic that does not see stop lines, so it runs red lights (the
    paper's crossing vehicle that runs its red; `priority.runs_red` sees it coming)."""
