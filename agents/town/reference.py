"""Reference controllers inside Table 1's ranges: witnesses that each option's termination
set is reachable from its initiation set, and the stand-in agents for handover chains until
the models are retrained on the town. Not learned, not shipped as agents.

Each maps an option env to a raw `[throttle, steer]` action from the env's own state.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hprl.agents.town.manoeuvres import TownOptionEnv

Controller = Callable[[TownOptionEnv], np.ndarray]

CRUISE = 8.0  # m/s (ours)


def _clip(env: TownOptionEnv, throttle: float, steer: float) -> np.ndarray:
    low, high = env.action_space.low, env.action_space.high
    return np.clip(np.array([throttle, steer], dtype=np.float32), low, high)


def _lane_feedback(env: TownOptionEnv, k_heading: float, k_offset: float) -> float:
    lat, heading_error, _ = env.handover_state(env.ego.lane_index)
    return -k_heading * heading_error - k_offset * lat


def drive_straight(env: TownOptionEnv) -> np.ndarray:
    """Heading and offset feedback; throttle towards CRUISE."""
    throttle = 0.2 * CRUISE / 4.0 + 0.1 * (CRUISE - env.ego.speed)
    return _clip(env, throttle, _lane_feedback(env, 1.0, 0.15))


def turn(feed_forward: float) -> Controller:
    """The connector's curvature as feed-forward steer, plus lane feedback."""
    def control(env: TownOptionEnv) -> np.ndarray:
        on_exit = env.ego.lane_index == env.goal_lane
        steer = (0.0 if on_exit else feed_forward) + _lane_feedback(env, 2.0, 0.4)
        return _clip(env, 0.35, steer)
    return control


def lane_change(env: TownOptionEnv) -> np.ndarray:
    """The least steer towards the target (the least yaw on arrival)."""
    low, high = env.action_space.low, env.action_space.high
    gentle = low[1] if abs(low[1]) < abs(high[1]) else high[1]
    return _clip(env, 0.45, float(gentle))


REFERENCE: dict[str, Controller] = {
    "drive_straight": drive_straight,
    "left_turn": turn(-0.30),
    "right_turn": turn(0.40),
    "change_left_lane": lane_change,
    "change_right_lane": lane_change,
}
