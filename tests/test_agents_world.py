"""Driving world: Control mapping, traffic lights, red-light runner, IDM constant isolation."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.envs.intersection_env import IntersectionEnv
from highway_env.vehicle.behavior import IDMVehicle

from hprl.agents.control import (
    EMERGENCY_STOP,
    MAX_BRAKE_DECEL,
    Control,
    braking_closure,
    coast_distance,
)
from hprl.agents.envs import ManoeuvreEnv, make_env
from hprl.agents.world import (
    IDM_DEFAULTS,
    Phase,
    RedLightRunner,
    StopLine,
    Traffic,
    preserved_idm_constants,
)


def test_control_validates_ranges() -> None:
    Control(throttle=1.0, brake=0.0, steer=-1.0)
    for bad in ({"throttle": 1.2}, {"brake": -0.1}, {"steer": 1.5}, {"throttle": float("nan")}):
        with pytest.raises(ValueError, match="Control"):
            Control(**bad)


def test_control_is_frozen() -> None:
    with pytest.raises(AttributeError):
        Control().throttle = 0.5  # type: ignore[misc]


def _scene(name: str = "drive_straight", seed: int = 0) -> ManoeuvreEnv:
    env = make_env(name).unwrapped
    assert isinstance(env, ManoeuvreEnv)
    env.reset(seed=seed)
    env.road.vehicles = [env.ego]  # hand-built scenes start from the ego alone
    return env


def test_full_brake_decelerates_at_about_8_mps2() -> None:
    env = _scene()
    env.ego.speed = 15.0
    env.step(EMERGENCY_STOP)  # one policy step = 0.2 s
    assert env.ego.speed == pytest.approx(15.0 - MAX_BRAKE_DECEL * 0.2, abs=1e-6)
    for _ in range(20):
        env.step(EMERGENCY_STOP)
    assert env.ego.speed == 0.0  # stops, never reverses


def test_throttle_settles_at_bounded_speed() -> None:
    env = _scene()
    env.ego.speed = 5.0
    for _ in range(150):
        env.step(Control(throttle=0.5))
    assert env.ego.speed == pytest.approx(10.0, abs=0.3)


def test_coast_distance_is_the_integrated_drag() -> None:
    """Against a fine Euler integration of `Control.acceleration` (the oracle)."""
    for speed, to_speed, throttle in ((15.0, 8.0, 0.2), (12.0, 10.0, 0.2), (9.0, 7.0, 0.3)):
        control, v, x, dt = Control(throttle=throttle), speed, 0.0, 1e-4
        while v > to_speed:
            x, v = x + v * dt, v + control.acceleration(v) * dt
        assert coast_distance(speed, to_speed, throttle) == pytest.approx(x, abs=0.01)
    assert coast_distance(5.0, 8.0, 0.2) == 0.0
    assert coast_distance(10.0, 3.0, 0.2) == float("inf")  # throttle 0.2 settles at 4 m/s


def test_braking_closure_is_the_most_two_braking_cars_close_up() -> None:
    """Against a fine integration of both cars braking to a stop, over speeds and the
    front car's deceleration below, at and above the emergency stop's."""
    dt = 1e-4
    for rear in (0.0, 5.0, 9.0, 15.0):
        for front in (0.0, 4.0, 9.0, 14.0):
            for decel in (4.0, 6.0, MAX_BRAKE_DECEL, 10.0):
                v_r, v_f, closing, most = rear, front, 0.0, 0.0
                while v_r > 0.0 or v_f > 0.0:
                    closing += (v_r - v_f) * dt
                    most = max(most, closing)
                    v_r = max(v_r - MAX_BRAKE_DECEL * dt, 0.0)
                    v_f = max(v_f - decel * dt, 0.0)
                assert braking_closure(rear, front, decel) == pytest.approx(most, abs=0.01), (
                    rear, front, decel)
    with pytest.raises(ValueError, match="front_decel"):
        braking_closure(9.0, 5.0, 0.0)  # the worst case is the front car braking: > 0


def test_phase_cycle() -> None:
    phase = Phase(green=10.0, yellow=2.0, red=8.0)
    assert [phase.state_at(t) for t in (0.0, 9.9, 10.5, 12.0, 19.9, 20.0)] == [
        "green", "green", "yellow", "red", "red", "green"]
    with pytest.raises(ValueError):
        Phase(green=-1.0)


def _light_scene() -> ManoeuvreEnv:
    env = make_env("right_turn").unwrapped
    assert isinstance(env, ManoeuvreEnv)
    env.reset(seed=0, options={"ego_light": "red"})
    env.road.vehicles = [env.ego]
    return env


def test_idm_car_stops_at_red_and_runner_does_not() -> None:
    env = _light_scene()
    env.ego.speed = 0.0
    assert env.signals.state_for(("o1", "ir1", 0)) == "red"
    stopper = env._add_traffic(("o1", "ir1", 0), 60.0, 8.0, destination="o3")
    runner = env._add_traffic(("o3", "ir3", 0), 60.0, 8.0, cls=RedLightRunner,
                              destination="o1")
    for _ in range(40):  # 8 s of red
        env.step(EMERGENCY_STOP)
    lane = env.road.network.get_lane(("o1", "ir1", 0))
    s_stop = lane.length - StopLine.LENGTH
    assert stopper.speed < 0.1
    assert lane.local_coordinates(stopper.position)[0] + stopper.LENGTH / 2 < s_stop
    assert runner.lane_index[0] != "o3"  # drove through its red light
    assert env.red_light_crossings == 0  # the ego held still


def test_ego_red_light_crossing_is_recorded() -> None:
    env = _light_scene()
    info = env._info(None)
    assert info["light"] == "red"
    assert 0.0 <= info["dist_stop_line"] < 1.0
    for _ in range(3):
        _, _, _, _, info = env.step(Control(throttle=0.5, steer=0.3))
    assert info["red_light_crossings"] == 1


def test_no_crossing_recorded_on_green() -> None:
    env = make_env("right_turn").unwrapped
    assert isinstance(env, ManoeuvreEnv)
    env.reset(seed=0)
    for _ in range(3):
        _, _, _, _, info = env.step(Control(throttle=0.5, steer=0.3))
    assert info["red_light_crossings"] == 0


def _follower_trajectory(cls: type[IDMVehicle]) -> np.ndarray:
    """A car following the braking ego: its motion depends on the IDM constants."""
    env = _scene(seed=3)
    env.ego.speed = 10.0
    follower = cls(env.road, env.ego.position - np.array([18.0, 0.0]), 0.0, 10.0,
                   target_speed=10.0, enable_lane_change=False)
    env.road.vehicles.append(follower)
    positions = []
    for _ in range(30):
        env.step(EMERGENCY_STOP)
        positions.append(follower.position.copy())
    return np.array(positions)


def _mutate_globals_like_intersection_env() -> None:
    IntersectionEnv().reset(seed=0)


def test_intersection_env_mutation_does_not_leak_into_scenarios() -> None:
    with preserved_idm_constants():
        before = _follower_trajectory(Traffic)
        plain_before = _follower_trajectory(IDMVehicle)
        _mutate_globals_like_intersection_env()
        mutated = IDMVehicle.DISTANCE_WANTED
        assert mutated != IDM_DEFAULTS["DISTANCE_WANTED"]  # it does mutate
        after = _follower_trajectory(Traffic)
        plain_after = _follower_trajectory(IDMVehicle)
    np.testing.assert_array_equal(before, after)
    assert not np.allclose(plain_before, plain_after)  # unpinned IDM cars would have changed


def test_preserved_idm_constants_restores_globals() -> None:
    saved = {name: getattr(IDMVehicle, name) for name in IDM_DEFAULTS}
    with preserved_idm_constants():
        _mutate_globals_like_intersection_env()
    assert {name: getattr(IDMVehicle, name) for name in IDM_DEFAULTS} == saved
