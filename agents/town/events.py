"""Scenario events on the town, scheduled in world time: what the paper's Table 2 scenarios
do to the ego beyond traffic.

- `ControlLoss` (the control-loss scenario): at `at` s the ego's heading is kicked by
  `heading` rad and it slips `slip` m sideways (+: to its right), and for `lost` s its
  controls do nothing (it coasts, wheels straight).
- `ObstacleAt` (obstacle ahead, with and without prior action): a static obstacle, the size
  of a car, on lane `lane` at `s` m, on the road from `at` s (0: from the start, so the
  ego sees it from afar; later: it appears in the ego's path mid-run).

A scenario describes them as data (`parse_events`: dicts with a "kind"), an env takes
them as `TownEnv(config={"events": [...]})`, and `Schedule` applies each once when the
world clock passes its time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from highway_env.road.road import LaneIndex
from highway_env.vehicle.objects import Obstacle

from hprl.agents.control import Control
from hprl.agents.town.world import TownEgo, TownRoad


@dataclass(frozen=True)
class ControlLoss:
    at: float  # s, world time
    heading: float = 0.0  # rad added to the ego's heading (+: clockwise, to its right)
    slip: float = 0.0  # m the ego is moved sideways (+: to its right)
    lost: float = 0.0  # s its controls do nothing


@dataclass(frozen=True)
class ObstacleAt:
    lane: LaneIndex
    s: float  # m along the lane
    at: float = 0.0  # s, world time it appears


Event = ControlLoss | ObstacleAt
#: s: the world clock adds 1/15 s a frame, so 15 frames make 0.9999999999999999 s
TIME_TOLERANCE = 1e-9
KINDS: dict[str, type[ControlLoss] | type[ObstacleAt]] = {
    "control_loss": ControlLoss, "obstacle": ObstacleAt}


class EventError(ValueError):
    """A scenario event that cannot be built (unknown kind, missing or bad field)."""


def parse_events(items: Sequence[Mapping[str, Any] | Event]) -> list[Event]:
    """Events from their descriptions: {"kind": "control_loss", "at": 3.0, ...} or
    {"kind": "obstacle", "lane": ["L.a", "L.b", 0], "s": 80.0, "at": 0.0}."""
    events: list[Event] = []
    for item in items:
        if isinstance(item, ControlLoss | ObstacleAt):
            events.append(item)
            continue
        args = dict(item)
        kind = args.pop("kind", None)
        if kind not in KINDS:
            raise EventError(f"event {dict(item)}: kind must be one of {', '.join(KINDS)}")
        cls = KINDS[kind]
        names = {f.name for f in fields(cls)}
        if unknown := set(args) - names:
            raise EventError(f"{kind} event: unknown field(s) {', '.join(sorted(unknown))}; "
                             f"expected {', '.join(sorted(names))}")
        if "lane" in args:
            args["lane"] = tuple(args["lane"])
        try:
            event = cls(**args)
        except TypeError as err:
            raise EventError(f"{kind} event: {err}") from None
        if event.at < 0 or not np.isfinite(event.at):
            raise EventError(f"{kind} event: at must be a time >= 0 s, not {event.at}")
        events.append(event)
    return events


class Schedule:
    """Applies events once when the world clock passes their time."""

    def __init__(self, road: TownRoad, ego: TownEgo, events: Sequence[Event]) -> None:
        self.road, self.ego = road, ego
        self.pending = sorted(events, key=lambda e: e.at)
        self.lost_until = -np.inf
        for event in self.pending:
            if isinstance(event, ObstacleAt):
                road.network.get_lane(event.lane)  # KeyError now, not mid-run
        self.apply()

    def apply(self) -> None:
        """Apply every event whose time has come (call after each policy step)."""
        now = self.road.signals.time + TIME_TOLERANCE
        while self.pending and self.pending[0].at <= now:
            event = self.pending.pop(0)
            if isinstance(event, ObstacleAt):
                lane = self.road.network.get_lane(event.lane)
                self.road.objects.append(Obstacle(self.road, lane.position(event.s, 0.0),
                                                  float(lane.heading_at(event.s))))
            else:
                self._lose_control(event)
        self.road.moved()

    def _lose_control(self, event: ControlLoss) -> None:
        ego = self.ego
        right = np.array([-np.sin(ego.heading), np.cos(ego.heading)])  # y points south
        ego.position = ego.position + event.slip * right
        ego.heading = float(ego.heading + event.heading)
        self.lost_until = self.road.signals.time + event.lost
        if event.lost > 0:
            ego.control = Control()

    def lost(self) -> bool:
        """Whether the ego's controls do nothing now (what it is sent is ignored)."""
        return bool(self.road.signals.time + TIME_TOLERANCE < self.lost_until)
