"""What a `Control` does to the car: the actuation command (the shield's own type,
`hprl.shield.control.Control`: CARLA's convention, throttle and brake in [0, 1], steer in
[-1, 1], right positive) mapped onto highway-env's *continuous* bicycle-model inputs
(acceleration, front-wheel angle) with physical limits instead of the
DiscreteMetaAction speed controller, whose deceleration is unbounded (see docs/agents.md).
No dependencies beyond the shield's command type.
"""

from __future__ import annotations

import math

from hprl.shield.control import Control as Control  # the command this module executes

#: Acceleration at full throttle and standstill [m/s²].
MAX_THROTTLE_ACCEL = 4.0
#: Deceleration at full brake [m/s²] (dry-road emergency braking, ~0.8 g).
MAX_BRAKE_DECEL = 8.0
#: Lumped rolling/aerodynamic drag [1/s]: throttle t settles at t * 20 m/s, as a CARLA
#: pedal does, instead of accelerating without bound.
DRAG = 0.2
#: Front-wheel angle at steer = ±1 [rad] (70°, CARLA's default maximum steer angle).
MAX_STEER_ANGLE = math.radians(70.0)


def acceleration(control: Control, speed: float) -> float:
    """Longitudinal acceleration [m/s²] under `control` at `speed` [m/s]; never below full
    braking."""
    accel = (MAX_THROTTLE_ACCEL * control.throttle - MAX_BRAKE_DECEL * control.brake
             - DRAG * speed)
    return max(accel, -MAX_BRAKE_DECEL)


def steering_angle(control: Control) -> float:
    """Front-wheel angle [rad] for highway-env's bicycle model."""
    return control.steer * MAX_STEER_ANGLE


def coast_distance(speed: float, to_speed: float, throttle: float) -> float:
    """Road [m] a car covers slowing from `speed` to `to_speed` [m/s] at a constant
    `throttle` without braking (drag only): 0 if it is already that slow, inf if that
    throttle settles above `to_speed`. An agent without a brake (Table 1's drive_straight)
    needs this much room before a point it must reach slowly."""
    settles = MAX_THROTTLE_ACCEL * throttle / DRAG  # m/s
    if speed <= to_speed:
        return 0.0
    if to_speed <= settles:
        return math.inf
    time = math.log((speed - settles) / (to_speed - settles)) / DRAG  # s
    return settles * time + (speed - to_speed) / DRAG


def braking_closure(rear: float, front: float, front_decel: float) -> float:
    """The most the bumper gap between two cars on one lane shrinks [m] when the rear one,
    at `rear` m/s, brakes at MAX_BRAKE_DECEL (the emergency stop) and the front one, at
    `front` m/s, at `front_decel` m/s², both from now to a stop: RSS's longitudinal
    worst case without reaction time. The emergency stop avoids the front car iff the gap
    exceeds this; taking the front car as a wall (its speed 0) overstates it."""
    if not front_decel > 0.0:
        raise ValueError(f"front_decel must be positive [m/s²], got {front_decel!r}")

    def travelled(speed: float, decel: float, time: float) -> float:
        time = min(time, speed / decel)
        return speed * time - decel * time * time / 2

    times = [rear / MAX_BRAKE_DECEL, front / front_decel]
    if front_decel != MAX_BRAKE_DECEL:  # the closure peaks where the speeds are equal
        times.append(max((rear - front) / (MAX_BRAKE_DECEL - front_decel), 0.0))
    return max(0.0, *(travelled(rear, MAX_BRAKE_DECEL, t) - travelled(front, front_decel, t)
                      for t in times))


#: Full brake, wheels straight: the shield's emergency stop (`e_stop` in specs/driving.ltl).
EMERGENCY_STOP = Control(throttle=0.0, brake=1.0, steer=0.0)
