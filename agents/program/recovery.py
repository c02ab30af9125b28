"""The program's recovery from a loss of control (Table 2's control-loss scenario).

An option is trained, and triggered, only inside its operating set: its initiation sets
admit a heading error of at most `RECOVER_AT`. A kick beyond that (a 0.5 rad one leaves
the trained drive_straight off the road in 8 of 10 episodes) takes the ego out of every
option's set, so the program takes over, as it does at a red light: it brakes and steers
the ego back onto its lane with Stanley's lateral controller, then hands back to the
option once the ego is inside its set again. The control goes through the shield like
any other. No dependencies beyond the control's mapping onto the car.
"""

from __future__ import annotations

import math

from hprl.agents.control import MAX_STEER_ANGLE, Control

#: rad of heading error off the lane beyond which the program recovers (ours: the edge of
#: the options' initiation sets)
RECOVER_AT = 0.35
#: rad and m within which the ego is back on its lane and its option takes over (ours)
RECOVERED_HEADING = 0.1
RECOVERED_LATERAL = 0.5
#: Stanley's gain on the lateral offset [1/s] and its softening speed [m/s] (ours)
STANLEY_GAIN = 1.0
SOFT_SPEED = 1.0
#: speed a recovery holds [m/s]: slow, the ego drifts less per radian of error, but
#: moving, since only a moving car turns (ours)
RECOVERY_SPEED = 4.0
#: brake above that speed, and throttle below it (which settles at 4 m/s: DRAG) (ours)
RECOVERY_BRAKE = 0.3
RECOVERY_THROTTLE = 0.2
#: the largest steer command a recovery sends (ours: about 42° of front-wheel angle)
RECOVERY_STEER = 0.6


def needs_recovery(heading_error: float) -> bool:
    """The ego is out of every option's operating set (`heading_error` [rad])."""
    return abs(heading_error) > RECOVER_AT


def recovered(lat: float, heading_error: float) -> bool:
    """Back on the lane (`lat` [m] off its centre, `heading_error` [rad])."""
    return abs(heading_error) < RECOVERED_HEADING and abs(lat) < RECOVERED_LATERAL


def recovery_control(lat: float, heading_error: float, speed: float) -> Control:
    """Stanley's steering law (Thrun et al., 2006), front-wheel angle
    -(heading_error + atan(k * lat / (speed + soft))), at `RECOVERY_SPEED` [m/s]: right of
    the lane or headed right (positive), it steers left."""
    angle = -(heading_error + math.atan2(STANLEY_GAIN * lat, speed + SOFT_SPEED))
    steer = max(-RECOVERY_STEER, min(RECOVERY_STEER, angle / MAX_STEER_ANGLE))
    if speed > RECOVERY_SPEED:
        return Control(throttle=0.0, brake=RECOVERY_BRAKE, steer=steer)
    return Control(throttle=RECOVERY_THROTTLE, brake=0.0, steer=steer)
