"""The mission planner: (start, goal) on the town map -> route -> the program's sub-tasks.

A route is the lane sequence `routes.Planner` finds; the sub-tasks are the options the
program triggers along it, in order: drive_straight to each handover point (before a
junction's stop line, where a planned lane change starts, the route's end) and, after
each handover, the manoeuvre there — a turn or straight through at a junction (the
connector's movement says which), a lane change where the route moves to the
neighbouring lane. drive_straight's own sub-goal (`TownDriveStraight._goal`) is the next
handover point, so the plan and the options agree on where each one ends.
"""

from __future__ import annotations

from dataclasses import dataclass

from highway_env.road.road import LaneIndex

from hprl.agents.town.map import Town
from hprl.agents.town.routes import Planner, Route

#: The option that crosses a junction, by the connector's movement (`map.TURNS`).
AT_JUNCTION = {"left": "left_turn", "right": "right_turn", "straight": "straight_through"}
#: Options the program triggers at a junction's stop line (it waits there for priority).
JUNCTION_OPTIONS = frozenset(AT_JUNCTION.values())
LANE_CHANGES = frozenset({"change_left_lane", "change_right_lane"})


@dataclass(frozen=True)
class Mission:
    start: str  # boundary entry point, e.g. "S.s"
    goal: str  # boundary exit point, e.g. "U.e"
    route: Route
    #: the options in the order the program triggers them
    tasks: tuple[str, ...]


def manoeuvre_at(town: Town, route: Route, i: int) -> str | None:
    """The manoeuvre the route asks for on leaving lane `route[i]`, or None (it just
    follows the road): a junction option when the next lane is a connector, a lane
    change when the next lane is the neighbour on the same segment."""
    if i + 1 >= len(route):
        return None
    nxt = route[i + 1]
    if nxt in town.by_connector:
        return AT_JUNCTION[town.by_connector[nxt][1].turn]
    if nxt[:2] == route[i][:2]:  # same road segment: a lane change
        return "change_left_lane" if town.side(route[i], nxt) < 0 else "change_right_lane"
    return None


def tasks_of(town: Town, route: Route) -> tuple[str, ...]:
    """drive_straight, then each manoeuvre with drive_straight after it (a sequence the
    options' handover graph `options.FOLLOWERS` allows: tests/test_program.py)."""
    tasks = ["drive_straight"]
    for i in range(len(route)):
        manoeuvre = manoeuvre_at(town, route, i)
        if manoeuvre is not None:
            tasks += [manoeuvre, "drive_straight"]
    return tuple(tasks)


def plan(planner: Planner, start: str, goal: str, via: LaneIndex | None = None,
         leg: int = 0) -> Mission:
    """The mission from boundary point `start` to `goal` (`RouteError` if there is
    none), through lane `via` if given (e.g. the free lane beside a known obstacle), for
    an ego that starts on the route's lane `leg`: its sub-tasks from there on."""
    route = planner.between(start, goal)
    if via is not None:
        route = planner.route(route[0], via) + planner.route(via, route[-1])[1:]
    return Mission(start, goal, route, tasks_of(planner.town, route[leg:]))
