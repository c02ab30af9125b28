"""Table 1 of the paper: the action range of each manoeuvre agent.

An agent's action is `[throttle, steer]` (CARLA's convention, `control.Control`) inside its
manoeuvre's ranges: drive_straight cannot brake and steers only a little, a turn or lane
change steers only towards its side. Braking is the program's and the shield's (the
emergency stop). straight_through is ours (the paper's drive-straight agent crosses
junctions too) and takes drive_straight's ranges.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ActionRange:
    """Closed throttle range in [0, 1] and steer range in [-1, 1] (right positive)."""

    throttle: tuple[float, float]
    steer: tuple[float, float]


_STRAIGHT = ActionRange(throttle=(0.2, 1.0), steer=(-0.1, 0.1))

TABLE1: dict[str, ActionRange] = {
    "drive_straight": _STRAIGHT,
    "left_turn": ActionRange(throttle=(0.3, 0.6), steer=(-0.5, -0.2)),
    "right_turn": ActionRange(throttle=(0.3, 0.6), steer=(0.2, 0.5)),
    "change_left_lane": ActionRange(throttle=(0.4, 0.5), steer=(-0.3, -0.1)),
    "change_right_lane": ActionRange(throttle=(0.4, 0.5), steer=(0.1, 0.3)),
    "straight_through": _STRAIGHT,
}
