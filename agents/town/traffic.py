"""Town traffic that obeys the rules: IDM on a route, stopping at red (the signal's stop
line) and giving way at a junction by the same priority rule the ego's perception uses.

Giving way works like a light: while a conflicting vehicle that may move has priority
(`priority.junction_signals`), a non-solid `StopLine` sits at the end of the car's approach
lane for its own leader search only, so IDM brakes to a stop there. A car already in the
junction box does not stop (it entered first, so it has priority over later entrants).
"""

from __future__ import annotations

from typing import Any

from highway_env.road.road import LaneIndex

from hprl.agents.town.priority import junction_signals
from hprl.agents.town.world import TownTraffic
from hprl.agents.world import StopLine


class GiveWayTraffic(TownTraffic):
    """`TownTraffic` that waits at the stop line for vehicles with priority."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._lines: dict[LaneIndex, StopLine] = {}

    def act(self, action: dict[str, float] | str | None = None) -> None:
        line = self._give_way_line()
        if line is None:
            super().act(action)
            return
        self.road.objects.append(line)
        try:
            super().act(action)
        finally:
            self.road.objects.remove(line)

    def _give_way_line(self) -> StopLine | None:
        """The stop line to wait at now, or None (not before a junction, or priority)."""
        index = self.lane_index
        if index not in self.road.town.by_approach:
            return None
        lane = self.road.network.get_lane(index)
        stop_s = float(lane.length) - StopLine.LENGTH
        if lane.local_coordinates(self.position)[0] + self.LENGTH / 2 > stop_s:
            return None  # past the line: go on
        in_junction, priority_ego, priority_other = junction_signals(self.road, self)
        if not (in_junction and priority_other > priority_ego):
            return None
        if index not in self._lines:
            self._lines[index] = StopLine(self.road, lane.position(stop_s, 0.0),
                                          float(lane.heading_at(stop_s)))
        return self._lines[index]


class BrakingTraffic(TownTraffic):
    """`TownTraffic` that slows to `brake_to` m/s from world time `brake_at` s on (IDM
    brakes at up to its ACC_MAX, 6 m/s²): a lead the ego cannot follow blindly."""

    def __init__(self, *args: Any, brake_at: float = 0.0, brake_to: float = 0.0,
                 **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.brake_at, self.brake_to = brake_at, brake_to

    def act(self, action: dict[str, float] | str | None = None) -> None:
        if self.road.signals.time >= self.brake_at:
            self.target_speed = self.brake_to
        super().act(action)
