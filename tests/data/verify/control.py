"""A module that proves: a frozen Control and an emergency stop with its contract."""

from dataclasses import dataclass

from limits import clamp_brake
from nagini_contracts.contracts import Assert, Ensures, Requires, Result


@dataclass(frozen=True)
class Control:
    throttle: float  # fraction of full throttle, 0..1
    brake: float  # fraction of full brake, 0..1


def emergency_stop(proposed: Control) -> Control:
    """Full brake, no throttle, whatever was proposed."""
    Requires(proposed.brake >= 0.0 and proposed.brake <= 1.0)
    Ensures(Result().throttle == 0.0)
    Ensures(Result().brake == 1.0)
    stop = Control(0.0, clamp_brake(5.0))
    Assert(stop.brake <= 1.0)
    return stop
