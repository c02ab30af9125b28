"""Trusted contracts for control.py: a brake limit, proved here, assumed by importers."""

from nagini_contracts.contracts import Ensures, Pure, Requires, Result

MAX_BRAKE = 1.0  # full braking, as a fraction of the actuator's range


@Pure
def clamp_brake(b: float) -> float:
    """The brake command kept within [0, MAX_BRAKE]."""
    Requires(b >= -10.0 and b <= 10.0)
    Ensures(Result() >= 0.0)
    Ensures(Result() <= MAX_BRAKE)
    if b < 0.0:
        return 0.0
    if b > MAX_BRAKE:
        return MAX_BRAKE
    return b
