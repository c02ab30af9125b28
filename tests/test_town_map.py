"""Town map and routes: every movement at both junctions, the lane-change and passing
segments, routes between all boundary points, and the renderer."""

from __future__ import annotations

import contextlib
import itertools
import subprocess
import sys
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from hprl.agents.program.mission import tasks_of
from hprl.agents.town.env import TownEnv
from hprl.agents.town.map import build_town
from hprl.agents.town.routes import Planner, RouteError, lane_graph
from hprl.agents.world import wrap_angle

ROOT = Path(__file__).resolve().parents[1]

TOWN = build_town()
PLANNER = Planner(TOWN)


def test_every_junction_has_left_straight_right_from_every_approach() -> None:
    for junction in TOWN.junctions.values():
        assert len(junction.approaches) == 4
        for approach in junction.approaches:
            turns = {}
            for m in junction.movements:
                if m.approach == approach:
                    lane = TOWN.lane(m.connector)
                    turns[m.turn] = wrap_angle(float(lane.heading_at(lane.length))
                                               - float(lane.heading_at(0.0)))
            # y points south, so a left turn turns the heading by -90°
            assert turns == pytest.approx({"left": -np.pi / 2, "straight": 0.0,
                                           "right": np.pi / 2}, abs=1e-6)


def test_routes_join_every_entry_to_every_other_exit_continuously() -> None:
    graph = lane_graph(TOWN.network)
    for entry in TOWN.entries:
        for exit_ in TOWN.exits:
            if entry == exit_:
                continue
            route = PLANNER.between(entry, exit_)
            assert route[0] == TOWN.entries[entry] and route[-1] == TOWN.exits[exit_]
            for a, b in pairwise(route):
                assert b in {edge.to for edge in graph[a]}
                lane_a, lane_b = TOWN.lane(a), TOWN.lane(b)
                if a[:2] != b[:2]:  # a successor starts where the lane ends
                    assert np.linalg.norm(lane_a.position(lane_a.length, 0)
                                          - lane_b.position(0, 0)) < 0.1


def test_traffic_enters_and_leaves_at_the_ten_points_on_the_maps_edge() -> None:
    """The boundary points' entry lanes have no lane before them and their exits none
    after; the middle row's other points lie on the roads to the outer rows."""
    graph = lane_graph(TOWN.network)
    follows = {lane: {edge.to for edge in edges if not edge.lane_change}
               for lane, edges in graph.items()}
    before = set().union(*follows.values())
    assert len(TOWN.junctions) == 6 and len(TOWN.boundary) == 10
    for point in TOWN.entries:
        edge = TOWN.entries[point] not in before and not follows[TOWN.exits[point]]
        assert edge == (point in TOWN.boundary), point
    assert set(TOWN.entries) - set(TOWN.boundary) == {"S.s", "S.n", "U.s", "U.n"}
    corner = PLANNER.between("NW.n", "SE.s")  # from corner to corner: four junctions
    assert len({TOWN.by_connector[lane][0].name for lane in corner
                if lane in TOWN.by_connector}) == 4


def test_one_way_segment_has_lane_changes_and_two_way_segment_runs_both_ways() -> None:
    graph = lane_graph(TOWN.network)
    changes = {(a, e.to) for a, edges in graph.items() for e in edges if e.lane_change}
    passing, east_lane = next(iter(TOWN.passing.items()))
    assert changes == {(("L.a", "L.b", 0), ("L.a", "L.b", 1)),
                       (("L.a", "L.b", 1), ("L.a", "L.b", 0)),
                       (east_lane, passing), (passing, east_lane)}
    east, west = TOWN.lane(TOWN.exits["U.e"]), TOWN.lane(("U.e.src", "U.e.app", 0))
    assert east.length >= 150 and west.length >= 150
    for s in (0.0, 75.0, 150.0):
        s_w, lat = west.local_coordinates(east.position(s, 0.0))
        assert abs(lat) == pytest.approx(4.0)  # adjacent lanes...
        assert abs(wrap_angle(float(west.heading_at(s_w) - east.heading_at(s)))) == (
            pytest.approx(np.pi))  # ...of opposite direction


def test_the_passing_lane_lies_over_the_oncoming_lane_and_no_route_takes_it() -> None:
    """Eastbound over the westbound lane, left of the lane it passes on; a route takes it
    only when planned through it (a pass: out to the left, back to the right)."""
    (passing, east_lane), = TOWN.passing.items()
    lane, west = TOWN.lane(passing), TOWN.lane(("U.e.src", "U.e.app", 0))
    for s in (0.0, 100.0, lane.length):
        s_w, lat = west.local_coordinates(lane.position(s, 0.0))
        assert lat == pytest.approx(0.0, abs=1e-9)
        assert abs(wrap_angle(float(west.heading_at(s_w) - lane.heading_at(s)))) == (
            pytest.approx(np.pi))
    assert TOWN.side(east_lane, passing) == -1 and TOWN.side(passing, east_lane) == 1
    assert TOWN.side(("L.a", "L.b", 0), ("L.a", "L.b", 1)) == 1  # ids say right there
    for entry, exit_ in itertools.product(TOWN.entries, TOWN.exits):
        with contextlib.suppress(RouteError):  # no U-turns
            assert passing not in PLANNER.between(entry, exit_)
    around = PLANNER.route(east_lane, passing) + PLANNER.route(passing, east_lane)[1:]
    assert tasks_of(TOWN, around) == ("drive_straight", "change_left_lane", "drive_straight",
                                      "change_right_lane", "drive_straight")


def test_planner_changes_lane_only_when_the_goal_needs_it() -> None:
    def changes(route: tuple[tuple[str, str, int], ...]) -> int:
        return sum(a[:2] == b[:2] for a, b in pairwise(route))

    assert changes(PLANNER.between("S.w", "U.e")) == 0
    assert changes(PLANNER.route(TOWN.entries["S.w"], ("L.a", "L.b", 1))) == 1
    with pytest.raises(RouteError, match="no point 'X' on the town"):
        PLANNER.between("X", "U.e")
    with pytest.raises(RouteError, match="no route"):
        PLANNER.route(TOWN.exits["U.e"], TOWN.entries["U.e"])  # no U-turns



def test_the_only_merge_is_the_links_taper() -> None:
    taper = ("L.b", "U.w.app")
    merges = build_town().merges
    assert {lane: m.partner for lane, m in merges.items()} == {(*taper, 0): (*taper, 1),
                                                               (*taper, 1): (*taper, 0)}
    # the lanes start 4 m apart and meet after 30 m: half a lane apart halfway
    assert all(m.conflict_s == pytest.approx(15.0, abs=0.3) for m in merges.values())


def test_renderer_draws_the_town() -> None:
    env = TownEnv(render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image is not None and image.shape == (600, 800, 3)
    assert (image.min(axis=2) > 200).sum() > 500  # white lane markings
    env.close()


def test_the_town_drawing_script_draws_the_map(tmp_path: Path) -> None:
    """docs/img/town.png is made by docs/img/draw_town.py: it still runs on this map."""
    out = tmp_path / "town.png"
    subprocess.run([sys.executable, str(ROOT / "docs" / "img" / "draw_town.py"), str(out)],
                   check=True, capture_output=True)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
