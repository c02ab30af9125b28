"""Traffic density on the town: the spatial index gives highway-env's own trajectories,
the spawner keeps N rule-abiding cars on the map, and at the paper's 120 cars traffic
neither crashes, nor reverses, nor runs a red, nor stands still but behind a red."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from highway_env.road.road import Road
from town_roads import traffic_road

from hprl.agents.town.density import CLEARANCE, Spawner
from hprl.agents.town.signals import PERMISSIVE, PROTECTED
from hprl.agents.town.stats import FRAME_RATE, FRAMES_PER_STEP, traffic_stats
from hprl.agents.town.world import TownRoad


def _state(road: TownRoad) -> np.ndarray:
    return np.array([[*v.position, v.heading, v.speed, v.crashed] for v in road.vehicles])


@pytest.mark.parametrize("seed", [0, 7])
def test_the_index_gives_highway_envs_trajectories(seed: int) -> None:
    """Same seed, same traffic: with our fast paths and with highway-env's own searches
    and IDM act every car ends bit for bit where it ends (leaders, ties and collisions
    alike)."""
    indexed, stock = traffic_road(60, 150, seed), traffic_road(60, 150, seed, indexed=False)
    assert len(indexed.vehicles) == len(stock.vehicles) > 40
    assert np.array_equal(_state(indexed), _state(stock))


def test_the_leader_search_agrees_with_highway_envs_on_every_lane() -> None:
    """Differential: every car, every lane of its segment and the next, a give-way line on
    the road, at many instants: the grid's (front, rear) are highway-env's, by identity."""
    road = traffic_road(80, 0, 11)
    line = road.give_way_line(("U.s.app", "U.s.stop", 0))
    road.objects.append(line)
    checked = 0
    for frame in range(120):
        road.act()
        road.step(1 / 15)
        road.signals.update(1 / 15)
        if frame % 10:
            continue
        for v in road.vehicles:
            _from, _to, _ = v.lane_index
            lanes = [(_from, _to, i) for i in range(len(road.network.graph[_from][_to]))]
            lanes += [(_to, nxt, 0) for nxt in road.network.graph.get(_to, {})]
            for lane in lanes:
                mine = road.neighbour_vehicles(v, lane)
                theirs = Road.neighbour_vehicles(road, v, lane)
                assert mine[0] is theirs[0] and mine[1] is theirs[1], (v, lane)
                checked += 1
    assert checked > 2000


def test_the_spawner_places_and_keeps_the_density() -> None:
    road = TownRoad(np_random=np.random.default_rng(3))
    spawner = Spawner(road, 120)
    assert spawner.populate() >= 115  # ~5,280 m of lane: one car per 44 m
    road.spawner = spawner
    before = {id(v) for v in road.vehicles}
    counts = []
    for _ in range(60 * 15):
        road.act()
        road.step(1 / 15)
        road.signals.update(1 / 15)
        counts.append(len(road.vehicles))
    assert before - {id(v) for v in road.vehicles}  # some arrived and left ...
    assert {id(v) for v in road.vehicles} - before  # ... and new ones came in
    assert min(counts) >= 90


def test_cars_that_do_not_fit_clearance_apart_start_later_none_past_its_lanes_end() -> None:
    """Asked for more cars than the lanes hold CLEARANCE apart, the spawner places what
    fits, each on its lane (the layout once ran past the last lane's end: a car put in
    S's box at 15 m/s crashed in the first second), and the traffic starts without a
    crash."""
    road = TownRoad(np_random=np.random.default_rng(0))
    spawner = Spawner(road, 1)
    room = int(sum(road.network.get_lane(lane).length for lane in spawner.lanes) // CLEARANCE)
    spawner = Spawner(road, room + 10)
    road.spawner = spawner
    assert room // 2 < spawner.populate() <= room
    for car in spawner.traffic():
        s, lat = car.lane.local_coordinates(car.position)
        assert 0.0 <= s <= car.lane.length and abs(lat) < 1e-6, (car.lane_index, s)
    for _ in range(10 * FRAME_RATE):
        road.act()
        road.step(1 / FRAME_RATE)
        road.signals.update(1 / FRAME_RATE)
    assert not any(v.crashed for v in road.vehicles)


def test_the_same_seed_gives_the_same_traffic() -> None:
    assert np.array_equal(_state(traffic_road(30, 30, 5)), _state(traffic_road(30, 30, 5)))
    assert not np.array_equal(_state(traffic_road(30, 30, 5)), _state(traffic_road(30, 30, 6)))


@pytest.mark.parametrize("seed", [0, 1])
def test_120_vehicles_behave(seed: int) -> None:
    """The density bars (benchmarks/bench_density.py runs 5 seeds): over 300 policy steps
    (60 s) at 120 cars no crash, no negative speed, no red crossed, nobody standing
    still for 30 s but behind a red."""
    stats = traffic_stats(120, 300, seed)
    assert stats.mean_vehicles >= 90
    assert stats.traffic_crashes == 0
    assert stats.min_speed >= 0.0
    assert stats.red_crossings == 0
    assert stats.longest_stuck_s < 30.0


def test_a_junctions_flow_is_the_cars_that_entered_its_box() -> None:
    """Differential: the same seeded traffic, counted another way, by cars whose lane
    becomes one of the junction's connectors; a car past its line but not yet on the
    connector when the run ends is the only difference (at most one an approach)."""
    steps, seed = 450, 4
    stats = traffic_stats(40, steps, seed)
    road = traffic_road(40, 0, seed)
    lane = {id(v): v.lane_index for v in road.vehicles}
    into = dict.fromkeys(road.town.junctions, 0)
    for _ in range(steps * FRAMES_PER_STEP):
        road.act()
        road.step(1 / FRAME_RATE)
        road.signals.update(1 / FRAME_RATE)
        for v in road.vehicles:
            if v.lane_index != lane.get(id(v)) and v.lane_index in road.town.by_connector:
                into[road.town.by_connector[v.lane_index][0].name] += 1
            lane[id(v)] = v.lane_index
    hours = steps * FRAMES_PER_STEP / FRAME_RATE / 3600
    for name, junction in road.town.junctions.items():
        counted = stats.junction_flow[name] * hours
        assert into[name] > 5, into
        assert into[name] <= round(counted) <= into[name] + len(junction.approaches), name


def test_the_permissive_plan_lets_more_cars_through_s_below_saturation() -> None:
    """The plan reaches the road: opposing approaches green together carry more than
    one approach at a time, at a density the town carries (20 cars)."""
    protected, permissive = (traffic_stats(20, 600, 0, signal_plan=plan).junction_flow["S"]
                             for plan in (PROTECTED, PERMISSIVE))
    assert permissive > 1.1 * protected


def test_town_stats_prints_one_json_object() -> None:
    out = subprocess.run([sys.executable, "-m", "hprl.cli", "town-stats", "--vehicles", "10",
                          "--steps", "20", "--seed", "1", "--json"],
                         capture_output=True, text=True, check=True).stdout
    stats = json.loads(out)
    assert {"vehicles", "ms_per_step", "traffic_crashes", "min_speed", "stuck",
            "junction_flow", "signal_plan"} <= set(stats)
    assert stats["vehicles"] == 10 and stats["steps"] == 20


@pytest.mark.parametrize("args", [["--vehicles", "-1"], ["--steps", "0"], ["--seed", "-3"],
                                  ["--signal-plan", "green"]])
def test_town_stats_refuses_bad_numbers_in_one_line(args: list[str]) -> None:
    done = subprocess.run([sys.executable, "-m", "hprl.cli", "town-stats", *args],
                          capture_output=True, text=True)
    assert done.returncode == 2 and done.stdout == ""
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
