"""The town map: one highway-env `RoadNetwork` holding every manoeuvre's road.

Layout (x east, y south, right-hand traffic, 4 m lanes; node names are unique per place):

    S.n              U.n
     |                |
S.w -S- link -------- U - two-way segment - U.e
     |                |
    S.s              U.s

- `S`, at the origin: a signalised four-way intersection; `U`, 242 m east: an unsignalised
  one. Both use highway-env's intersection geometry (right-turn radius 9 m, left 13 m,
  stop lines 11 m from the centre): one approach lane per arm, and from each approach one
  connector lane to each other arm (left, straight, right).
- The link S→U is a one-way two-lane carriageway (`L.a`→`L.b`, 120 m) for lane changes; its
  right lane then tapers into the left one over 30 m before U's approach. U→S is one lane.
- U's east arm is a 200 m two-way segment, one lane each way with a broken centre line,
  for passing with oncoming traffic: its eastbound segment has a second lane, the passing
  lane, laid over the oncoming lane in the eastbound direction (no markings of its own).
  It is the target of the lane change into the oncoming lane and back; routes take it
  only around something that blocks the ego (it costs two lane changes), never traffic.
- The other five arms end at the map boundary: the entry and exit points.

Each junction arm has a 50 m approach lane ending at the stop line (the only lane a light
governs) and an exit lane starting at the junction box. The parts (`junction`,
`boundary_arm`, `straight`) take what follows them as arguments, so other layouts are built
from the same parts (`benchmarks/town_capacity.py`'s grid).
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
    #: boundary point -> the lane a route starts on / ends on there
    entries: dict[str, LaneIndex]
    exits: dict[str, LaneIndex]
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


#: What each junction exit leads to: the boundary, the link, or the two-way segment.
_EXIT_END = {"S": {"s": "S.s.sink", "w": "S.w.sink", "n": "S.n.sink", "e": "L.a"},
             "U": {"s": "U.s.sink", "n": "U.n.sink", "w": "S.e.app", "e": "U.e.sink"}}


def build_town() -> Town:
    """Build the town network (a few dozen lanes; cheap enough to build per env)."""
    net = RoadNetwork()
    s_centre, u_centre = np.array([0.0, 0.0]), np.array([SPACING, 0.0])
    junctions = {"S": junction(net, "S", s_centre, True, _EXIT_END["S"]),
                 "U": junction(net, "U", u_centre, False, _EXIT_END["U"])}
    entries, exits = {}, {}
    boundary = {"S": ("s", "w", "n"), "U": ("s", "n", "e")}
    for name, centre in (("S", s_centre), ("U", u_centre)):
        for k, arm in enumerate(ARMS):
            if arm in boundary[name]:
                length = TWO_WAY if (name, arm) == ("U", "e") else EXIT
                feed = length - APPROACH if (name, arm) == ("U", "e") else FEED
                entries[f"{name}.{arm}"], exits[f"{name}.{arm}"] = boundary_arm(
                    net, name, centre, k, length, feed)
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
    return Town(net, junctions, entries, exits, oncoming, passing)
