"""Perception: spec signals computed on hand-placed road states."""

from __future__ import annotations

import numpy as np
import pytest

from hprl.agents.control import Control
from hprl.agents.envs import CAP, ManoeuvreEnv
from hprl.agents.perception import SIGNAL_TYPES, Perception
from hprl.agents.world import Traffic

from agents_scenes import scene


def spec_signal_names() -> set[str]:
    from importlib.resources import files

    text = files("hprl.specs").joinpath("driving.ltl").read_text()
    return {line.split()[1] for line in text.splitlines()
            if line.startswith(("signal ", "control "))}


def car(env: ManoeuvreEnv, lane: tuple[str, str, int], s: float, lat: float = 0.0,
        speed: float = 0.0) -> Traffic:
    vehicle = Traffic(env.road, [0.0, 0.0], speed=speed)
    env.place(vehicle, lane, s, lat=lat, speed=speed)
    env.road.vehicles.append(vehicle)
    return vehicle


def test_signal_names_and_types_match_the_spec() -> None:
    env = scene("drive_straight")
    signals = Perception(env)()
    assert set(signals) == set(SIGNAL_TYPES) == spec_signal_names()
    for name, value in signals.items():
        assert type(value) is SIGNAL_TYPES[name], name


def test_empty_road_caps_distances() -> None:
    env = scene("drive_straight")
    signals = Perception(env)()
    assert signals["dist_lead"] == CAP and signals["lat_gap"] == CAP
    assert signals["light"] == "green"  # no light on this road
    assert not signals["lane_change"] and not signals["in_junction"]
    assert (signals["priority_ego"], signals["priority_other"]) == (0, 0)


def test_lead_and_side_gaps() -> None:
    env = scene("drive_straight")
    env.place(env.ego, ("0", "1", 0), 100.0, lat=0.3, speed=9.0)
    car(env, ("0", "1", 0), 100.0 + 5.0 + 7.5)  # 7.5 m bumper gap ahead
    car(env, ("0", "1", 0), 100.0 - 20.0)  # behind: not a lead
    car(env, ("0", "1", 1), 102.0, lat=-0.5)  # beside, 4.0 - 0.5 - 0.3 - 2.0 = 1.2 m gap
    car(env, ("0", "1", 1), 130.0)  # other lane, not overlapping
    env.ego.control = Control(throttle=0.3, brake=0.1, steer=-0.05)
    signals = Perception(env)()
    assert signals["speed"] == pytest.approx(9.0)
    assert signals["dist_lead"] == pytest.approx(7.5)
    assert signals["lat_gap"] == pytest.approx(1.2)
    assert (signals["throttle"], signals["brake"], signals["steer"]) == pytest.approx(
        (0.3, 0.1, -0.05))


def test_lane_change_signals_and_target_gap() -> None:
    env = scene("change_left_lane")  # lane 1 -> lane 0
    env.place(env.ego, ("0", "1", 1), 100.0, speed=9.0)
    car(env, ("0", "1", 0), 100.0 + 12.0)  # target lane, front: rear bumper at 109.5
    car(env, ("0", "1", 0), 100.0 - 8.0)  # target lane, rear: front bumper at 94.5
    signals = Perception(env)()
    assert signals["lane_change"]
    assert signals["target_gap"] == pytest.approx(109.5 - 94.5)
    assert signals["lat_gap"] == CAP  # neither target-lane car overlaps the ego
    assert signals["lane_change_away"]  # no side neighbour to move towards
    # A car right beside the ego in the target lane: the change is towards it.
    car(env, ("0", "1", 0), 101.0)
    signals = Perception(env)()
    assert signals["lat_gap"] == pytest.approx(2.0)
    assert not signals["lane_change_away"]
    assert signals["target_gap"] == 0.0  # blocked
    # A neighbour on the other side (right) instead: changing left moves away from it.
    env.road.vehicles = [env.ego]
    car(env, ("0", "1", 1), 100.0, lat=4.0)
    assert Perception(env)()["lane_change_away"]


def test_junction_priority_nearer_then_first_in() -> None:
    env = scene("right_turn")
    approach = env.road.network.get_lane(("o0", "ir0", 0))
    env.place(env.ego, ("o0", "ir0", 0), approach.length - 5.0, speed=0.0)
    other = car(env, ("o1", "ir1", 0), approach.length - 15.0)  # farther from the centre
    signals = Perception(env)()
    assert signals["in_junction"]
    assert (signals["priority_ego"], signals["priority_other"]) == (1, 0)
    env.place(other, ("o1", "ir1", 0), approach.length - 2.0)  # now nearer
    signals = Perception(env)()
    assert (signals["priority_ego"], signals["priority_other"]) == (0, 1)
    env.junction_entry[id(env.ego)] = 0.0  # but the ego entered first
    signals = Perception(env)()
    assert (signals["priority_ego"], signals["priority_other"]) == (1, 0)
    env.place(other, ("il3", "o3", 0), 30.0)  # the other car has left: no junction conflict
    assert not Perception(env)()["in_junction"]


def test_entry_order_is_recorded_by_the_sim() -> None:
    env = scene("right_turn")
    other = car(env, ("ir1", "il3", 0), 1.0, speed=6.0)  # already inside
    for _ in range(3):
        env.step(Control(throttle=0.5, steer=0.3))
    assert env.junction_entry[id(other)] < env.junction_entry[id(env.ego)]
    assert np.isfinite(env.junction_entry[id(env.ego)])


def test_light_state_is_the_ego_lanes() -> None:
    env = scene("right_turn")
    env.reset(seed=0, options={"ego_light": "red"})
    assert Perception(env)()["light"] == "red"
    env.reset(seed=0)
    assert Perception(env)()["light"] == "green"
