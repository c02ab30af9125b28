"""Scenes with real conflict in the town option envs (issue 10, item 5): target-lane traffic
with gaps below and above C_EPS (the shield holds the ego while below), stopped leads a
constant steer cannot clear, braking leads, and drive_straight handing the ego back to the
program where it must brake."""

from __future__ import annotations

import numpy as np
import pytest

from hprl.agents.perception import target_gap
from hprl.agents.rewards import C1, spec_const
from hprl.agents.town.option_envs.base import TownOptionEnv
from hprl.agents.town.option_envs.drive_straight import TownDriveStraight
from hprl.agents.town.option_envs.lane_change import TownChangeLeftLane, TownChangeRightLane
from hprl.agents.town.options import OPTIONS, handover_gaps
from hprl.agents.town.perception import route_lead_gap
from hprl.agents.town.priority import own_light
from hprl.agents.town.reference import REFERENCE
from hprl.agents.town.traffic import BrakingTraffic
from hprl.agents.world import StopLine

LANE_CHANGES = (TownChangeLeftLane, TownChangeRightLane)


def _episode(env: TownOptionEnv, policy: object, seed: int) -> dict[str, object]:
    env.reset(seed=seed)
    info: dict[str, object] = {}
    for _ in range(env.TIME_LIMIT):
        action = policy(env) if callable(policy) else np.asarray(policy)
        _, _, terminated, _, info = env.step(action)
        if terminated:
            break
    return info


def _gap_now(env: TownChangeLeftLane | TownChangeRightLane) -> float:
    others = [v for v in env.road.vehicles if v is not env.ego]
    return target_gap(env.ego, env.road.network.get_lane(env.goal_lane), others)


@pytest.mark.parametrize("cls", LANE_CHANGES)
def test_target_lane_gaps_fall_below_and_above_c_eps(cls: type[TownChangeLeftLane]) -> None:
    env, c_eps = cls(), spec_const("C_EPS")
    free = []  # bumper to bumper between the target-lane pair
    for seed in range(40):
        env.reset(seed=seed)
        lane = env.road.network.get_lane(env.goal_lane)
        pair = sorted(float(lane.local_coordinates(v.position)[0]) for v in env.road.vehicles
                      if v.lane_index == env.goal_lane)
        if len(pair) == 2:
            free.append(pair[1] - pair[0] - env.ego.LENGTH)
            assert 0.0 < free[-1] < 40.0
    assert sum(f < c_eps for f in free) >= 3 and sum(f >= c_eps for f in free) >= 3, free


@pytest.mark.parametrize("cls", LANE_CHANGES)
def test_the_lead_keeps_its_lane_where_the_egos_route_changes_lanes(
        cls: type[TownChangeLeftLane]) -> None:
    """The lead starts on the ego's lane but on a route of its own: it followed the ego's
    planned lane change before, and cut into the target lane at the end of the two-lane
    section, beside the ego (2 of 100 change_right_lane > drive_straight DQN chains)."""
    env = cls()
    for seed in range(10):
        env.reset(seed=seed)
        lead = next(v for v in env.road.vehicles if v is not env.ego
                    and v.lane_index == env.ego.lane_index)
        segments = [lane[:2] for lane in lead.route_plan]
        assert len(segments) == len(set(segments)), lead.route_plan  # no lane change
        assert [lane[:2] for lane in env.ego.route_plan].count(env.ego.lane_index[:2]) >= 2


@pytest.mark.parametrize("cls", LANE_CHANGES)
def test_the_shield_holds_the_ego_while_the_target_gap_is_below_c_eps(
        cls: type[TownChangeLeftLane]) -> None:
    env, c_eps = cls(), spec_const("C_EPS")
    seed = next(s for s in range(200) if (env.reset(seed=s), _gap_now(env) < c_eps)[1])
    env.reset(seed=seed)
    _, heading_error, _ = env.handover_state(env.ego.lane_index)
    sharp = env.action_space.high if env.action_space.high[1] > 0 else env.action_space.low
    held = 0
    while _gap_now(env) < c_eps and held < 10:
        _, _, _, _, info = env.step(np.array([1.0, float(sharp[1])]))
        held += 1
        assert env.ego.control.brake == 1.0 and env.ego.control.steer == 0.0
        assert info["shield_holds"] == held
    assert held > 0
    # not a degree of the agent's sharp steer got through while held
    assert env.handover_state(env.ego.lane_index)[1] == pytest.approx(heading_error, abs=1e-6)


@pytest.mark.parametrize("cls", LANE_CHANGES)
def test_a_tight_lead_defeats_a_constant_steer_that_the_reference_clears(
        cls: type[TownChangeLeftLane]) -> None:
    env = cls()
    low, high = env.action_space.low, env.action_space.high
    gentle, sharp = sorted((float(low[1]), float(high[1])), key=abs)
    tight = cleared = hit = 0
    for seed in range(1000, 1012):
        env.reset(seed=seed)
        if not env.tight:
            continue
        tight += 1
        lead = env.road.vehicles[1]
        assert lead.speed == 0.0
        start = OPTIONS[env.NAME].initiation  # the most head start a start can have
        most = start.offset[1] + env.HEAD_START_PER_RAD * start.closing[1]
        assert route_lead_gap(env.road, env.ego) <= env.TIGHT_GAP[1] + env.TIGHT_SLOPE * most
        reference = _episode(env, REFERENCE[env.NAME], seed)
        cleared += bool(reference["success"])
        hit += not _episode(env, [0.45, gentle], seed)["success"]  # hits the lead
        steep = _episode(env, [0.45, sharp], seed)  # clears it, far too steep to hand over
        assert not steep["success"]
        rewards = steep["rewards"]
        assert isinstance(rewards, dict) and rewards["r_c"] == -C1
    assert tight >= 6 and cleared >= tight - 1 and hit >= 0.75 * tight, (tight, cleared, hit)


@pytest.mark.parametrize("cls", LANE_CHANGES)
def test_queued_starts_reach_closer_to_the_lead_than_the_program_begins_a_change(
        cls: type[TownChangeLeftLane]) -> None:
    """The program stops behind a stopped car as close as 6.0 m and begins a change only
    from CLEAR_LEAD: the env starts an ego at rest closer than that (QUEUED_GAP), moving
    ones from TIGHT_GAP; both less the start's head start towards the target lane."""
    from hprl.agents.program.driver import CLEAR_LEAD

    assert cls.QUEUED_GAP[0] < CLEAR_LEAD == cls.TIGHT_GAP[0]
    env = cls()
    side = 1.0 if env.TO_LANE > env.FROM_LANE else -1.0
    gaps: dict[bool, list[float]] = {True: [], False: []}
    for seed in range(60):
        env.reset(seed=seed)
        if not env.tight:
            continue
        lat, heading_error, _ = env.handover_state(env.ego.lane_index)
        shift = -env.TIGHT_SLOPE * side * (lat + env.HEAD_START_PER_RAD * heading_error)
        gaps[env.queued].append(route_lead_gap(env.road, env.ego) - shift)
        assert env.ego.speed == 0.0 or not env.queued, seed
    for queued, (low, high) in ((True, cls.QUEUED_GAP), (False, cls.TIGHT_GAP)):
        assert len(gaps[queued]) >= 15
        assert low - 1e-6 <= min(gaps[queued]) and max(gaps[queued]) <= high + 1e-6
    assert min(gaps[True]) < CLEAR_LEAD - 0.3


@pytest.mark.parametrize("cls", LANE_CHANGES)
def test_a_start_without_a_lead_is_neither_tight_nor_queued(
        cls: type[TownChangeLeftLane]) -> None:
    """The kind of start is drawn with the lead: an env that draws no lead does not keep
    the previous episode's (a queued flag left over would stop a moving ego)."""
    no_lead = type("NoLead", (cls,), {"LEAD_PROBABILITY": 0.0})()
    no_lead.tight = no_lead.queued = True  # what a tight, queued episode leaves
    no_lead.reset(seed=0)
    assert not no_lead.tight and not no_lead.queued
    assert no_lead.ego.speed > 0.0  # not stopped as a queued start is


def test_drive_straight_leads_may_brake_and_start_beyond_the_safe_gap() -> None:
    env, safe = TownDriveStraight(), spec_const("SAFE_GAP_LON")
    braking = 0
    for seed in range(30):
        env.reset(seed=seed)
        if len(env.road.vehicles) > 1:
            assert route_lead_gap(env.road, env.ego) >= safe + env.LEAD_GAP[0] - 1e-6
        assert not env.program_takes_over()  # the program triggered it where it may drive
        for lead in env.road.vehicles[1:]:
            if isinstance(lead, BrakingTraffic):
                braking += 1
                before = lead.speed
                env.road.signals.time = lead.brake_at
                for _ in range(20):
                    env.step(np.array([0.2, 0.0]))
                assert lead.speed < before - 2.0 or env.ego.crashed or env.program_takes_over()
                slow = lead.speed
                env.road.signals.time = lead.release_at
                lead.act()
                assert lead.target_speed == lead.cruise > slow  # it drives on
    assert braking >= 3


def _put_ego(env: TownDriveStraight, s: float, speed: float) -> None:
    env.place(env.ego, env.goal_lane, s, speed=speed)


def test_drive_straight_hands_back_to_the_program_within_the_safe_gap() -> None:
    env, safe = TownDriveStraight(), spec_const("SAFE_GAP_LON")
    seed = next(s for s in range(50) if (env.reset(seed=s), len(env.road.vehicles) > 1)[1])
    for speed, expect in ((6.0, True), (15.0, False)):  # the e-stop needs 2.3 m / 14 m
        env.reset(seed=seed)
        lead = env.road.vehicles[1]
        lane = env.road.network.get_lane(lead.lane_index)
        s_lead = float(lane.local_coordinates(lead.position)[0])
        lead.speed = lead.target_speed = 0.0
        env.place(env.ego, lead.lane_index, s_lead - env.ego.LENGTH - (safe + 0.3),
                  speed=speed)
        _, _, terminated, _, info = env.step(np.array([0.2, 0.0]))
        assert terminated and route_lead_gap(env.road, env.ego) < safe
        assert info["to_program"] is expect and info["success"] is expect
        rewards = info["rewards"]
        assert isinstance(rewards, dict)
        assert rewards["r_sub_goal"] == 0.0  # no bonus for running up to a lead
        assert rewards["r_c"] == (0.0 if expect else -C1)


def test_drive_straight_hands_back_before_a_red_stop_line() -> None:
    env = TownDriveStraight()
    for seed in range(100):
        env.reset(seed=seed)
        if env.road.signals.light_for(env.goal_lane) and len(env.road.vehicles) == 1:
            break
    light = env.road.signals.light_for(env.goal_lane)
    assert light is not None
    red = next(t for t in np.arange(0.0, 90.0, 0.5) if light.state(float(t)) == "red")
    env.road.signals.time = float(red)
    env.road.signals.update(0.0)
    lane = env.road.network.get_lane(env.goal_lane)
    line = float(lane.length) - StopLine.LENGTH
    # farther than RED_HANDOVER: drives on; then within it and able to stop: handed back
    _put_ego(env, line - env.ego.LENGTH / 2 - env.RED_HANDOVER - 8.0, 6.0)
    assert own_light(env.road, env.ego) == "red" and not env.program_takes_over()
    info: dict[str, object] = {}
    for _ in range(20):
        _, _, terminated, _, info = env.step(np.array([0.3, 0.0]))
        if terminated:
            break
    assert terminated and info["to_program"] and info["success"]
    assert 0.0 < env.stop_line_ahead() <= env.RED_HANDOVER
    assert info["red_light_crossings"] == 0


def test_a_hand_back_must_be_a_state_drive_straight_resumes_from() -> None:
    assert handover_gaps() == []
    box = OPTIONS["drive_straight"].to_program
    assert box is not None and box.within(OPTIONS["drive_straight"].initiation)
    env = TownDriveStraight()
    seed = next(s for s in range(50) if (env.reset(seed=s), len(env.road.vehicles) > 1)[1])
    env.reset(seed=seed)
    lead = env.road.vehicles[1]
    lane = env.road.network.get_lane(lead.lane_index)
    s_lead = float(lane.local_coordinates(lead.position)[0])
    lead.speed = lead.target_speed = 0.0
    # slow and within the gap, but 2.5 m off the lane centre: the program could stop it,
    # drive_straight could not resume
    env.place(env.ego, lead.lane_index, s_lead - env.ego.LENGTH - 14.0, lat=2.5, speed=4.0)
    assert env.program_takes_over() and env.program_can_stop() and not env.is_success()
    assert env.failed()
