"""Manoeuvres as options on the town: termination sets inside the followers' initiation
sets, starts drawn from the initiation set, success only in the termination set."""

from __future__ import annotations

import itertools
from importlib.resources import files
from typing import Any

import numpy as np
import pytest

from hprl.agents.catalog import TOWN_NAMES
from hprl.agents.control import (
    DRAG,
    EMERGENCY_STOP,
    MAX_BRAKE_DECEL,
    MAX_THROTTLE_ACCEL,
    coast_distance,
)
from hprl.agents.rewards import C1, R_SUB_GOAL, safe_gap
from hprl.agents.town.chains import CHAINS, program_stop, run_chain, run_option
from hprl.agents.town.learning import TOWN_OPTIONS, make_town_env
from hprl.agents.town.option_envs.base import TownOptionEnv
from hprl.agents.town.option_envs.crossing import TownLeftTurn, TownRightTurn
from hprl.agents.town.option_envs.drive_straight import LANE_CHANGE_AT, TownDriveStraight
from hprl.agents.town.option_envs.lane_change import TownChangeLeftLane, TownChangeRightLane
from hprl.agents.town.options import FOLLOWERS, OPTIONS, handover_gaps
from hprl.agents.town.perception import route_lead_gap
from hprl.agents.town.priority import junction_signals
from hprl.agents.town.reference import REFERENCE
from hprl.agents.town.traffic import BrakingTraffic
from hprl.agents.town.world import short_of_line
from hprl.agents.world import StopLine


def test_every_termination_set_lies_in_each_followers_initiation_set() -> None:
    assert set(OPTIONS) == set(FOLLOWERS) == set(TOWN_OPTIONS) == set(TOWN_NAMES)
    assert handover_gaps() == []
    for name in TOWN_NAMES:  # drive_straight can follow every manoeuvre
        assert name == "drive_straight" or FOLLOWERS[name] == ("drive_straight",)


#: The paper's observation tuples (Section 4.1) and Table 1's (throttle, steer) ranges
_TURN = ("dx_centre", "dx_target", "dx_nearest", "v_ego", "d_angle")
_CHANGE = ("yaw_ego", "d_yaw", "dx_target", "v_ego")
PAPER: dict[str, tuple[tuple[str, ...], tuple[float, float, float, float]]] = {
    "drive_straight": (("dx_target", "dx_centre", "v_ego", "dx_lead"), (0.2, 1.0, -0.1, 0.1)),
    "left_turn": (_TURN, (0.3, 0.6, -0.5, -0.2)),
    "right_turn": (_TURN, (0.3, 0.6, 0.2, 0.5)),
    "change_left_lane": (_CHANGE, (0.4, 0.5, -0.3, -0.1)),
    "change_right_lane": (_CHANGE, (0.4, 0.5, 0.1, 0.3)),
    "straight_through": (_TURN, (0.2, 1.0, -0.1, 0.1)),
}


@pytest.mark.parametrize("name", TOWN_NAMES)
def test_starts_are_in_the_initiation_set_at_the_trigger_place(name: str) -> None:
    env = TOWN_OPTIONS[name]()
    # the paper's tuple; drive_straight also sees its heading error (its termination set
    # asks for alignment); straight_through sees what a turn sees, with straight's ranges
    extra = ("d_angle",) if name == "drive_straight" else ()
    names, (t_lo, t_hi, s_lo, s_hi) = PAPER[name]
    assert (*names, *extra) == env.OBS_NAMES
    assert env.observation_space.shape == (len(env.OBS_NAMES),)
    space = env.action_space
    assert list(space.low) == pytest.approx([t_lo, s_lo])
    assert list(space.high) == pytest.approx([t_hi, s_hi])
    leads = 0
    for seed in range(12):
        env.reset(seed=seed)
        lat, heading, speed = env.handover_state(env.ego.lane_index)
        assert env.sets.initiation.contains(lat, heading, speed), seed
        assert not env.is_success()
        leads += len(env.road.vehicles) > 1
    if name == "drive_straight":
        assert 0 < leads < 12  # with and without a lead


def _run(env: TownOptionEnv, steer: float | None, seed: int) -> dict[str, object]:
    """An episode at a constant steer, or under the reference controller (None)."""
    env.reset(seed=seed)
    info: dict[str, object] = {}
    for _ in range(env.TIME_LIMIT):
        action = REFERENCE[env.NAME](env) if steer is None else np.array([0.45, steer])
        _, _, terminated, _, info = env.step(action)
        if terminated:
            break
    return info


@pytest.mark.parametrize("name", ["change_left_lane", "change_right_lane"])
def test_lane_change_succeeds_only_inside_the_termination_set(name: str) -> None:
    env = TOWN_OPTIONS[name]()
    steep = max(float(env.action_space.low[1]), float(env.action_space.high[1]), key=abs)
    for seed in range(5):
        info = _run(env, None, seed)  # sharp, then the least yaw: arrives closing gently
        assert info["success"]
        state = info["handover_state"]
        assert isinstance(state, tuple)
        assert env.sets.termination.contains(*state)
        assert OPTIONS["drive_straight"].initiation.contains(*state)  # the handover
        rewards = info["rewards"]
        assert isinstance(rewards, dict) and rewards["r_sub_goal"] == R_SUB_GOAL
        steep_info = _run(env, steep, seed)  # too steep for drive_straight to take over
        assert not steep_info["success"]
        rewards = steep_info["rewards"]
        assert isinstance(rewards, dict) and rewards["r_c"] == -C1  # a failed handover


def _with_a_lead(gap: float | None = None) -> tuple[TownOptionEnv, Any, float]:
    """A drive_straight start with a lead (the lead moved to `gap` m ahead of the ego's
    bumper if given), its lane and the ego's s on it."""
    env = TOWN_OPTIONS["drive_straight"]()
    for seed in range(20):
        env.reset(seed=seed)
        if len(env.road.vehicles) > 1:
            break
    lane = env.road.network.get_lane(env.ego.lane_index)
    s_ego = float(lane.local_coordinates(env.ego.position)[0])
    if gap is not None:
        env.road.vehicles[1].position = lane.position(s_ego + env.ego.LENGTH + gap, 0.0)
    return env, lane, s_ego


def test_following_gap_reward_turns_negative_below_the_specs_safe_gap() -> None:
    text = files("hprl.specs").joinpath("driving.ltl").read_text()
    safe = float(next(line.split("=")[1].split()[0] for line in text.splitlines()
                      if line.startswith("const SAFE_GAP_LON")))
    assert safe_gap(safe) == 0.0
    assert safe_gap(safe - 0.5) < 0.0 < safe_gap(safe + 0.5)
    env, lane, s_ego = _with_a_lead()
    lead = env.road.vehicles[1]
    for gap, sign in ((safe - 3.0, -1.0), (safe + 3.0, 1.0)):
        lead.position = lane.position(s_ego + env.ego.LENGTH + gap, 0.0)
        assert np.sign(env.reward_terms()["r_lon"]) == sign, gap


def test_where_the_program_must_brake_at_a_handover_the_option_never_acts() -> None:
    """A lane change may end close behind a target-lane car: the program brakes there,
    and the handover succeeds iff the program can stop and resume from that state."""
    env, lane, s_ego = _with_a_lead(gap=8.0)
    env.ego.speed = 7.0  # stops within 8 m less the margin

    def never(env: TownOptionEnv, obs: np.ndarray) -> np.ndarray:
        raise AssertionError("the option acted where the program brakes")

    obs = env.observation_type.observe()
    heading = float(lane.heading_at(s_ego))
    for closing, ok in ((0.3, True), (0.5, False)):  # _STRAIGHT_IN closes at <= 0.35 rad
        env.ego.position = lane.position(s_ego, 1.5)
        env.ego.heading = heading - closing  # +lat is rightwards: heading back is -
        assert env.program_takes_over()
        assert run_option(env, never, obs) is ok, closing


def test_the_programs_stop_brakes_until_it_may_resume() -> None:
    env, _, _ = _with_a_lead(gap=8.0)
    env.ego.speed = 7.0
    assert env.program_takes_over()
    assert program_stop(env)
    assert not env.program_takes_over() and not env.ego.crashed
    assert env.ego.speed < 7.0


def test_behind_a_lead_the_program_brakes_and_steers_along_the_lane(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A lane change ends 1.2 m off the centre closing at 0.33 rad at 9.5 m/s, 6 m behind
    a target-lane car: property 2 asks only `e_stop_lon`, so the program steers towards
    the lane heading while it brakes and the stop ends where drive_straight may resume;
    with the wheels straight (the full `EMERGENCY_STOP`) the ego crosses the centre and
    stops turned away from it, outside that set."""
    ends = {}
    for wheels_straight in (False, True):
        env, lane, s_ego = _with_a_lead(gap=6.0)
        env.ego.speed = env.road.vehicles[1].speed = 9.5
        env.ego.position = lane.position(s_ego, 1.2)
        env.ego.heading = float(lane.heading_at(s_ego)) - 0.33  # heading back to the centre
        assert env.program_takes_over() and env.program_can_stop()
        sent = env.program_control()
        assert (sent.throttle, sent.brake, sent.steer) == (0.0, 1.0, env.STEER[1])
        if wheels_straight:
            monkeypatch.setattr(env, "program_control", lambda: EMERGENCY_STOP)
        ends[wheels_straight] = program_stop(env)
        assert not env.ego.crashed
    assert ends == {False: True, True: False}


def test_at_a_red_light_the_program_sends_the_full_emergency_stop() -> None:
    env = TownDriveStraight()
    for seed in range(200):  # a start whose own light is red once 15 m before its line
        env.reset(seed=seed)
        lane = env.road.network.get_lane(env.goal_lane)
        env.place(env.ego, env.goal_lane, lane.length - StopLine.LENGTH - 15.0, speed=5.0)
        if env.stop_line_ahead() <= env.RED_HANDOVER:
            break
    assert env.program_control() == EMERGENCY_STOP
    assert env.program_takes_over()


def test_a_hand_back_counts_on_the_lead_braking_as_hard_as_traffic_can_no_harder() -> None:
    """Behind a moving lead that brakes at once at its hardest, the program's stop comes
    through wherever `program_can_stop` said so; and it says so in cases a wall at the
    lead's position would refuse (the lead moves on while the ego stops)."""
    verdicts = set()
    for ego_speed, lead_speed, gap in itertools.product((6.0, 9.0, 14.0), (0.0, 5.0, 9.0),
                                                        (3.0, 6.0, 10.0)):
        env = _with_a_lead(gap=gap)[0]
        env.ego.speed, lead = ego_speed, env.road.vehicles[1]
        lead.speed = lead_speed
        if isinstance(lead, BrakingTraffic):
            lead.cruise = 0.0
        lead.target_speed = 0.0
        can = env.program_can_stop()
        wall = env.ego.speed ** 2 / (2 * MAX_BRAKE_DECEL) <= gap - env.STOP_MARGIN
        verdicts.add((can, wall))
        while env.ego.speed > 0.0 and not env.ego.crashed:
            env.step(EMERGENCY_STOP)
        assert not can or not env.ego.crashed, (ego_speed, lead_speed, gap)
        assert not can or route_lead_gap(env.road, env.ego) > 0.0, (ego_speed, lead_speed, gap)
    assert (True, False) in verdicts and (False, False) in verdicts


def test_drive_straight_starts_with_room_to_coast_to_its_target_speed() -> None:
    """No start where Table 1's least throttle cannot bring the ego down to V_TARGET
    before the sub-goal; the chain's start 16-19 steps before a lane change at 14 m/s was
    one (the DQN arrived at 10.1-10.9 m/s)."""
    env = TownDriveStraight()
    start = CHAINS["drive_straight>change_right_lane>drive_straight"][1]
    for seed in range(30):
        env.reset(seed=seed, options=start if seed % 2 else None)
        needed = coast_distance(float(env.ego.speed), env.V_TARGET, env.THROTTLE[0])
        assert env.room_to_slow() and float(env.features()[0]) >= needed


def test_a_hand_back_before_a_later_option_is_followed_by_a_stop_and_a_resume() -> None:
    """drive_straight hands back behind a braking lead far before the turn: the program
    stops, drive_straight resumes and reaches the trigger point (seeds found with the
    reference controllers; the turn itself may then fail)."""
    names, start = CHAINS["drive_straight>right_turn"]
    policies = [lambda env, obs, n=n: REFERENCE[n](env) for n in names]
    for seed in (1001, 1009):
        result = run_chain(names, policies, seed, start)
        assert result.stops >= 1 and result.completed >= 1, (seed, result)


def test_drive_straight_tracks_a_speed_its_followers_may_start_at() -> None:
    env = TOWN_OPTIONS["drive_straight"]()
    env.reset(seed=0)

    def r_v(speed: float) -> float:
        env.ego.speed = speed
        return env.reward_terms()["r_v"]

    best = max(np.linspace(0.0, 15.0, 61), key=r_v)
    assert all(OPTIONS[n].initiation.speed[0] <= best <= OPTIONS[n].initiation.speed[1] - 1.0
               for n in FOLLOWERS["drive_straight"]), best
    grid = make_town_env("drive_straight", "dqn")
    settles = {round(float(grid.action(a)[0]) * MAX_THROTTLE_ACCEL / DRAG, 6)
               for a in range(int(grid.action_space.n))}
    assert best in settles, (best, settles)  # the DQN can hold it


def test_handover_places_lie_in_the_followers_start_ranges() -> None:
    straight = TownDriveStraight.HANDOVER_BEFORE
    for turn in (TownLeftTurn, TownRightTurn):
        assert turn.START_BEFORE[0] <= straight <= turn.START_BEFORE[1]
    for change in (TownChangeLeftLane, TownChangeRightLane):
        env = change()
        starts = []
        for seed in range(20):  # drawn s along the two-lane section
            env.reset(seed=seed)
            starts.append(float(env.ego.lane.local_coordinates(env.ego.position)[0]))
        assert min(starts) < LANE_CHANGE_AT < max(starts)


@pytest.mark.parametrize(("turn", "speed"), list(itertools.product(
    (TownLeftTurn, TownRightTurn), (1.0, 5.0, 10.0))))
def test_a_turn_can_start_from_the_farthest_corner_of_its_initiation_set(
        turn: type[TownLeftTurn | TownRightTurn], speed: float) -> None:
    """Table 1 lets a turn only steer towards its side, so it turns from its first step.
    From the farthest start, 0.4 m and 0.05 rad towards the inside at the speed bound's
    either end, the least steer (the least it can turn) must keep it on the road through
    the junction: otherwise no policy could do the turn from there."""
    env = turn()
    env.reset(seed=0)
    approach = env.ego.lane_index
    inside = -1.0 if turn is TownLeftTurn else 1.0  # +lat and +heading are rightwards
    box = OPTIONS[turn.NAME].initiation
    env.place(env.ego, approach, short_of_line(env.road.network.get_lane(approach),
                                               turn.START_BEFORE[1]),
              inside * box.offset[1], inside * box.closing[1], speed)
    for vehicle in [v for v in env.road.vehicles if v is not env.ego]:
        env.road.vehicles.remove(vehicle)  # the road's geometry alone
    least = min(turn.STEER, key=abs)
    for _ in range(turn.TIME_LIMIT):
        _, _, terminated, _, _ = env.step(np.array([turn.THROTTLE[0], least]))
        assert not env.is_off_road(), (env.ego.lane_index, env.ego.position)
        if terminated:
            break
    assert env.goal_reached()


@pytest.mark.parametrize("chain", ["change_left_lane>drive_straight",
                                   "right_turn>drive_straight", "drive_straight>right_turn",
                                   "drive_straight>change_right_lane>drive_straight"])
def test_reference_controllers_hand_over_in_one_world(chain: str) -> None:
    names, start = CHAINS[chain]
    policies = [lambda env, obs, n=n: REFERENCE[n](env) for n in names]
    results = [run_chain(names, policies, seed, start) for seed in range(1001, 1005)]
    assert sum(r.success for r in results) >= 3, [r.completed for r in results]


@pytest.mark.parametrize("name", TOWN_NAMES)
def test_town_dqn_grid_includes_table_1_range_ends(name: str) -> None:
    env = make_town_env(name, "dqn")
    raw = env.unwrapped
    assert isinstance(raw, TownOptionEnv)
    low, high = raw.action_space.low, raw.action_space.high
    actions = np.array([env.action(a) for a in range(int(env.action_space.n))])
    assert actions.min(axis=0) == pytest.approx(low) and actions.max(axis=0) == (
        pytest.approx(high))
    env.reset(seed=0)
    env.step(0)  # the corner (low throttle, low steer) drives the ego
    assert raw.ego.control.throttle == pytest.approx(float(low[0]))


@pytest.mark.parametrize("name", ["left_turn", "right_turn"])
def test_turns_start_with_cross_traffic_the_ego_goes_before(name: str) -> None:
    env = TOWN_OPTIONS[name]()
    assert isinstance(env, TownLeftTurn | TownRightTurn)
    crossing = 0
    for seed in range(20):
        env.reset(seed=seed)
        in_junction, priority_ego, _ = junction_signals(env.road, env.ego)
        assert not in_junction or priority_ego == 1, seed  # the program released it
        for car in env.road.vehicles[1:]:
            crossing += 1
            lane = env.road.network.get_lane(car.lane_index)
            to_line = lane.length - StopLine.LENGTH - lane.local_coordinates(car.position)[0]
            # it can still stop comfortably after the ego has entered the junction
            assert to_line >= car.speed * env.ENTER_TIME + car.speed**2 / 10.0 - 1e-6
    assert crossing >= 20


def test_the_programs_stop_waits_out_a_whole_red() -> None:
    """The ego handed back at a red that has just begun waits all of it (66 s at S), and
    more, and may then resume: no fixed wait shorter than the longest red."""
    env = TOWN_OPTIONS["drive_straight"]()
    env.reset(seed=0, options={"route": ("S.s", "S.n")})
    env.road.vehicles = [env.ego]
    light = env.road.signals.light_for(env.goal_lane)
    assert light is not None
    ts = np.arange(0.0, light.phase.cycle, 0.05)
    t = next(float(t) for t in ts if light.state(t) == "red" and light.state(t - 0.05) != "red")
    env.road.signals.time = t
    env.road.signals.update(0.0)
    approach = env.road.network.get_lane(env.goal_lane)
    env.place(env.ego, env.goal_lane, short_of_line(approach, 12.0), speed=0.0)
    assert env.program_takes_over()
    assert program_stop(env)
    assert light.state(env.road.signals.time) == "green"


def test_a_chain_must_progress_option_by_option() -> None:
    """drive_straight > drive_straight > drive_straight used to 'succeed' with the car on
    its approach lane: the second one's sub-goal is where the first one ended. And a
    sequence the program never triggers is refused."""
    names = ("drive_straight",) * 3
    policies = [lambda env, obs: REFERENCE["drive_straight"](env)] * 3
    result = run_chain(names, policies, 1001, {"route": ("S.s", "S.n")})
    assert result.completed == 1 and not result.success
    with pytest.raises(ValueError, match="never follows left_turn"):
        run_chain(("left_turn", "right_turn"), policies[:2], 1001, {"route": ("S.s", "S.w")})
