"""Town traffic: over 170 s (two signal cycles) IDM cars on routes from every entry obey
the lights at S, do not collide (queues spill back across lane ends), and all leave the map
at their exits; the leader search across lane ends survives an env reset; no car reverses;
four cars arriving together at U never deadlock; no car blocks a junction box; a turning
car follows its leader on the exit lane; a car over its line at red clears the box; the
taper's zipper. Giving way
is tested on its own in test_town_signals."""

from __future__ import annotations

import numpy as np
import pytest

from hprl.agents.rewards import spec_const
from hprl.agents.town.env import TownEnv
from hprl.agents.town.perception import route_lead_gap
from hprl.agents.town.traffic import GiveWayTraffic
from hprl.agents.town.world import TownEgo, TownRoad, TownTraffic, short_of_line
from hprl.agents.world import StopLine


def test_mixed_traffic_obeys_lights_without_collisions_and_arrives() -> None:
    rng = np.random.default_rng(3)
    road = TownRoad(signal_start=5.0)
    town = road.town
    cars = []
    for entry in town.boundary:
        for s in (5.0, 35.0):
            exit_ = str(rng.choice([e for e in town.boundary if e != entry]))
            cars.append(road.add(GiveWayTraffic, road.planner.between(entry, exit_), s, 8.0,
                                 target_speed=9.0))
    lights = {light.lane_index: light for light in road.signals.lights}

    def front_past_stop_line(car: GiveWayTraffic) -> bool | None:
        """Whether the front bumper is past the stop line (None: not on a lit approach)."""
        if car.lane_index not in lights:
            return None
        lane = road.network.get_lane(car.lane_index)
        s = lane.local_coordinates(car.position)[0]
        return bool(s + car.LENGTH / 2 >= lane.length - StopLine.LENGTH)

    before = {id(car): front_past_stop_line(car) for car in cars}
    crossings = 0
    for _ in range(240 * 15):
        road.act()
        road.step(1 / 15)
        for car in road.vehicles:
            assert not car.crashed
            now = front_past_stop_line(car)
            if before.get(id(car)) is False and now:
                crossings += 1
                assert lights[car.lane_index].state(road.signals.time) != "red"
            before[id(car)] = now
        road.signals.update(1 / 15)
    assert crossings >= 4
    assert road.vehicles == []  # all reached their exits and left: no deadlock


def test_at_the_taper_the_car_behind_lets_the_one_ahead_in() -> None:
    """Two cars side by side on the link, the right one (its lane tapers into the left)
    a little behind: it follows the left one through the merge instead of driving into
    it, and the left one keeps its speed."""
    road = TownRoad()
    left, right = ("L.a", "L.b", 0), ("L.a", "L.b", 1)
    exit_ = road.town.exits["U.e"]
    ahead = road.add(TownTraffic, road.planner.route(left, exit_), 100.0, 9.0, target_speed=9.0)
    behind = road.add(TownTraffic, road.planner.route(right, exit_), 98.0, 9.0,
                      target_speed=9.0)
    merged = ("U.w.app", "U.w.stop", 0)
    for _ in range(12 * 15):
        road.act()
        road.step(1 / 15)
        assert not (ahead.crashed or behind.crashed)
        if behind.lane_index == merged:
            break
    assert behind.lane_index == merged
    # the link runs east: the one ahead is still ahead by more than a car, at its speed
    assert ahead.position[0] - behind.position[0] > ahead.LENGTH and ahead.speed > 8.5


def _frames(road: TownRoad, seconds: float) -> None:
    for _ in range(round(seconds * 15)):
        road.act()
        road.step(1 / 15)
        road.signals.update(1 / 15)


def test_traffic_sees_its_leader_on_the_next_lane_after_an_env_reset() -> None:
    """`AbstractEnv.reset` copies the env config over the road: the town env's config must
    keep the next-lane leader search on, or a car runs into a queue tail that starts just
    past the end of its lane (seen: 17 steps without a leader, a crash 6.8 m in)."""
    env = TownEnv()
    env.reset(seed=0)
    road = env.road
    assert road.neighbour_vehicles_connected_lanes
    r = road.planner.between("U.n", "U.s")  # feed lane, then U's north approach
    feed = road.network.get_lane(r[0])
    tail = road.add(TownTraffic, r, 2.0, 0.0, leg=1, target_speed=0.0)  # stopped, just in
    follower = road.add(TownTraffic, r, feed.length - 40.0, 10.0, target_speed=10.0)
    assert road.neighbour_vehicles(follower)[0] is tail
    for _ in range(40):  # 8 s of policy steps; the ego idles far away
        env.step(np.array([0.0, 0.0]))
        assert not follower.crashed
    assert follower.speed < 0.5 and tail.position[1] - follower.position[1] > follower.LENGTH


def test_queued_traffic_never_reverses() -> None:
    """IDM lets speed go negative (down to -40 m/s): a queue at a red crept backwards into
    the car behind. Traffic, like the ego, has no reverse gear."""
    road = TownRoad(signal_start=30.0)  # S.s red for the next ~50 s
    r = road.planner.between("S.s", "S.n")
    cars = [road.add(GiveWayTraffic, r, s, 10.0, leg=1, target_speed=12.0)
            for s in (5.0, 18.0, 31.0)]
    lowest = np.inf
    for _ in range(30 * 15):
        _frames(road, 1 / 15)
        lowest = min(lowest, *(car.speed for car in cars))
        assert not any(car.crashed for car in cars)
    assert lowest == 0.0  # they did queue, at rest, not backwards


@pytest.mark.parametrize(("to_line", "speed"), [(1.0, 0.0), (8.0, 3.0), (20.0, 6.0)])
@pytest.mark.parametrize("seed", range(6))
def test_four_cars_arriving_together_at_u_go_through(seed: int, to_line: float,
                                                     speed: float) -> None:
    """Four cars going straight on U's four approaches, within 0-3 m of each other (at
    rest at the line, or arriving): each crosses the paths of the two beside it, and under
    a pairwise nearer-goes-first rule they waited for each other in a circle for good.
    Priority is one order over the junction's vehicles, so someone always goes first."""
    rng = np.random.default_rng(seed)
    road = TownRoad()
    u = road.town.junctions["U"]
    u_lanes = {lane for m in u.movements for lane in (m.approach, m.connector)}
    cars = []
    for entry, exit_ in {"U.s": "U.n", "U.n": "U.s", "U.e": "S.w", "S.w": "U.e"}.items():
        r = road.planner.between(entry, exit_)
        leg = next(i for i, lane in enumerate(r) if road.town.by_approach.get(lane) is u)
        lane = road.network.get_lane(r[leg])
        s = short_of_line(lane, to_line + float(rng.uniform(0.0, 3.0)))
        cars.append(road.add(GiveWayTraffic, r, s, speed, leg=leg, target_speed=8.0))
    for _ in range(40 * 15):
        _frames(road, 1 / 15)
        assert not any(car.crashed for car in cars)
        if all("U" in car.entered and car.lane_index not in u_lanes for car in cars):
            break
    else:
        pytest.fail("still waiting at U after 40 s: "
                    + ", ".join(f"{c.lane_index} at {c.speed:.1f} m/s" for c in cars))


def test_traffic_waits_rather_than_block_the_box() -> None:
    """A car whose exit lane is full waits at its stop line, even with priority: stuck in
    the box, it would hold up every movement that crosses it."""
    road = TownRoad()
    r = road.planner.between("U.s", "U.n")
    exit_lane = road.town.exits["U.n"]
    blocker = road.add(TownTraffic, road.planner.route(exit_lane, exit_lane), 3.0, 0.0,
                       target_speed=0.0)
    car = road.add(GiveWayTraffic, r, 20.0, 8.0, leg=1, target_speed=8.0)
    _frames(road, 8.0)
    assert car.lane_index == r[1] and car.speed < 0.5 and 0.0 < car.to_stop_line() < 10.0
    road.vehicles.remove(blocker)
    road.moved()
    _frames(road, 6.0)
    assert car.lane_index[0] in ("U.s.stop", "U.n.exit")  # gone on once there was room


def test_permissive_lefts_queued_on_both_sides_go_through() -> None:
    """Under the permissive plan, a left turn at the head of S.s and of S.n with a straight
    car behind each: each left yields only to the first oncoming car, so the two lefts
    never wait for the straights queued behind each other; all four are through in one
    green, with no crash. Through `env.reset()` (the env's config selects the plan)."""
    env = TownEnv(config={"signal_plan": "permissive", "signal_start": 1.0})
    env.reset(seed=0)
    road = env.road
    s = road.town.junctions["S"]
    s_lanes = {lane for m in s.movements for lane in (m.approach, m.connector)}
    cars = []
    for entry, exit_, to_line in (("S.s", "S.w", 0.5), ("S.s", "S.n", 8.5),
                                  ("S.n", "U.e", 0.5), ("S.n", "S.s", 8.5)):
        r = road.planner.between(entry, exit_)
        lane = road.network.get_lane(r[1])
        cars.append(road.add(GiveWayTraffic, r, short_of_line(lane, to_line), 0.0, leg=1,
                             target_speed=8.0))
    road.vehicles.remove(env.ego)
    road.moved()
    for _ in range(15 * 15):  # the 15 s green of S.s and S.n
        _frames(road, 1 / 15)
        assert not any(car.crashed for car in cars)
        if all("S" in car.entered and car.lane_index not in s_lanes for car in cars):
            break
    else:
        pytest.fail("still at S after a green: " + ", ".join(
            f"{c.lane_index} at {c.speed:.1f} m/s" for c in cars))


def test_a_turning_car_follows_the_one_that_drives_off_on_its_exit() -> None:
    """A car at the line turning left into the link, the car ahead of it 34 m into its
    exit lane, driving away: highway-env measured that leader in the turning car's
    approach frame, where a car moving west stays ~10 m ahead of one facing north, and
    the turning car stood in the box for good (seen at 120 cars: the whole of U held)."""
    road = TownRoad()
    r = road.planner.between("U.n", "S.n")
    leg = next(i for i, lane in enumerate(r) if lane in road.town.by_approach)
    approach = road.network.get_lane(r[leg])
    car = road.add(GiveWayTraffic, r, approach.length - 0.8, 0.0, leg=leg, target_speed=8.0)
    ahead = road.add(TownTraffic, r, 34.0, 7.5, leg=leg + 2, target_speed=7.5)
    assert road.neighbour_vehicles(car, r[leg + 1])[0] is ahead
    assert 45.0 < car.lane_distance_to(ahead) < 55.0  # along the route
    _frames(road, 4.0)
    assert not car.crashed and car.speed > 3.0 and car.lane_index == r[leg + 2]


def test_a_car_caught_over_its_line_by_a_red_clears_the_box() -> None:
    """A car whose front is past the stop line when its light turns red goes on: the
    line still lies ahead of the car's centre, and it stood in the box until its next
    green, holding up the movements it crosses (it entered first: they wait for it)."""
    road = TownRoad()
    light = next(x for x in road.signals.lights if x.state(0.0) == "red")
    r = next(road.planner.between(e, x) for e in road.town.entries for x in road.town.exits
             if e != x and light.lane_index in road.planner.between(e, x))
    leg = r.index(light.lane_index)
    lane = road.network.get_lane(light.lane_index)
    car = road.add(GiveWayTraffic, r, short_of_line(lane, -1.0), 0.0, leg=leg,
                   target_speed=8.0)
    car.on_state_update()
    assert car.to_stop_line() < 0.0 and light.stop_line in road.objects
    _frames(road, 3.0)
    assert light.state(road.signals.time) == "red" and not car.crashed
    assert car.lane_index != light.lane_index and car.speed > 2.0


def test_in_the_taper_a_stream_lets_in_the_car_that_came_first() -> None:
    """The zipper: the ego stands at the start of the taper's right lane; the cars that
    come onto the left lane after it stop short of where the lanes meet, and the ego's
    lead is no longer the meeting point. Without the rule the stream drove past and the
    ego read each car as a lead at the merge, 11 m ahead, for as long as the stream lasted
    (seen at 120 cars: 2 minutes)."""
    road = TownRoad()
    taper = ("L.b", "U.w.app", 1)
    merge = road.town.merges[taper]
    exit_ = road.town.exits["U.e"]
    ego = road.add(TownEgo, road.planner.route(taper, exit_), 2.0, 0.0)
    stream = [road.add(TownTraffic, road.planner.route(("L.a", "L.b", 0), exit_), s, 8.0,
                       target_speed=8.0) for s in (60.0, 75.0, 90.0, 105.0)]
    _frames(road, 12.0)
    s_of = {id(c): road.network.get_lane(c.lane_index).local_coordinates(c.position)[0]
            for c in stream}
    first = stream[-1]
    assert first.lane_index == merge.partner and not any(c.crashed for c in stream)
    assert first.speed < 0.5 and s_of[id(first)] + first.LENGTH / 2 < merge.conflict_s
    assert route_lead_gap(road, ego) > spec_const("SAFE_GAP_LON")


def test_every_car_an_option_env_places_gives_way() -> None:
    """The leads and target-lane cars the option envs place are rule-abiding traffic like
    the density's: a lead that ignored priority at U drove into a car crossing in front
    of it, and the wreck held the junction for good."""
    from hprl.agents.town.learning import TOWN_OPTIONS
    from hprl.agents.town.traffic import TownRedLightRunner
    placed = 0
    for option in TOWN_OPTIONS.values():
        env = option()
        for seed in range(8):
            env.reset(seed=seed)
            others = [v for v in env.road.vehicles if v is not env.ego]
            placed += len(others)
            assert all(isinstance(v, GiveWayTraffic | TownRedLightRunner) for v in others), \
                (option.NAME, seed, [type(v).__name__ for v in others])
        env.close()
    assert placed > 0


@pytest.mark.parametrize("seed", [40006, 40030])
def test_a_route_starts_without_a_traffic_crash(seed: int) -> None:
    """Route starts through the campaign's, the ego held where it starts: the lead that
    drive_straight placed must wait at its junction for a car that arrived first (one that
    went stood wrecked with it in the box), and the traffic must not be spawned at rest
    just ahead of it (a lead ran into such a car at 12 m/s, and the wreck held the
    approach)."""
    from hprl.agents.campaign import start
    from hprl.agents.control import EMERGENCY_STOP
    from hprl.agents.scenarios import scenario
    env, _, _ = start(scenario("route"), seed)
    for _ in range(25 * int(env.config["policy_frequency"])):
        env.step(EMERGENCY_STOP)
        crashed = [(type(v).__name__, v.lane_index) for v in env.road.vehicles if v.crashed]
        assert not crashed, crashed
