"""Manoeuvres as options: where the program may trigger each one (initiation set) and the
sub-goal it must reach (termination set), in one state space so handovers can be checked.

The state of a handover is the ego on its lane, mirrored so that left and right are alike:
`offset` = |lateral offset from the lane centre| [m], `closing` = heading error towards the
centre [rad] (positive: heading back to it; at the centre any error counts as away), and
speed [m/s]. Each set is a box in that space; the place on the map (which lanes, where along
them) is the env's, and so is drive_straight's one condition that couples place and
speed: room to coast down to its target speed before the sub-goal
(`TownDriveStraight.room_to_slow`; it has no brake). The program chains options
(`FOLLOWERS`), so every option's termination box must lie inside the initiation box of
each option that may follow it: `handover_gaps()` lists the violations (none allowed).

Table 1 shapes the boxes (values ours, from simulating the bicycle model): a lane change
can only steer towards its target (steer ≥ 0.1), so it cannot end aligned — at minimum
steer it reaches the target centre 0.39 rad off. It therefore ends when it is inside the
target lane (offset ≤ 2 m) closing at ≤ 0.35 rad, and drive_straight (steer ±0.1, 0.22
rad/s of yaw at 9 m/s) takes over: from 1.0 m / 0.30 rad it settles 0.2 m past the centre.
Turns and lane changes are triggered from centred, aligned states at ≤ 10 m/s (a 9 m
radius at higher speed exceeds any tyre).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from hprl.agents.catalog import TOWN_NAMES


@dataclass(frozen=True)
class StateBox:
    """Closed ranges of offset [m], closing heading [rad] and speed [m/s]."""

    offset: tuple[float, float]
    closing: tuple[float, float]
    speed: tuple[float, float]

    def ranges(self) -> tuple[tuple[float, float], ...]:
        return self.offset, self.closing, self.speed

    def contains(self, lat: float, heading_error: float, speed: float) -> bool:
        """Whether a lane state (signed lateral offset [m], heading error [rad], speed)
        is in the box."""
        return all(lo <= x <= hi for x, (lo, hi) in
                   zip(mirrored(lat, heading_error, speed), self.ranges(), strict=True))

    def within(self, other: StateBox) -> bool:
        """Whether every state of this box is in `other`."""
        return all(o_lo <= lo and hi <= o_hi for (lo, hi), (o_lo, o_hi) in
                   zip(self.ranges(), other.ranges(), strict=True))

    def sample(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """A lane state (lat, heading error, speed) drawn uniformly from the box, either side."""
        offset, closing, speed = (float(rng.uniform(lo, hi)) for lo, hi in self.ranges())
        side = 1.0 if rng.random() < 0.5 else -1.0
        return side * offset, -side * closing, speed


def mirrored(lat: float, heading_error: float, speed: float) -> tuple[float, float, float]:
    """(offset, closing heading, speed) of a lane state (+lat and +heading are rightwards)."""
    closing = -heading_error * float(np.sign(lat)) if lat != 0.0 else -abs(heading_error)
    return abs(lat), closing, speed


@dataclass(frozen=True)
class OptionSets:
    initiation: StateBox
    termination: StateBox
    #: Where the option may also end by handing the ego back to the program (None: never).
    #: drive_straight does when the program must brake (a lead within SAFE_GAP_LON, or a
    #: red or yellow light close ahead): braking is the program's and the shield's
    #: (emergency stop through `Control`), and after the stop the program resumes
    #: drive_straight, so the state must lie in drive_straight's initiation set.
    to_program: StateBox | None = None


_STRAIGHT_IN = StateBox(offset=(0.0, 2.0), closing=(-0.2, 0.35), speed=(0.0, 15.0))
#: Where drive_straight hands over to a turn or lane change: centred, aligned, slow enough.
_TRIGGER = StateBox(offset=(0.0, 0.4), closing=(-0.05, 0.05), speed=(0.0, 10.0))
#: A turn may end anywhere drive_straight may start.
_TURNED = _STRAIGHT_IN
#: Where the program may trigger straight_through: its stop at the line (drive_straight's
#: hand-back set) or drive_straight's handover, at most the trigger speed.
_CROSSING = replace(_STRAIGHT_IN, speed=_TRIGGER.speed)
_CHANGED = StateBox(offset=(0.0, 2.0), closing=(0.0, 0.35), speed=(0.0, 15.0))

OPTIONS: dict[str, OptionSets] = {
    "drive_straight": OptionSets(_STRAIGHT_IN, _TRIGGER, to_program=_STRAIGHT_IN),
    "left_turn": OptionSets(_TRIGGER, _TURNED),
    "right_turn": OptionSets(_TRIGGER, _TURNED),
    "change_left_lane": OptionSets(_TRIGGER, _CHANGED),
    "change_right_lane": OptionSets(_TRIGGER, _CHANGED),
    "straight_through": OptionSets(_CROSSING, _TURNED),
}

#: Which option the program may trigger when another one terminates.
FOLLOWERS: dict[str, tuple[str, ...]] = {
    "drive_straight": TOWN_NAMES,
    "left_turn": ("drive_straight",),
    "right_turn": ("drive_straight",),
    "change_left_lane": ("drive_straight",),
    "change_right_lane": ("drive_straight",),
    "straight_through": ("drive_straight",),
}


#: The option the program resumes after it has taken over (braked) from another.
RESUMES = "drive_straight"


def handover_gaps() -> list[tuple[str, str]]:
    """(option, follower) pairs whose termination set is not inside the follower's
    initiation set; ("name", "program") where a hand-back to the program is not inside
    the initiation set of the option the program resumes."""
    gaps = [(name, nxt) for name, nexts in FOLLOWERS.items() for nxt in nexts
            if not OPTIONS[name].termination.within(OPTIONS[nxt].initiation)]
    return gaps + [(name, "program") for name, sets in OPTIONS.items()
                   if sets.to_program is not None
                   and not sets.to_program.within(OPTIONS[RESUMES].initiation)]
