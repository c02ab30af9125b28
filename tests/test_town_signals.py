"""Town signals: the conflict matrix against an independent geometric check, every instant
of the signal cycle against the matrix, and IDM traffic obeying the lights."""

from __future__ import annotations

from itertools import combinations

import numpy as np
from matplotlib.path import Path

from hprl.agents.town.conflicts import CONFLICT_DISTANCE, TURN_BAND, junction_conflicts
from hprl.agents.town.map import JUNCTION_SPEED, Movement, build_town
from hprl.agents.town.signals import PROTECTED, approach_conflicts
from hprl.agents.town.traffic import GiveWayTraffic
from hprl.agents.town.world import TownRoad, TownTraffic, town_model
from hprl.agents.world import StopLine

TOWN = build_town()


def _polyline(movement: Movement, lateral: float = 0.0) -> np.ndarray:
    lane = TOWN.lane(movement.connector)
    return np.array([lane.position(s, lateral) for s in np.linspace(0, lane.length, 200)])


def _outline(movement: Movement) -> np.ndarray:
    """The closed boundary of the strip the movement's cars can touch: its path (the centre
    line; for a turn, the band TURN_BAND gives to its left: inside a left turn, outside a
    right one) widened by half the conflict distance on each side."""
    margin = CONFLICT_DISTANCE / 2
    band = TURN_BAND.get(movement.turn, 0.0)
    outer, inner = _polyline(movement, margin), _polyline(movement, -band - margin)
    return np.concatenate([outer, inner[::-1], outer[:1]])


def _segments_cross(p: np.ndarray, q: np.ndarray) -> bool:
    """Whether two polylines properly intersect (orientation test on every segment pair)."""
    def orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
        return np.sign((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
                       - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))

    a, b = p[:-1, None], p[1:, None]
    c, d = q[None, :-1], q[None, 1:]
    return bool(((orient(a, b, c) * orient(a, b, d) < 0)
                 & (orient(c, d, a) * orient(c, d, b) < 0)).any())


def _strips_overlap(p: np.ndarray, q: np.ndarray) -> bool:
    """Whether two closed outlines overlap: their edges cross, or a vertex of one lies inside
    the other (a left turn's band and the right turn beside its end overlap where both
    strips end on the box's edge, so the edges meet there on one line, not across)."""
    return (_segments_cross(p, q) or bool(Path(q).contains_points(p[:-1]).any())
            or bool(Path(p).contains_points(q[:-1]).any()))


def test_conflict_matrix_is_crossings_and_merges() -> None:
    """Independent of the matrix's distance test: two movements from different approaches
    conflict exactly when they merge into one exit or the strips their cars can touch
    (`_outline`) overlap."""
    for junction in TOWN.junctions.values():
        matrix = junction_conflicts(TOWN, junction)
        for a in junction.movements:
            for b in junction.movements:
                if a.approach == b.approach:
                    assert (a.connector, b.connector) not in matrix
                    continue
                expected = a.exit == b.exit or _strips_overlap(_outline(a), _outline(b))
                assert ((a.connector, b.connector) in matrix) == expected, (a.turn, b.turn)


def test_a_left_turn_conflicts_with_the_right_turn_its_corner_cut_reaches() -> None:
    """Route seeds 40008 and 40019 on the two-junction town: a left turn at U ran 1.2-1.6 m
    inside its centre line into a car turning right from the next approach clockwise, 4.0 m
    from it centre to centre, which the centre lines alone do not count as a conflict."""
    for junction in TOWN.junctions.values():
        matrix = junction_conflicts(TOWN, junction)
        for left in (m for m in junction.movements if m.turn == "left"):
            end = _polyline(left)[-1]
            beside = [m for m in junction.movements if m.turn == "right"
                      and np.linalg.norm(_polyline(m)[0] - end) < 4.5]
            assert len(beside) == 1, left
            assert (left.connector, beside[0].connector) in matrix
            assert (beside[0].connector, left.connector) in matrix


def test_a_right_turn_conflicts_with_the_approach_its_wide_run_reaches() -> None:
    """Route seed 40002 at 40 cars: a DQN right turn at SW entered at 8.4 m/s, ran 0.69 m
    wide of its centre line and struck a car going straight from the approach beside the
    turn's end, 4 m from it centre to centre, which the centre lines alone do not count
    as a conflict. Every movement from that approach conflicts with the turn."""
    for junction in TOWN.junctions.values():
        matrix = junction_conflicts(TOWN, junction)
        for right in (m for m in junction.movements if m.turn == "right"):
            end = _polyline(right)[-1]
            beside = [m for m in junction.movements if m.approach != right.approach
                      and np.linalg.norm(_polyline(m)[0] - end) < 4.5]
            assert {m.turn for m in beside} == {"left", "straight", "right"}, right
            for other in beside:
                assert (right.connector, other.connector) in matrix
                assert (other.connector, right.connector) in matrix


def test_every_instant_of_the_cycle_is_conflict_free_with_all_red_clearance() -> None:
    """At each signalised junction (S, NE, SE): no two conflicting approaches are ever
    moving together, and a green comes only after the all-red a car that entered at the
    end of yellow needs to clear the junction's longest path."""
    model = town_model()
    road = TownRoad(signal_start=7.0)
    assert sorted(model.plans[PROTECTED]) == ["NE", "S", "SE"]
    for name, plan in model.plans[PROTECTED].items():
        junction = TOWN.junctions[name]
        clash = approach_conflicts(junction, junction_conflicts(TOWN, junction))
        assert len(clash) == 6  # single-lane approaches: every pair conflicts
        longest = max(TOWN.lane(m.connector).length for m in junction.movements)
        clearance = (longest + TownTraffic.LENGTH) / JUNCTION_SPEED
        lights = {light.lane_index: light for light in road.signals.lights
                  if light.lane_index in junction.approaches}
        assert set(lights) == set(junction.approaches)  # one light per approach lane
        ever_green: set[tuple[str, str, int]] = set()
        last_moving: dict[tuple[str, str, int], float] = {}  # lane -> last instant not red
        for t in np.arange(0.0, 2 * plan.cycle, 0.05):
            states = {lane: light.state(float(t)) for lane, light in lights.items()}
            moving = {lane for lane, state in states.items() if state != "red"}
            for a, b in combinations(moving, 2):
                assert frozenset((a, b)) not in clash, (name, t, states)
            for lane in moving - {x for x, seen in last_moving.items() if seen > t - 0.06}:
                # a new green comes at least the all-red clearance after any other movement
                for other, seen in last_moving.items():
                    if other != lane:
                        assert t - seen >= clearance, (name, t, lane, other)
            last_moving.update(dict.fromkeys(moving, float(t)))
            ever_green |= {lane for lane, state in states.items() if state == "green"}
        assert ever_green == set(junction.approaches), name


def _advance(road: TownRoad, seconds: float) -> None:
    for _ in range(round(seconds * 15)):
        road.act()
        road.step(1 / 15)
        road.signals.update(1 / 15)


def test_idm_traffic_stops_at_its_red_and_goes_on_green() -> None:
    plan = town_model().plans[PROTECTED]["S"]
    road = TownRoad(signal_start=0.0)  # S.s green first; S.w waits for the second slot
    route = road.planner.between("S.w", "S.n")
    car = road.add(TownTraffic, route, 60.0, 10.0, target_speed=10.0)
    _advance(road, plan.slot - 1.0)  # S.w still red
    approach = road.network.get_lane(route[1])
    stop_s = approach.length - StopLine.LENGTH
    assert car.lane_index == route[1] and car.speed < 0.5
    assert approach.local_coordinates(car.position)[0] + car.LENGTH / 2 < stop_s
    _advance(road, plan.green)
    assert car.lane_index[0] != route[1][0]  # through the junction on green


def test_traffic_gives_way_at_the_unsignalised_junction() -> None:
    road = TownRoad()
    north = road.planner.between("U.s", "U.n")
    east = road.planner.between("S.w", "U.e")  # through U from the west
    west_leg = east.index(("U.w.app", "U.w.stop", 0))
    first = road.add(GiveWayTraffic, east, 30.0, 8.0, leg=west_leg, target_speed=8.0)
    second = road.add(GiveWayTraffic, north, 20.0, 8.0, leg=1, target_speed=8.0)
    waited = False
    for _ in range(12 * 15):
        _advance(road, 1 / 15)
        assert not (first.crashed or second.crashed)
        waited |= second.speed < 0.5 and second.lane_index == north[1]
    assert waited  # the farther car stopped for the nearer one
    assert first.lane_index[0] == "U.e.exit" and second.lane_index[0] == "U.n.exit"
