"""Which movements through a junction conflict, computed from lane geometry.

Two movements from different approaches conflict where their centre lines come closer than
`CONFLICT_DISTANCE` anywhere in the junction: crossing paths and merges into one exit both
do. Movements from one approach share its lane (they queue, they do not conflict). The
conflict zone starts, on each connector, at its first point that close to the other one:
the paper's r1 ∩ r2, used for the "nearer the conflict point goes first" rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import LaneIndex

from hprl.agents.town.map import Junction, Town

#: Centre-line distance under which two cars' bodies can touch (ours): a car is 2 m wide,
#: so side by side at 2.5 m they clear by only 0.5 m.
CONFLICT_DISTANCE = 2.5  # m
SAMPLE_STEP = 0.25  # m along each connector


@dataclass(frozen=True)
class Conflict:
    """Where the conflict zone starts on each of the two connectors [m along the lane]."""

    s_first: float
    s_second: float


def _samples(lane: AbstractLane) -> tuple[np.ndarray, np.ndarray]:
    s = np.linspace(0.0, lane.length, max(int(lane.length / SAMPLE_STEP), 2) + 1)
    return s, np.array([lane.position(x, 0.0) for x in s])


def conflict_between(first: AbstractLane, second: AbstractLane) -> Conflict | None:
    """The conflict zone of two connector lanes, or None if they keep clear."""
    s1, p1 = _samples(first)
    s2, p2 = _samples(second)
    close = np.linalg.norm(p1[:, None, :] - p2[None, :, :], axis=2) < CONFLICT_DISTANCE
    if not close.any():
        return None
    return Conflict(float(s1[np.argmax(close.any(axis=1))]),
                    float(s2[np.argmax(close.any(axis=0))]))


def junction_conflicts(town: Town, junction: Junction
                       ) -> dict[tuple[LaneIndex, LaneIndex], Conflict]:
    """Every ordered pair of conflicting connectors of `junction` (the conflict matrix)."""
    matrix = {}
    for a in junction.movements:
        for b in junction.movements:
            if a.approach == b.approach:
                continue
            zone = conflict_between(town.lane(a.connector), town.lane(b.connector))
            if zone is not None:
                matrix[(a.connector, b.connector)] = zone
    return matrix
