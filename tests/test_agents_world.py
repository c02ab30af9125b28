"""Driving world: Control mapping, the bicycle-model ego, traffic lights and the red-light
count, the red-light runner, IDM constant isolation; on the town."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.envs.intersection_env import IntersectionEnv
from highway_env.vehicle.behavior import IDMVehicle

from hprl.agents.control import (
    EMERGENCY_STOP,
    MAX_BRAKE_DECEL,
    Control,
    acceleration,
    braking_closure,
    coast_distance,
)
from hprl.agents.town.env import TownEnv
from hprl.agents.town.traffic import TownRedLightRunner
from hprl.agents.town.world import TownTraffic, short_of_line
from hprl.agents.world import IDM_DEFAULTS, Phase, StopLine, Traffic


def test_control_validates_ranges() -> None:
    Control(throttle=1.0, brake=0.0, steer=-1.0)
    for bad in ({"throttle": 1.2}, {"brake": -0.1}, {"steer": 1.5}, {"throttle": float("nan")}):
        with pytest.raises(ValueError, match="Control"):
            Control(**bad)


def test_control_is_frozen() -> None:
    with pytest.raises(AttributeError):
        Control().throttle = 0.5  # type: ignore[misc]


def _scene(seed: int = 0) -> TownEnv:
    """The ego alone on the link's long straight (S's east exit towards U)."""
    env = TownEnv(config={"route": ("S.w", "U.e"), "start_s": 5.0})
    env.reset(seed=seed)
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
            x, v = x + v * dt, v + acceleration(control, v) * dt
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



def _at_red_line(red: bool) -> TownEnv:
    """The ego 0.5 m short of S.s's stop line (front bumper), its light just turned red
    or green."""
    probe = TownEnv(config={"route": ("S.s", "S.n")})
    probe.reset(seed=0)
    approach = probe.ego.route_plan[1]
    light = probe.signals.light_for(approach)
    assert light is not None
    wanted = "red" if red else "green"
    start = next(float(t) for t in np.arange(0.0, light.phase.cycle, 0.5)
                 if light.state(float(t)) == wanted != light.state(float(t) - 0.5))
    env = TownEnv(config={"route": ("S.s", "S.n"), "signal_start": float(start)})
    env.reset(seed=0)
    lane = env.road.network.get_lane(approach)
    env.place(env.ego, approach, short_of_line(lane, 0.5), speed=3.0)
    env.ego.follow(env.ego.route_plan, 1)
    return env


def test_ego_red_light_crossing_is_recorded() -> None:
    env = _at_red_line(red=True)
    info = env._info(None)
    assert info["light"] == "red"
    assert 0.0 <= info["dist_stop_line"] < 1.0
    for _ in range(3):
        _, _, _, _, info = env.step(Control(throttle=0.5))
    assert info["red_light_crossings"] == 1


def test_no_crossing_recorded_on_green() -> None:
    env = _at_red_line(red=False)
    assert env._info(None)["light"] == "green"
    for _ in range(3):
        _, _, _, _, info = env.step(Control(throttle=0.5))
    assert info["red_light_crossings"] == 0


def test_idm_car_stops_at_red_and_runner_does_not() -> None:
    """Two cars 40 m before the same red stop line: IDM traffic stops short of it, the
    red-light runner drives through."""
    env = _at_red_line(red=True)
    route, approach = env.ego.route_plan, env.ego.route_plan[1]
    lane = env.road.network.get_lane(approach)
    env.ego.speed = 0.0
    env.place(env.ego, route[0], 5.0, speed=0.0)  # out of the way, far back
    env.ego.follow(route, 0)
    stopper = env.road.add(TownTraffic, route, short_of_line(lane, 40.0), 8.0, leg=1,
                           target_speed=8.0)
    for _ in range(50):  # 10 s: the stopper stands at the line
        env.step(EMERGENCY_STOP)
    assert stopper.speed < 0.1
    s_stop = StopLine.s_on(lane)
    assert lane.local_coordinates(stopper.position)[0] + stopper.LENGTH / 2 < s_stop
    env.road.vehicles.remove(stopper)
    runner = env.road.add(TownRedLightRunner, route, short_of_line(lane, 40.0), 8.0, leg=1,
                          target_speed=8.0)
    for _ in range(30):  # 6 s more
        env.step(EMERGENCY_STOP)
    assert env.signals.state_for(approach) == "red"  # 16 s into a 20 s or longer red
    assert runner.lane_index != approach  # drove through its red light
    assert env.red_light_crossings == 0  # the ego held still


def _follower_trajectory(cls: type[IDMVehicle]) -> np.ndarray:
    """A car following the braking ego: its motion depends on the IDM constants."""
    env = _scene(seed=3)
    env.ego.speed = 10.0
    lane = env.road.network.get_lane(env.ego.lane_index)
    s = lane.local_coordinates(env.ego.position)[0]
    follower = cls(env.road, lane.position(s - 18.0, 0.0), float(lane.heading_at(s)), 10.0,
                   target_speed=10.0, enable_lane_change=False)
    env.road.vehicles.append(follower)
    positions = []
    for _ in range(30):
        env.step(EMERGENCY_STOP)
        positions.append(follower.position.copy())
    return np.array(positions)


def test_intersection_env_mutation_does_not_leak_into_the_town() -> None:
    """highway-env's IntersectionEnv reset overwrites IDMVehicle's constants: plain IDM
    cars drive differently afterwards, the town's pinned traffic does not."""
    saved = {name: getattr(IDMVehicle, name) for name in IDM_DEFAULTS}
    try:
        before = _follower_trajectory(Traffic)
        plain_before = _follower_trajectory(IDMVehicle)
        IntersectionEnv().reset(seed=0)
        assert IDM_DEFAULTS["DISTANCE_WANTED"] != IDMVehicle.DISTANCE_WANTED  # it does mutate
        after = _follower_trajectory(Traffic)
        plain_after = _follower_trajectory(IDMVehicle)
    finally:
        for name, value in saved.items():
            setattr(IDMVehicle, name, value)
    np.testing.assert_array_equal(before, after)
    assert not np.allclose(plain_before, plain_after)  # unpinned IDM cars would have changed
