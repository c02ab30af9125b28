"""The actuation command a manoeuvre agent (and later the safety shield) emits.

`Control` uses CARLA's convention (the paper's simulator): throttle and brake in [0, 1],
steer in [-1, 1], right positive. It is mapped onto highway-env's *continuous* bicycle-model
inputs (acceleration, front-wheel angle) with physical limits instead of the
DiscreteMetaAction speed controller, whose deceleration is unbounded (see docs/agents.md).
This module is deliberately dependency-free so a shield can import it without torch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Acceleration at full throttle and standstill [m/s²].
MAX_THROTTLE_ACCEL = 4.0
#: Deceleration at full brake [m/s²] (dry-road emergency braking, ~0.8 g).
MAX_BRAKE_DECEL = 8.0
#: Lumped rolling/aerodynamic drag [1/s]: throttle t settles at t * 20 m/s, as a CARLA
#: pedal does, instead of accelerating without bound.
DRAG = 0.2
#: Front-wheel angle at steer = ±1 [rad] (70°, CARLA's default maximum steer angle).
MAX_STEER_ANGLE = math.radians(70.0)


@dataclass(frozen=True, slots=True)
class Control:
    """One actuation command; validated so an out-of-range command cannot reach the car."""

    throttle: float = 0.0
    brake: float = 0.0
    steer: float = 0.0

    def __post_init__(self) -> None:
        for name, low in (("throttle", 0.0), ("brake", 0.0), ("steer", -1.0)):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and low <= value <= 1.0):
                raise ValueError(f"Control.{name} must be a number in [{low}, 1], got {value!r}")

    def acceleration(self, speed: float) -> float:
        """Longitudinal acceleration [m/s²] at `speed` [m/s]; never below full braking."""
        accel = MAX_THROTTLE_ACCEL * self.throttle - MAX_BRAKE_DECEL * self.brake - DRAG * speed
        return max(accel, -MAX_BRAKE_DECEL)

    @property
    def steering_angle(self) -> float:
        """Front-wheel angle [rad] for highway-env's bicycle model."""
        return self.steer * MAX_STEER_ANGLE


#: Full brake, wheels straight: the shield's emergency stop (`e_stop` in specs/driving.ltl).
EMERGENCY_STOP = Control(throttle=0.0, brake=1.0, steer=0.0)
