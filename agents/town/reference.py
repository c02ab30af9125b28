"""Reference controllers inside Table 1's ranges: witnesses that each option's termination
set is reachable from its initiation set, and the floor a trained agent is compared with.
Not learned, not shipped as agents.

Each maps an option env to a raw `[throttle, steer]` action from the env's own state.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hprl.agents.control import DRAG, MAX_THROTTLE_ACCEL
from hprl.agents.town.option_envs.base import TownOptionEnv

Controller = Callable[[TownOptionEnv], np.ndarray]

CRUISE = 8.0  # m/s (ours)
#: Gains (ours, tuned by simulation): throttle per m/s of speed error; steer per rad of
#: heading error and per m of lateral offset, on a straight lane and in a turn
SPEED_GAIN = 0.1
STRAIGHT_GAINS = (1.0, 0.15)
TURN_GAINS = (2.0, 0.4)
#: constant throttle of a turn and of a lane change (ours)
TURN_THROTTLE = 0.35
LANE_CHANGE_THROTTLE = 0.5
#: steer that follows the connector's curvature (ours): left and right turn
LEFT_FEED_FORWARD = -0.30
RIGHT_FEED_FORWARD = 0.40


def _clip(env: TownOptionEnv, throttle: float, steer: float) -> np.ndarray:
    low, high = env.action_space.low, env.action_space.high
    return np.clip(np.array([throttle, steer], dtype=np.float32), low, high)


def _lane_feedback(env: TownOptionEnv, k_heading: float, k_offset: float) -> float:
    lat, heading_error, _ = env.handover_state(env.ego.lane_index)
    return -k_heading * heading_error - k_offset * lat


def drive_straight(env: TownOptionEnv) -> np.ndarray:
    """Heading and offset feedback; the throttle that holds CRUISE against the drag, plus
    speed feedback."""
    throttle = DRAG * CRUISE / MAX_THROTTLE_ACCEL + SPEED_GAIN * (CRUISE - env.ego.speed)
    return _clip(env, throttle, _lane_feedback(env, *STRAIGHT_GAINS))


def turn(feed_forward: float) -> Controller:
    """The connector's curvature as feed-forward steer, plus lane feedback."""
    def control(env: TownOptionEnv) -> np.ndarray:
        on_exit = env.ego.lane_index == env.goal_lane
        steer = (0.0 if on_exit else feed_forward) + _lane_feedback(env, *TURN_GAINS)
        return _clip(env, TURN_THROTTLE, steer)
    return control


#: rad of yaw towards the target lane up to which a lane change steers sharply (ours)
SHARP_UNTIL = 0.12


def lane_change(env: TownOptionEnv) -> np.ndarray:
    """Sharpest steer towards the target until the yaw reaches SHARP_UNTIL, then the
    least: the shortest way into the target lane that still arrives gently enough for
    drive_straight (steer cannot turn back, so the yaw only grows)."""
    low, high = env.action_space.low, env.action_space.high
    side = 1.0 if high[1] > 0 else -1.0  # right steer and heading are positive
    gentle, sharp = sorted((float(low[1]), float(high[1])), key=abs)
    _, heading_error, _ = env.handover_state(env.ego.lane_index)
    return _clip(env, LANE_CHANGE_THROTTLE, sharp if side * heading_error < SHARP_UNTIL else gentle)


REFERENCE: dict[str, Controller] = {
    "drive_straight": drive_straight,
    "left_turn": turn(LEFT_FEED_FORWARD),
    "right_turn": turn(RIGHT_FEED_FORWARD),
    "change_left_lane": lane_change,
    "change_right_lane": lane_change,
    "straight_through": drive_straight,
}
