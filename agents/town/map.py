"""The town map: one highway-env `RoadNetwork` holding every manoeuvre's road.

Layout (x east, y south, right-hand traffic, 4 m lanes; node names are unique per place),
six four-way junctions on a 242 m grid, three rows of two:

     NW.n             NE.n
      |                |
NW.w -NW--------------NE- NE.e
      |                |
     S.n              U.n
      |                |
 S.w -S- link -------- U - two-way segment - U.e
      |                |
     S.s              U.s
      |                |
SW.w -SW--------------SE- SE.e
      |                |
     SW.s             SE.s

- `S`, at the origin: a signalised junction; `U`, 242 m east: an unsignalised one. Every
  junction uses highway-env's intersection geometry (right-turn radius 9 m, left 13 m,
  stop lines 11 m from the centre): one approach lane per arm, and from each approach one
  connector lane to each other arm (left, straight, right). The outer row's junctions
  alternate with the middle row's: `NE` and `SE` are signalised, `NW` and `SW` not.
- The link S→U is a one-way two-lane carriageway (`L.a`→`L.b`, 120 m) for lane changes; its
  right lane then tapers into the left one over 30 m before U's approach. U→S is one lane.
- U's east arm is a 200 m two-way segment, one lane each way with a broken centre line,
  for passing with oncoming traffic: its eastbound segment has a second lane, the passing
  lane, laid over the oncoming lane in the eastbound direction (no markings of its own).
  It is the target of the lane change into the oncoming lane and back; routes take it
  only around something that blocks the ego (it costs two lane changes), never traffic.
- Every other road between two junctions is one lane each way.

Named points are where a route may start and end: an entry lane and an exit lane of one
junction arm, named `<junction>.<arm>`. The ten on the map's edge (`Town.boundary`: the
outer row's outer arms, `S.w` and `U.e`) are where traffic enters and leaves; `S.s`, `S.n`,
`U.s` and `U.n` lie between two rows, their lanes the first 100 m of the road out of the
middle row (exit) and the last 50 m before its approach (entry).

Each junction arm has a 50 m approach lane ending at the stop line (the only lane a light
governs) and an exit lane starting at the junction box. The parts (`junction`,
`boundary_arm`, `link`, `straight`) take what follows them as arguments, so other layouts
are built from the same parts.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from highway_env.road.lane import AbstractLane, LineType
from highway_env.road.road import LaneIndex, RoadNetwork

from hprl.agents.town.lanes import TownCircularLane, TownStraightLane

#: Arms in highway-env's corner order: rotation by 90° k maps the south arm onto arm k.
ARMS = ("s", "w", "n", "e")
#: Exit arm = (approach arm + k) % 4.
TURNS = {1: "left", 2: "straight", 3: "right"}

WIDTH = AbstractLane.DEFAULT_WIDTH  # 4 m
RIGHT_RADIUS = WIDTH + 5.0  # m, highway-env's intersection
LEFT_RADIUS = RIGHT_RADIUS + WIDTH  # m
OUTER = RIGHT_RADIUS + WIDTH / 2  # m, junction centre to stop line
APPROACH = 50.0  # m, approach lane (stop line at its end)
FEED = 50.0  # m, boundary road before an approach
EXIT = 100.0  # m, boundary exit lane
LINK_EXIT = 20.0  # m, S's east exit before the carriageway widens
LINK_TWO_LANES = 120.0  # m, the lane-change section
LINK_TAPER = 30.0  # m, right lane merging into the left
TWO_WAY = 200.0  # m, U's east arm
SPACING = 2 * OUTER + LINK_EXIT + LINK_TWO_LANES + LINK_TAPER + APPROACH  # m, S to U
JUNCTION_SPEED = 10.0  # m/s
ROAD_SPEED = 15.0  # m/s

_N, _C, _S = LineType.NONE, LineType.CONTINUOUS, LineType.STRIPED


@dataclass(frozen=True)
class Movement:
    """One way through a junction: approach lane (ends at the stop line), connector, exit."""

    approach: LaneIndex
    connector: LaneIndex
    exit: LaneIndex
    turn: str


@dataclass(frozen=True)
class Junction:
    name: str
    centre: tuple[float, float]
    signalised: bool
    movements: tuple[Movement, ...]

    @cached_property
    def approaches(self) -> tuple[LaneIndex, ...]:
        """Approach lanes in arm order: also the junction's fixed order for priority."""
        return tuple(dict.fromkeys(m.approach for m in self.movements))

    @cached_property
    def rank(self) -> dict[LaneIndex, int]:
        """Approach lane -> its place in `approaches`."""
        return {lane: k for k, lane in enumerate(self.approaches)}


@dataclass(frozen=True)
class Merge:
    """Where a lane runs into another one: a vehicle on `partner` ahead of one on this lane
    is in its way from `conflict_s` on (m along this lane, where the two centres come
    within half a lane width, a car's width, of each other)."""

    partner: LaneIndex
    conflict_s: float


def _closer_than(lane: AbstractLane, other: AbstractLane, distance: float) -> float:
    """First s along `lane` (0.1 m steps) whose centre is within `distance` of `other`'s."""
    for s in np.arange(0.0, lane.length, 0.1):
        if abs(other.local_coordinates(lane.position(s, 0.0))[1]) < distance:
            return float(s)
    return float(lane.length)


@dataclass
class Town:
    """The network plus what the world needs to know about it."""

    network: RoadNetwork
    junctions: dict[str, Junction]
    #: named point -> the lane a route starts on / ends on there
    entries: dict[str, LaneIndex]
    exits: dict[str, LaneIndex]
    #: the points on the map's edge (sorted): no lane leads into their entry lane, none
    #: follows their exit lane; traffic enters and leaves there
    boundary: tuple[str, ...] = field(init=False)
    by_connector: dict[LaneIndex, tuple[Junction, Movement]] = field(init=False)
    by_approach: dict[LaneIndex, Junction] = field(init=False)
    #: lane -> where it merges with another lane of its segment (both end at one point:
    #: the link's taper)
    merges: dict[LaneIndex, Merge] = field(init=False)
    #: lane -> the lanes of the other direction beside it on its left, where passing on
    #: the oncoming lane is allowed (U's two-way east arm, broken centre line)
    oncoming: dict[LaneIndex, tuple[LaneIndex, ...]] = field(default_factory=dict)
    #: passing lane -> the lane it passes on (its right neighbour, which it returns to)
    passing: dict[LaneIndex, LaneIndex] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.by_connector = {m.connector: (j, m) for j in self.junctions.values()
                             for m in j.movements}
        self.by_approach = {m.approach: j for j in self.junctions.values() for m in j.movements}
        ends = {b for tos in self.network.graph.values() for b in tos}
        self.boundary = tuple(sorted(
            point for point, entry in self.entries.items()
            if entry[0] not in ends and self.exits[point][1] not in self.network.graph))
        self.merges = {}
        for a, ends in self.network.graph.items():
            for b, lanes in ends.items():
                tips = [lane.position(lane.length, 0.0) for lane in lanes]
                for i, j in itertools.permutations(range(len(lanes)), 2):
                    if np.allclose(tips[i], tips[j]):
                        self.merges[a, b, i] = Merge((a, b, j), _closer_than(
                            lanes[i], lanes[j], WIDTH / 2))

    def lane(self, index: LaneIndex) -> AbstractLane:
        return self.network.get_lane(index)

    def side(self, lane: LaneIndex, to: LaneIndex) -> int:
        """Which side of `lane` the parallel lane `to` lies on: +1 right, -1 left, 0 the
        same lane (lane ids do not say: the passing lane is left of lane 0)."""
        lateral = self.lane(lane).local_coordinates(self.lane(to).position(0.0, 0.0))[1]
        return int(np.sign(round(float(lateral), 6)))


def _rotation(k: int) -> np.ndarray:
    a = np.pi / 2 * k
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def straight(net: RoadNetwork, a: str, b: str, start: Sequence[float] | np.ndarray,
             end: Sequence[float] | np.ndarray,
             lines: tuple[LineType, LineType], speed: float = ROAD_SPEED) -> LaneIndex:
    """A straight lane from node `a` to node `b`, added after the segment's others."""
    index = len(net.graph.get(a, {}).get(b, []))
    net.add_lane(a, b, TownStraightLane(start, end, line_types=lines, speed_limit=speed))
    return a, b, index


def approach_start(centre: np.ndarray, k: int) -> np.ndarray:
    """Where arm k's approach lane begins, APPROACH before its stop line."""
    return np.asarray(centre + _rotation(k) @ [WIDTH / 2, OUTER + APPROACH])


def junction(net: RoadNetwork, name: str, centre: np.ndarray, signalised: bool,
             exit_end: Mapping[str, str]) -> Junction:
    """Approach, connector and exit lanes of a four-way junction (highway-env's geometry);
    `exit_end`: arm -> the node its exit lane ends at (the exit lanes are added after the
    junction, by what follows it there)."""
    movements = []
    for k, arm in enumerate(ARMS):
        rot, angle = _rotation(k), np.pi / 2 * k
        approach = straight(net, f"{name}.{arm}.app", f"{name}.{arm}.stop",
                            approach_start(centre, k), centre + rot @ [WIDTH / 2, OUTER],
                            (_S, _C))
        for turn in TURNS:
            exit_arm = ARMS[(k + turn) % 4]
            a, b = f"{name}.{arm}.stop", f"{name}.{exit_arm}.exit"
            if turn == 3:
                lane: AbstractLane = TownCircularLane(
                    centre + rot @ [OUTER, OUTER], RIGHT_RADIUS, angle + np.pi,
                    angle + 1.5 * np.pi, line_types=[_N, _C], speed_limit=JUNCTION_SPEED)
            elif turn == 1:
                lane = TownCircularLane(
                    centre + rot @ [-LEFT_RADIUS + WIDTH / 2, LEFT_RADIUS - WIDTH / 2],
                    LEFT_RADIUS, angle, angle - np.pi / 2, clockwise=False,
                    line_types=[_N, _N], speed_limit=JUNCTION_SPEED)
            else:
                lane = TownStraightLane(centre + rot @ [WIDTH / 2, OUTER],
                                    centre + rot @ [WIDTH / 2, -OUTER],
                                    line_types=[_S, _N], speed_limit=JUNCTION_SPEED)
            net.add_lane(a, b, lane)
            movements.append(Movement(approach, (a, b, 0),
                                      (b, exit_end[exit_arm], 0), TURNS[turn]))
    return Junction(name, (float(centre[0]), float(centre[1])), signalised, tuple(movements))


def exit_start(centre: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(exit start point, unit direction outwards) of arm k."""
    rot = _rotation((k + 1) % 4)
    start = centre + rot @ [OUTER, WIDTH / 2]
    return start, rot @ [1.0, 0.0]


def boundary_arm(net: RoadNetwork, name: str, centre: np.ndarray, k: int, exit_length: float,
                 feed_length: float) -> tuple[LaneIndex, LaneIndex]:
    """(entry, exit) lanes of a junction arm that ends at the map's boundary: the feed
    ending where the approach begins, and the exit lane out to its sink node."""
    arm = ARMS[k]
    start, direction = exit_start(centre, k)
    exit_ = straight(net, f"{name}.{arm}.exit", f"{name}.{arm}.sink", start,
                     start + exit_length * direction, (_N, _C))
    entry = straight(net, f"{name}.{arm}.src", f"{name}.{arm}.app",
                     centre + _rotation(k) @ [WIDTH / 2, OUTER + APPROACH + feed_length],
                     approach_start(centre, k), (_S, _C))
    return entry, exit_


def link(net: RoadNetwork, name: str, centre: np.ndarray, k: int, other: str,
         other_centre: np.ndarray, other_k: int) -> LaneIndex:
    """The exit lane of arm k of junction `name` that runs to the start of arm `other_k`'s
    approach of the junction `other` facing it (`junction`'s exit_end for that arm is
    `other.<arm>.app`)."""
    start, _ = exit_start(centre, k)
    return straight(net, f"{name}.{ARMS[k]}.exit", f"{other}.{ARMS[other_k]}.app", start,
                    approach_start(other_centre, other_k), (_S, _C))


#: arm -> (row step, column step, the arm of that neighbour that faces it); y grows
#: southwards
FACING = {"e": (0, 1, "w"), "w": (0, -1, "e"), "s": (1, 0, "n"), "n": (-1, 0, "s")}
#: junction -> (row, column) on the SPACING grid; the middle row holds S and U
GRID = {"S": (1, 0), "U": (1, 1), "NW": (0, 0), "NE": (0, 1), "SW": (2, 0), "SE": (2, 1)}
#: the middle row's junctions, whose outer arms keep their 50 m feed and 100 m exit as
#: named points, and whose arms are the ones trained and placed on
MIDDLE = ("S", "U")


def _facing(name: str, arm: str) -> tuple[str, str] | None:
    """(the junction arm `arm` of `name` faces, its facing arm), None at the map's edge."""
    dr, dc, back = FACING[arm]
    r, c = GRID[name]
    other = next((n for n, rc in GRID.items() if rc == (r + dr, c + dc)), None)
    return None if other is None else (other, back)


def _exit_end(name: str, arm: str) -> str:
    """The node a junction's exit lane ends at: the link, the middle row's own exits and
    feeds (the named points), or the facing junction's approach."""
    special = {("S", "e"): "L.a", ("U", "w"): "S.e.app"}
    facing = _facing(name, arm)
    if (name, arm) in special:
        return special[name, arm]
    if facing is None or name in MIDDLE:
        return f"{name}.{arm}.sink"
    other, back = facing
    return f"{other}.{back}.src" if other in MIDDLE else f"{other}.{back}.app"


def _grid_junction(net: RoadNetwork, name: str, centre: np.ndarray) -> Junction:
    """Junction `name` of GRID at `centre`, signalised on every other grid cell (S, NE,
    SE), its exits ending where `_exit_end` says."""
    return junction(net, name, centre, sum(GRID[name]) % 2 == 1,
                    {arm: _exit_end(name, arm) for arm in ARMS})


def build_town() -> Town:
    """Build the town network (a few hundred lanes; cheap enough to build per env)."""
    net = RoadNetwork()
    centres = {name: np.array([c * SPACING, (r - 1) * SPACING]) for name, (r, c) in
               GRID.items()}
    junctions = {name: _grid_junction(net, name, centres[name]) for name in MIDDLE}
    entries, exits = {}, {}
    for name in MIDDLE:
        for k, arm in enumerate(ARMS):
            if _exit_end(name, arm) == f"{name}.{arm}.sink":
                length = TWO_WAY if (name, arm) == ("U", "e") else EXIT
                feed = length - APPROACH if (name, arm) == ("U", "e") else FEED
                entries[f"{name}.{arm}"], exits[f"{name}.{arm}"] = boundary_arm(
                    net, name, centres[name], k, length, feed)
    # The link. Eastbound: S's east exit, two lanes, taper, U's west approach.
    y0, y1 = WIDTH / 2, 1.5 * WIDTH
    x = OUTER
    straight(net, "S.e.exit", "L.a", [x, y0], [x + LINK_EXIT, y0], (_C, _C))
    x += LINK_EXIT
    straight(net, "L.a", "L.b", [x, y0], [x + LINK_TWO_LANES, y0], (_C, _S))
    straight(net, "L.a", "L.b", [x, y1], [x + LINK_TWO_LANES, y1], (_N, _C))
    x += LINK_TWO_LANES
    straight(net, "L.b", "U.w.app", [x, y0], [x + LINK_TAPER, y0], (_C, _N))
    straight(net, "L.b", "U.w.app", [x, y1], [x + LINK_TAPER, y0], (_N, _C))
    # Westbound: one lane from U's west exit to S's east approach.
    straight(net, "U.w.exit", "S.e.app", [SPACING - OUTER, -y0], [OUTER + APPROACH, -y0],
             (_N, _C))
    # U's east arm: one lane each way, passing allowed on the oncoming lane.
    east, west = exits["U.e"], (entries["U.e"], ("U.e.app", "U.e.stop", 0))
    oncoming = {east: west, **{lane: (east,) for lane in west}}
    lane = net.get_lane(east)  # the passing lane: one lane width to its left (lateral -)
    straight(net, east[0], east[1], lane.position(0.0, -WIDTH),
             lane.position(lane.length, -WIDTH), (_N, _N))
    passing = {(east[0], east[1], 1): east}
    _outer_rows(net, centres, junctions, entries, exits)
    return Town(net, junctions, entries, exits, oncoming, passing)


def _outer_rows(net: RoadNetwork, centres: Mapping[str, np.ndarray],
                junctions: dict[str, Junction], entries: dict[str, LaneIndex],
                exits: dict[str, LaneIndex]) -> None:
    """The junctions north and south of the middle row, the roads between them and to the
    middle row's named points, and their boundary arms (added to the tables given)."""
    for name in GRID:
        if name in MIDDLE:
            continue
        centre = centres[name]
        junctions[name] = _grid_junction(net, name, centre)
        for k, arm in enumerate(ARMS):
            facing = _facing(name, arm)
            if facing is None:
                entries[f"{name}.{arm}"], exits[f"{name}.{arm}"] = boundary_arm(
                    net, name, centre, k, EXIT, FEED)
                continue
            other, back = facing
            if other not in MIDDLE:
                link(net, name, centre, k, other, centres[other], ARMS.index(back))
                continue
            # To the middle row's named point `other.back`, and on from its exit lane.
            point = f"{other}.{back}"
            start, _ = exit_start(centre, k)
            straight(net, f"{name}.{arm}.exit", f"{point}.src", start,
                     net.get_lane(entries[point]).position(0.0, 0.0), (_S, _C))
            tail = net.get_lane(exits[point])
            straight(net, f"{point}.sink", f"{name}.{arm}.app",
                     tail.position(tail.length, 0.0), approach_start(centre, k), (_S, _C))
