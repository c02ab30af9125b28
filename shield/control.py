"""The control a shield returns: one actuation command, the spec's three controls.

It belongs to the shield (not to the driving world that executes it) so the shield's
wrappers depend on nothing above them: CARLA's convention, the paper's simulator's,
throttle and brake in [0, 1], steer in [-1, 1], right positive. What it does to a car is
the world's (`hprl.agents.control`).
"""

from __future__ import annotations

from dataclasses import dataclass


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
