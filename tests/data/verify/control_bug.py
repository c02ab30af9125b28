"""Seeded bug (control.py with the throttle not zeroed): the postcondition on line 18 fails."""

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
    stop = Control(proposed.throttle, clamp_brake(5.0))  # seeded bug
    Assert(stop.brake <= 1.0)
    return stop


def gentle_stop(wet: bool) -> Control:
    """Seeded bug on both branches (lines 30 and 33): Viper reports both only when every
    error is reported, not the first of the method."""
    if wet:
        stop = Control(0.0, 0.5)
        Assert(stop.brake == 1.0)
    else:
        stop = Control(0.0, 0.8)
        Assert(stop.brake == 1.0)
    return stop
