"""Town perception on hand-built scenes: route lane tracking, the ego's own light, junction
priority over conflicting vehicles that may move, and the gaps along the route."""

from __future__ import annotations

import numpy as np
import pytest

from hprl.agents.perception import CAP, SIGNAL_TYPES
from hprl.agents.rewards import spec_const
from hprl.agents.town.env import TownEnv
from hprl.agents.town.perception import TownPerception
from hprl.agents.town.priority import runs_red
from hprl.agents.town.routes import Route
from hprl.agents.town.signals import PERMISSIVE, PROTECTED
from hprl.agents.town.traffic import GiveWayTraffic, TownRedLightRunner
from hprl.agents.town.world import TownEgo, TownRoad, TownTraffic, town_model
from hprl.agents.world import StopLine

PLAN = town_model().plans[PROTECTED]["S"]
S_S_GREEN = 1.0  # signal start [s]: S.s green, every other approach red
S_W_GREEN = PLAN.slot + 1.0  # S.w green, S.s red


def route(road: TownRoad, entry: str, exit_: str) -> Route:
    return road.planner.between(entry, exit_)


def on_approach(road: TownRoad, cls: type[TownEgo] | type[TownTraffic], entry: str,
                exit_: str, to_stop: float, speed: float = 0.0) -> TownEgo | TownTraffic:
    """A vehicle on the approach of its route's first junction, `to_stop` m from the stop
    line (front bumper)."""
    r = route(road, entry, exit_)
    leg = 1  # boundary routes: feed lane, then the approach
    lane = road.network.get_lane(r[leg])
    s = lane.length - StopLine.LENGTH - to_stop - cls.LENGTH / 2
    return road.add(cls, r, s, speed, leg=leg)


def signals(road: TownRoad, ego: TownEgo) -> dict[str, object]:
    return dict(TownPerception(road, ego)())


def test_signal_names_and_types_match_the_spec() -> None:
    road = TownRoad()
    ego = road.add(TownEgo, route(road, "S.s", "U.e"), 10.0, 5.0)
    values = TownPerception(road, ego)()
    assert set(values) == set(SIGNAL_TYPES)
    for name, value in values.items():
        assert type(value) is SIGNAL_TYPES[name], name


def test_tracking_follows_the_route_into_a_left_turn() -> None:
    road = TownRoad()
    ego = on_approach(road, TownEgo, "S.s", "S.w", to_stop=0.0)
    left = route(road, "S.s", "S.w")[2]
    ego.position = ego.position + np.array([0.0, -4.0])  # 4 m on, still heading north
    # highway-env's whole-network search puts it on the straight connector it is best
    # aligned with
    closest = road.network.get_closest_lane_index(ego.position, ego.heading)
    assert closest[:2] == ("S.s.stop", "S.n.exit")
    ego.on_state_update()
    assert ego.lane_index == left  # route tracking keeps it on its turn (0.6 m off centre)


def test_tracking_never_takes_the_opposite_lane_while_passing() -> None:
    road = TownRoad()
    r = route(road, "S.s", "U.e")
    east = r.index(road.town.exits["U.e"])
    ego = road.add(TownEgo, r, 50.0, 10.0, leg=east)
    for lat in (-1.0, -2.5, -4.0, -5.0):  # fully into the oncoming lane and beyond
        ego.position = road.network.get_lane(r[east]).position(50.0, lat)
        ego.heading = -0.2
        ego.on_state_update()
        assert ego.lane_index == r[east]
    # the whole-network search would take the passing lane laid over the oncoming lane it
    # now sits on, which its route does not go on: a drift is no pass
    closest = road.network.get_closest_lane_index(ego.position, ego.heading)
    assert closest in road.town.passing


def test_light_is_the_own_approach_light_until_the_stop_line() -> None:
    road = TownRoad(signal_start=S_W_GREEN)
    ego = on_approach(road, TownEgo, "S.s", "S.w", to_stop=10.0)
    assert road.signals.state_for(("S.w.app", "S.w.stop", 0)) == "green"
    assert signals(road, ego)["light"] == "red"  # its own, not the cross street's green
    lane = road.network.get_lane(ego.lane_index)
    stop_s = lane.length - StopLine.LENGTH
    for front, expected in ((-0.1, "red"), (0.1, "green"), (2.0, "green")):
        ego.position = lane.position(stop_s + front - ego.LENGTH / 2, 0.0)
        ego.on_state_update()
        assert ego.lane_index == ("S.s.app", "S.s.stop", 0), front  # centre still on it
        assert signals(road, ego)["light"] == expected, front
    upstream = road.add(TownEgo, route(road, "S.s", "S.w"), 10.0, 5.0)  # feed lane
    assert signals(road, upstream)["light"] == "green"  # no light governs it


def test_cross_car_held_at_its_red_is_no_rival() -> None:
    road = TownRoad(signal_start=S_S_GREEN)
    ego = on_approach(road, TownEgo, "S.s", "S.n", to_stop=8.0, speed=8.0)
    cross = on_approach(road, TownTraffic, "S.w", "U.e", to_stop=1.0)  # nearer, at red
    values = signals(road, ego)
    assert not values["in_junction"]
    assert (values["priority_ego"], values["priority_other"]) == (0, 0)
    # once it is past its stop line (running the red) it may move: it is a rival, and nearer
    lane = road.network.get_lane(cross.lane_index)
    cross.position = lane.position(lane.length - 1.0, 0.0)
    values = signals(road, ego)
    assert values["in_junction"]
    assert (values["priority_ego"], values["priority_other"]) == (0, 1)


def test_unsignalised_priority_nearer_then_first_in() -> None:
    road = TownRoad()
    ego = on_approach(road, TownEgo, "U.s", "U.n", to_stop=3.0)
    other = on_approach(road, TownTraffic, "U.n", "U.e", to_stop=15.0)  # left across ego
    values = signals(road, ego)
    # ego nearer: it goes first, so no J_ev (nothing to hold it for)
    assert (values["in_junction"], values["priority_ego"], values["priority_other"]) == (
        False, 1, 0)
    lane = road.network.get_lane(other.lane_index)
    other.position = lane.position(lane.length - 3.0, 0.0)  # now the other is nearer
    values = signals(road, ego)
    assert (values["in_junction"], values["priority_ego"], values["priority_other"]) == (
        True, 0, 1)
    ego.entered["U"] = 0.0  # but the ego entered the junction first
    assert (signals(road, ego)["priority_ego"], signals(road, ego)["priority_other"]) == (1, 0)


@pytest.mark.parametrize("plan", [PERMISSIVE, PROTECTED])
def test_a_permissive_left_turn_yields_to_the_first_oncoming_car(plan: str) -> None:
    """The permissive plan gives S.s and S.n green together: the ego at its line to turn
    left gives way to the oncoming straight car 20 m off at 7 m/s, though it arrived first
    (the junction's order alone would let it go); not to one 60 m off (8.6 s: beyond the
    accepted gap), nor to one queued behind an oncoming left turn, nor once it is in the
    box. Under the protected plan the oncoming approach is red: no rival at all."""
    def ego_signals(*cars: tuple[str, float]) -> tuple[object, ...]:
        road = TownRoad(signal_start=S_S_GREEN, signal_plan=plan)
        ego = on_approach(road, TownEgo, "S.s", "S.w", to_stop=0.5)
        ego.arrived_at["S"] = 0.0
        for exit_, to_stop in cars:
            on_approach(road, TownTraffic, "S.n", exit_, to_stop=to_stop, speed=7.0)
        values = signals(road, ego)
        return values["in_junction"], values["priority_ego"], values["priority_other"]

    held, free = (True, 0, 1), (False, 1, 0)
    if plan == PROTECTED:
        assert ego_signals(("S.s", 20.0)) == (False, 0, 0)
        return
    assert ego_signals(("S.s", 20.0)) == held
    assert ego_signals(("S.w", 20.0)) == held  # its right turn meets the ego's exit
    assert ego_signals(("S.s", 60.0)) == free
    assert ego_signals(("U.e", 8.0), ("S.s", 20.0)) == free  # behind an oncoming left
    road = TownRoad(signal_start=S_S_GREEN, signal_plan=plan)
    ego = on_approach(road, TownEgo, "S.s", "S.w", to_stop=0.5)
    ego.entered["S"] = 0.0  # it has gone: not held in the others' way
    on_approach(road, TownTraffic, "S.n", "S.s", to_stop=20.0, speed=7.0)
    assert not signals(road, ego)["in_junction"]


def test_only_conflicting_paths_count() -> None:
    road = TownRoad()
    ego = on_approach(road, TownEgo, "U.s", "U.e", to_stop=2.0)  # right turn
    on_approach(road, TownTraffic, "U.n", "S.s", to_stop=2.0)  # opposite right turn
    on_approach(road, TownTraffic, "U.e", "S.s", to_stop=2.0)  # straight, away from ego
    assert not signals(road, ego)["in_junction"]
    road.vehicles = [ego]
    on_approach(road, TownTraffic, "U.n", "U.s", to_stop=2.0)  # oncoming straight
    straight = on_approach(road, TownEgo, "U.s", "U.n", to_stop=2.0)
    assert not signals(road, straight)["in_junction"]  # opposite straights: no conflict
    left = on_approach(road, TownEgo, "U.s", "S.s", to_stop=8.0)  # unprotected left
    values = signals(road, left)
    assert values["in_junction"]
    assert (values["priority_ego"], values["priority_other"]) == (0, 1)  # oncoming nearer


def test_vehicle_past_the_junction_is_no_rival() -> None:
    road = TownRoad()
    ego = on_approach(road, TownEgo, "U.s", "U.n", to_stop=2.0)
    r = route(road, "S.w", "U.e")
    road.add(TownTraffic, r, 20.0, 8.0, leg=r.index(road.town.exits["U.e"]))
    assert not signals(road, ego)["in_junction"]


def test_dist_lead_looks_along_the_route_only() -> None:
    road = TownRoad(signal_start=S_S_GREEN)
    ego = on_approach(road, TownEgo, "S.s", "S.w", to_stop=5.0)
    straight = route(road, "S.s", "S.n")
    road.add(TownTraffic, straight, 8.0, 0.0, leg=2)  # on the straight connector: not ahead
    assert signals(road, ego)["dist_lead"] == CAP
    left = route(road, "S.s", "S.w")
    road.add(TownTraffic, left, 8.0, 0.0, leg=2)  # on the ego's left-turn connector
    # 5 m to the stop line, the line itself, 8 m into the connector, minus half of each car
    assert signals(road, ego)["dist_lead"] == pytest.approx(5.0 + StopLine.LENGTH + 8.0 - 2.5)


def test_dist_lead_sees_a_car_on_the_lane_its_lane_merges_with() -> None:
    """In the link's taper the right lane runs into the left one: a car ahead on the left
    lane is the ego's lead from where the lanes meet (half a lane apart) on, its bumper
    gap once the ego is there; nowhere before the taper."""
    exit_ = town_model().town.exits["U.e"]
    taper_right, taper_left = ("L.b", "U.w.app", 1), ("L.b", "U.w.app", 0)
    meet = town_model().town.merges[taper_right].conflict_s
    assert 14.0 < meet < 16.0  # 30 m of taper, the lanes 4 m apart at its start
    for s_ego, s_car, gap in ((2.0, 4.0, meet - 2.0 - 2.5),  # beside, at the start
                              (meet, meet + 8.0, 8.0 - 5.0)):  # ahead, where they meet
        road = TownRoad()
        ego = road.add(TownEgo, road.planner.route(taper_right, exit_), s_ego, 8.0)
        road.add(TownTraffic, road.planner.route(taper_left, exit_), s_car, 8.0)
        # measured along the ego's lane, which runs slanted across the taper
        assert signals(road, ego)["dist_lead"] == pytest.approx(gap, abs=0.5), s_ego
    road = TownRoad()
    ego = road.add(TownEgo, road.planner.route(("L.a", "L.b", 1), exit_), 50.0, 8.0)
    road.add(TownTraffic, road.planner.route(("L.a", "L.b", 0), exit_), 60.0, 8.0)
    assert signals(road, ego)["dist_lead"] == CAP


def test_lane_change_gaps_on_the_link() -> None:
    road = TownRoad()
    r = route(road, "S.w", "U.e")
    leg = r.index(("L.a", "L.b", 0))
    ego = road.add(TownEgo, r, 50.0, 9.0, leg=leg)
    target = ("L.a", "L.b", 1)
    cars = route(road, "S.w", "U.e")
    for s in (62.0, 42.0):  # front rear bumper at 59.5, rear front bumper at 44.5
        car = road.add(TownTraffic, cars, s, 9.0, leg=leg)
        car.position = road.network.get_lane(target).position(s, 0.0)
        car.on_state_update()
    values = TownPerception(road, ego)(target_lane=target)
    assert values["lane_change"] and values["lane_change_away"]
    assert values["target_gap"] == pytest.approx(59.5 - 44.5)
    assert not TownPerception(road, ego)()["lane_change"]


def test_a_car_running_its_red_is_a_rival_that_goes_first() -> None:
    """The paper's crossing vehicle that runs its red: held at a red it is no rival, but
    once it could stop short of its line only by braking harder than RUNNING_DECEL it
    is, and it goes first (it will not give way), also after it crossed the line."""
    road = TownRoad(signal_start=S_S_GREEN)
    ego = on_approach(road, TownEgo, "S.s", "S.n", to_stop=2.0)  # its green, at the line
    runner = on_approach(road, TownRedLightRunner, "S.w", "U.e", to_stop=40.0, speed=10.0)
    seen_at = None
    for frame in range(9 * 15):
        values = signals(road, ego)
        if values["in_junction"]:
            assert (values["priority_ego"], values["priority_other"]) == (0, 1), frame
            seen_at = seen_at if seen_at is not None else runner.to_stop_line()
        road.act()
        ego.speed = 0.0  # the ego waits at its line
        road.step(1 / 15)
        road.signals.update(1 / 15)
        if runner.lane_index[0] == "S.e.exit":
            break
    assert seen_at is not None and seen_at > 15.0  # ~1.5 s before its line at 10 m/s
    assert runner.lane_index[0] == "S.e.exit"


def test_a_runner_past_its_line_still_goes_before_an_ego_in_the_box() -> None:
    """The ego has entered the box on its green (front past the line) when the runner is
    seen: the runner goes first until it has left the box. Once its front was past its
    line its own light read green and the ego, in the box first, went first: it drove
    into the runner's path (3 of 50 shielded DQN red_light_runner episodes collided)."""
    road = TownRoad(signal_start=S_S_GREEN)
    ego = on_approach(road, TownEgo, "S.s", "S.n", to_stop=-1.0)
    ego.on_state_update()
    runner = on_approach(road, TownRedLightRunner, "S.w", "U.e", to_stop=30.0, speed=10.0)
    assert "S" in ego.entered
    held = []
    while runner.lane_index[0] != "S.e.exit":
        held.append(signals(road, ego)["in_junction"])
        road.act()
        ego.speed = 0.0
        road.step(1 / 15)
        road.signals.update(1 / 15)
        assert len(held) < 10 * 15
    assert "S" in runner.ran_red and "S" not in ego.ran_red
    first = held.index(True)
    assert all(held[first:]), f"released {held[first:].count(False)} frames early"


def test_traffic_approaching_its_red_is_never_taken_for_a_runner() -> None:
    road = TownRoad(signal_start=S_S_GREEN)
    for entry, start in (("S.w", 0.0), ("S.n", 20.0)):
        r = route(road, entry, "S.s")
        road.add(GiveWayTraffic, r, start, 15.0, target_speed=15.0)
    for _ in range(20 * 15):
        assert not any(runs_red(road, v) for v in road.vehicles)
        road.act()
        road.step(1 / 15)
        road.signals.update(1 / 15)


def test_passing_on_the_two_way_segment_sees_the_oncoming_car() -> None:
    """A car 40 m ahead in the oncoming lane read as 200 m: once the ego's body is in that
    lane (passing), the oncoming car is its lead; in its own lane it is not."""
    road = TownRoad()
    r = route(road, "S.w", "U.e")
    east = r.index(road.town.exits["U.e"])
    ego = road.add(TownEgo, r, 50.0, 8.0, leg=east)
    own = road.network.get_lane(r[east])
    feed = road.town.entries["U.e"]
    s_feed = road.network.get_lane(feed).local_coordinates(own.position(90.0, -4.0))[0]
    oncoming = road.add(TownTraffic, road.planner.between("U.e", "S.s"), float(s_feed), 8.0)
    assert oncoming.lane_index == feed
    assert signals(road, ego)["dist_lead"] == CAP  # in its own lane: nothing ahead
    for lat in (-3.0, -4.0):
        ego.position = own.position(50.0, lat)
        assert signals(road, ego)["dist_lead"] == pytest.approx(35.0, abs=0.1), lat


def test_the_oncoming_lane_is_on_the_road_on_the_two_way_segment_only() -> None:
    env = TownEnv(config={"route": ("S.w", "U.e")})
    env.reset(seed=0)
    r = env.ego.route_plan
    for lane, lat, off in ((env.road.town.exits["U.e"], -6.0, False),
                           (env.road.town.exits["U.e"], -8.5, True),
                           (env.road.town.exits["U.e"], 4.5, True),
                           (r[0], -4.5, True)):
        env.place(env.ego, lane, 20.0, lat=lat)
        assert env.is_off_road() is off, (lane, lat)


@pytest.mark.parametrize("ego_lateral,car_lateral,away", [
    (-1.2, 0.0, True),  # off centre towards the car: keeping its lane moves it away
    (-0.4, -0.8, False),  # barely off centre (under RECENTRE): no manoeuvre to speak of
    (0.0, -1.2, False),  # the car is the one off centre: keeping its lane moves nowhere
])
def test_keeping_its_lane_from_off_centre_is_moving_away_from_the_neighbour(
        ego_lateral: float, car_lateral: float, away: bool) -> None:
    """Route seed 40025 on the two-junction town: a right turn at S ended 1.2 m off its exit
    lane's centre, towards the queue on the approach beside it. L_e/v holds while no lane
    change is in progress only if the ego is off its lane's centre towards the neighbour
    (more than RECENTRE), so that property 3 does not hold it stopped there for good, nor
    otherwise."""
    road = TownRoad()
    out, back = route(road, "S.s", "U.e"), route(road, "U.s", "S.s")
    exit_, queue = ("S.e.exit", "L.a", 0), ("S.e.app", "S.e.stop", 0)
    ego = road.add(TownEgo, out, 6.0, 0.0, leg=out.index(exit_))
    car = road.add(TownTraffic, back, 0.0, 0.0, leg=back.index(queue))
    lane, other = road.network.get_lane(exit_), road.network.get_lane(queue)
    ego.position = lane.position(6.0, ego_lateral)
    car.position = other.position(float(other.local_coordinates(ego.position)[0]), car_lateral)
    values = signals(road, ego)
    assert values["lat_gap"] < spec_const("SAFE_GAP_LAT")  # D_lat fails: property 3 binds
    assert values["lane_change_away"] is away
