"""The paper's Table 2 scenarios on the town, and the route task, as data.

A scenario is a mission (start and goal on the town map), what happens on the way (town
events: `town/events.py`) and traffic density; it succeeds when the ego reaches the goal
without a collision or leaving the road. Which properties
of the spec and which agents it exercises are stated beside it, as Table 2 does (the
agents follow from the mission: `mission.tasks_of`). Placement is randomised from the
episode's seed: the ego starts anywhere on its first lane (drive_straight's start
distribution), and each range `[lo, hi]` in an event is drawn per episode.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hprl.agents.town.events import Event, parse_events
from hprl.agents.town.signals import PERMISSIVE, PROTECTED
from hprl.agents.town.world import town_model

#: The route task's default traffic (ours: one car per 132 m of the town's 5,280 m of
#: lane outside the junction boxes, so that `hprl run`'s defaults take minutes on 2
#: cores; the paper's route tasks spawn 120 vehicles, `--vehicles 120`: one per 44 m)
ROUTE_VEHICLES = 40


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str  # Table 2's situation
    #: (start, goal) named points; None: drawn per episode from the town's boundary
    #: points (`Town.boundary`: the route task)
    route: tuple[str, str] | None
    properties: tuple[str, ...]  # the spec's properties it exercises
    vehicles: int = 0
    #: event descriptions (`events.parse_events`); a [lo, hi] list is drawn per episode
    events: tuple[Mapping[str, Any], ...] = ()
    #: drive_straight start options: the route lane to start on
    leg: int = 0
    #: the lane the route must use (the mission planner's prior action)
    via: tuple[str, str, int] | None = None
    #: the signalised junction's plan (`town.signals.PLANS`)
    signal_plan: str = PROTECTED
    #: m into the start lane where the ego starts, a [lo, hi] range (None: anywhere)
    start_s: tuple[float, float] | None = None

    def draw(self, rng: np.random.Generator) -> tuple[tuple[str, str], list[Event]]:
        """The episode's (start, goal) and its events, ranges drawn."""
        if self.route is None:
            start, goal = (str(x) for x in rng.choice(town_model().town.boundary, 2,
                                                      replace=False))
        else:
            start, goal = self.route
        events = [{k: _draw(v, rng) for k, v in e.items()} for e in self.events]
        return (start, goal), parse_events(events)


def _draw(value: Any, rng: np.random.Generator) -> Any:
    """A [lo, hi] pair of numbers drawn uniformly; anything else as it is."""
    if (isinstance(value, list) and len(value) == 2
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in value)):
        return float(rng.uniform(value[0], value[1]))
    return value


_LINK_0 = ["L.a", "L.b", 0]

SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("control_loss", "control loss: the ego's heading is kicked and it slips "
             "sideways, then it must recover its lane", ("S.w", "U.e"),
             ("lat_distance", "lon_distance"),
             events=({"kind": "control_loss", "at": [2.0, 6.0], "heading": [-0.5, 0.5],
                      "slip": [-0.5, 0.5], "lost": 0.4},)),
    Scenario("lead_braking", "lead vehicle sudden braking ahead of the ego",
             ("S.w", "U.e"), ("lon_distance",),
             events=({"kind": "lead_brakes", "gap": [18.0, 30.0], "at": [2.0, 5.0],
                      "brake_to": 0.0, "hold": 6.0, "speed": [6.0, 10.0]},)),
    Scenario("obstacle_known", "obstacle ahead with prior action: a stopped car on the "
             "link's left lane from the start; the mission plans the right lane",
             ("S.w", "U.e"), ("lon_distance", "lane_clearance"), via=("L.a", "L.b", 1),
             events=({"kind": "obstacle", "lane": _LINK_0, "s": [60.0, 90.0], "at": 0.0},)),
    Scenario("obstacle_sudden", "obstacle ahead without prior action: a stopped car "
             "appears 30-45 m ahead of the ego on the link; the ego stops short of it, then "
             "changes lanes around it", ("S.w", "U.e"),
             ("lon_distance", "lane_clearance", "lat_distance"), leg=4, start_s=(0.0, 20.0),
             events=({"kind": "obstacle_ahead", "ahead": [30.0, 45.0], "at": [1.0, 2.0]},)),
    Scenario("lane_change_slow_lead", "lane change around a slow lead: a lead on the "
             "link's left lane brakes to a crawl; blocked for t_eps, the program changes "
             "to the right lane once it has clearance", ("S.w", "U.e"),
             ("lon_distance", "lane_clearance", "lat_distance"), leg=4,
             events=({"kind": "lead_brakes", "gap": [10.0, 20.0], "at": [0.5, 1.5],
                      "brake_to": 0.1, "hold": 60.0, "speed": [6.0, 10.0]},)),
    Scenario("passing", "passing with oncoming traffic on U's two-way east arm: a car "
             "stops 30-45 m ahead of the ego; blocked for t_eps, the program waits for a "
             "gap in the oncoming traffic, passes it on the oncoming lane and changes back",
             ("U.s", "U.e"), ("lon_distance", "lane_clearance", "lat_distance"), leg=3,
             start_s=(0.0, 20.0),
             events=({"kind": "obstacle_ahead", "ahead": [30.0, 45.0], "at": [1.0, 2.0]},
                     {"kind": "vehicle", "route": ["U.e", "U.s"], "junction": "U",
                      "to_line": [100.0, 190.0], "speed": [7.0, 9.0], "at": 0.0},
                     {"kind": "vehicle", "route": ["U.e", "U.n"], "junction": "U",
                      "to_line": 190.0, "speed": [7.0, 9.0], "at": [6.0, 12.0]})),
    Scenario("red_light_runner", "a crossing vehicle runs its red at S while the ego "
             "goes straight through on green", ("S.s", "S.n"),
             ("junction_priority", "red_light"), leg=1,
             events=({"kind": "vehicle", "route": ["S.w", "U.e"], "junction": "S",
                      "to_line": [25.0, 40.0], "speed": [9.0, 12.0], "runs_red": True,
                      "ego_within": 20.0},)),
    Scenario("unprotected_left", "unprotected left turn at S, the signals' permissive "
             "plan (opposing approaches green together): the ego, first at the line, "
             "yields to the oncoming car", ("S.s", "S.w"), ("junction_priority", "red_light"),
             signal_plan=PERMISSIVE,
             events=({"kind": "vehicle", "route": ["S.n", "S.s"], "junction": "S",
                      "to_line": [15.0, 25.0], "speed": [6.0, 8.0], "ego_within": 15.0},)),
    Scenario("right_turn_yield", "right turn at U yielding to crossing traffic that "
             "arrives first", ("U.s", "U.e"), ("junction_priority",), leg=1,
             events=({"kind": "vehicle", "route": ["S.w", "U.e"], "junction": "U",
                      "to_line": [6.0, 12.0], "speed": [5.0, 7.0], "ego_within": 25.0},)),
    Scenario("first_to_enter", "unsignalised junction U: three cars arrive around the "
             "ego; the first to enter goes first", ("U.s", "U.n"), ("junction_priority",),
             leg=1,
             events=tuple({"kind": "vehicle", "route": route, "junction": "U",
                           "to_line": [4.0, 30.0], "speed": [4.0, 8.0], "ego_within": 30.0}
                          for route in (["S.w", "U.e"], ["U.e", "U.s"], ["U.n", "U.s"]))),
    Scenario("route", "route task: random (start, goal) pairs through the town among "
             "rule-abiding traffic", None,
             ("red_light", "lon_distance", "lat_distance", "junction_priority",
              "lane_clearance"), vehicles=ROUTE_VEHICLES),
)}


def scenario(name: str) -> Scenario:
    """The scenario called `name` (a KeyError listing the known ones otherwise)."""
    if name not in SCENARIOS:
        raise KeyError(f"unknown scenario {name!r}; expected one of: {', '.join(SCENARIOS)}")
    return SCENARIOS[name]


def names(items: Sequence[str] = ()) -> tuple[str, ...]:
    """The scenarios asked for, checked, in their order here (all when none)."""
    for item in items:
        scenario(item)
    return tuple(n for n in SCENARIOS if not items or n in items)
