"""Manoeuvre envs: paper observation/action spaces, reward terms and episode ends on
hand-built road states."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from hprl.agents.catalog import NAMES
from hprl.agents.control import Control
from hprl.agents.envs import ManoeuvreEnv, make_env
from hprl.agents.rewards import C1, C2, C3, R_SUB_GOAL
from hprl.agents.world import Traffic

from agents_scenes import scene

PAPER_OBS = {
    "drive_straight": ("dx_target", "dx_centre", "v_ego", "dx_lead"),
    "left_turn": ("dx_centre", "dx_target", "dx_nearest", "v_ego", "d_angle"),
    "right_turn": ("dx_centre", "dx_target", "dx_nearest", "v_ego", "d_angle"),
    "change_left_lane": ("yaw_ego", "d_yaw", "dx_target", "v_ego"),
    "change_right_lane": ("yaw_ego", "d_yaw", "dx_target", "v_ego"),
}
TABLE_1 = {  # (throttle range, steer range), right steer positive
    "drive_straight": ((0.2, 1.0), (-0.1, 0.1)),
    "left_turn": ((0.3, 0.6), (-0.5, -0.2)),
    "right_turn": ((0.3, 0.6), (0.2, 0.5)),
    "change_left_lane": ((0.4, 0.5), (-0.3, -0.1)),
    "change_right_lane": ((0.4, 0.5), (0.1, 0.3)),
}


@pytest.mark.parametrize("name", NAMES)
def test_spaces_match_paper_and_table_1(name: str) -> None:
    env = make_env(name)
    base = env.unwrapped
    assert isinstance(base, ManoeuvreEnv)
    assert PAPER_OBS[name] == base.OBS_NAMES
    assert env.observation_space.shape == (len(PAPER_OBS[name]),)
    (t_lo, t_hi), (s_lo, s_hi) = TABLE_1[name]
    np.testing.assert_allclose(env.action_space.low, [t_lo, s_lo])
    np.testing.assert_allclose(env.action_space.high, [t_hi, s_hi])
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    assert env.spec is not None and env.spec.max_episode_steps


@pytest.mark.parametrize("name", NAMES)
def test_learner_wrappers_stay_in_range(name: str) -> None:
    (t_lo, t_hi), (s_lo, s_hi) = TABLE_1[name]
    dqn = make_env(name, "dqn")
    assert isinstance(dqn.action_space, gym.spaces.Discrete)
    ddpg = make_env(name, "ddpg")
    np.testing.assert_allclose(ddpg.action_space.low, [-1, -1])
    for env, actions in ((dqn, range(int(dqn.action_space.n))), (ddpg, [[-1, -1], [1, 1]])):
        env.reset(seed=0)
        for a in actions:
            env.step(np.asarray(a))
            control = env.unwrapped.ego.control  # type: ignore[attr-defined]
            assert t_lo - 1e-6 <= control.throttle <= t_hi + 1e-6
            assert s_lo - 1e-6 <= control.steer <= s_hi + 1e-6
            assert control.brake == 0.0
        obs, _ = env.reset(seed=0)
        assert np.all(np.abs(obs) <= 1.0)


def test_straight_observation_and_reward_terms() -> None:
    env = scene("drive_straight")
    lane = env.lane_index
    env.place(env.ego, lane, 40.0, lat=0.5, speed=8.0)
    lead = Traffic(env.road, [0.0, 0.0], speed=8.0, target_speed=8.0)
    env.place(lead, lane, 40.0 + 5.0 + 12.0)  # centres 17 m apart: 12 m bumper gap
    env.road.vehicles.append(lead)
    dx_t, dx_c, v, dx_lon = env.features()
    assert dx_c == pytest.approx(0.5)
    assert v == pytest.approx(8.0)
    assert dx_lon == pytest.approx(12.0)
    assert dx_t == pytest.approx(np.hypot(150.0 - 40.0, 0.5))
    terms = env.reward_terms()
    assert terms == pytest.approx({"r_c": 0.0, "r_l": -0.5, "r_v": -0.2, "r_lon": 12.0 / 20.0,
                                   "r_t": -dx_t / 120.0, "r_sub_goal": 0.0})
    env.ego.speed = 12.0  # above target: β = +1, still a penalty
    assert env.reward_terms()["r_v"] == pytest.approx(-0.2)


def test_straight_collision_ends_episode_with_c1() -> None:
    env = scene("drive_straight")
    other = Traffic(env.road, [0.0, 0.0], speed=0.0)
    env.place(other, env.lane_index, 40.0 + 4.0)
    env.place(env.ego, env.lane_index, 40.0, speed=10.0)
    env.road.vehicles.append(other)
    _, reward, terminated, _, info = env.step(Control(throttle=1.0))
    assert terminated and info["crashed"] and not info["success"]
    assert info["rewards"]["r_c"] == -C1
    assert reward < -C1 + 5


def test_straight_sub_goal_and_off_road() -> None:
    env = scene("drive_straight")
    env.place(env.ego, env.lane_index, 149.5, speed=10.0)
    _, reward, terminated, _, info = env.step(Control(throttle=0.5))
    assert terminated and info["success"] and info["rewards"]["r_sub_goal"] == R_SUB_GOAL
    assert reward > R_SUB_GOAL - 2
    env = scene("drive_straight")
    env.place(env.ego, ("0", "1", 0), 60.0, lat=-2.5, heading_error=-0.3, speed=10.0)
    _, _, terminated, _, info = env.step(Control(throttle=0.5, steer=-0.1))
    assert terminated and info["off_road"] and not info["success"]
    assert info["rewards"]["r_c"] == -C1


@pytest.mark.parametrize("name", ["left_turn", "right_turn"])
def test_turn_observation_reward_and_success(name: str) -> None:
    env = scene(name)
    arc = env.route[1]
    length = env.road.network.get_lane(arc).length
    env.place(env.ego, arc, length / 2, lat=0.4, heading_error=0.1, speed=7.0)
    dx_c, _, dx_n, v, d_angle = env.features()
    assert (dx_c, v, d_angle) == pytest.approx((0.4, 7.0, 0.1))
    assert dx_n == 200.0  # nothing else on the road: capped
    terms = env.reward_terms()
    assert terms["r_l"] == pytest.approx(-0.4) and terms["r_a"] == pytest.approx(-0.1)
    assert terms["r_n"] == 1.0 and terms["r_sub_goal"] == 0.0
    assert not env.is_success()
    env.place(env.ego, env.route[2], 3.0, lat=0.2, speed=7.0)
    assert env.is_success() and env.reward_terms()["r_sub_goal"] == R_SUB_GOAL
    env.place(env.ego, env.route[2], 3.0, lat=1.5, speed=7.0)
    assert not env.is_success()  # in the exit lane but not centred
    env.place(env.ego, arc, length / 2, lat=4.5, speed=7.0)
    assert env.is_off_road() and env.reward_terms()["r_c"] == -C1


@pytest.mark.parametrize(("name", "target"), [("change_left_lane", 0), ("change_right_lane", 1)])
def test_lane_change_reward_terms(name: str, target: int) -> None:
    env = scene(name)
    assert env.target_lane == ("0", "1", target)
    env.place(env.ego, ("0", "1", 1 - target), 50.0, heading_error=0.2, speed=9.0)
    env.ego.control = Control(throttle=0.45, steer=0.2 if target else -0.2)
    yaw, d_yaw, dx_t, v = env.features()
    assert (yaw, d_yaw, v) == pytest.approx((0.2, 0.2, 9.0))
    assert dx_t == pytest.approx(np.hypot(60.0 - 50.0, 4.0))
    assert env.reward_terms() == pytest.approx(
        {"r_c": 0.0, "r_ch": -C2, "r_st": 0.0, "r_yaw": -0.2, "r_sub_goal": 0.0})
    env.place(env.ego, ("0", "1", target), 50.0, lat=(1.5 if target == 0 else -1.5),
          heading_error=0.1, speed=9.0)
    terms = env.reward_terms()  # in the target lane, still steering
    assert terms["r_ch"] == 0.0 and terms["r_st"] == pytest.approx(-C3 * 0.2)
    assert not env.is_success()
    env.place(env.ego, ("0", "1", target), 50.0, lat=0.5, speed=9.0)
    assert env.is_success()


def test_time_limit_truncates() -> None:
    env = make_env("change_right_lane")
    env.reset(seed=0)
    env.unwrapped.road.vehicles = [env.unwrapped.ego]  # type: ignore[attr-defined]
    steps, truncated = 0, False
    while not truncated:  # slowest speed, straight wheels: never reaches the target lane
        _, _, terminated, truncated, _ = env.step(Control())
        assert not terminated
        steps += 1
    assert env.spec is not None and steps == env.spec.max_episode_steps


def test_unknown_names() -> None:
    with pytest.raises(ValueError, match="unknown agent"):
        make_env("fly")
    with pytest.raises(ValueError, match="unknown algo"):
        make_env("drive_straight", "ppo")
