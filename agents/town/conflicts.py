"""Which movements through a junction conflict, computed from lane geometry.

Each movement sweeps a path: its connector's centre line, for a left turn the band from
the centre line to `LEFT_TURN_CUT` inside it, since no left turn the options may drive
keeps to its centre line (`benchmarks/left_turn_cut.py`), and for a right turn the band
to `RIGHT_TURN_SWING` outside it, since a fast right turn runs wide
(`benchmarks/right_turn_swing.py`). Two movements from different approaches conflict
where their paths come closer than `CONFLICT_DISTANCE` anywhere in the junction: crossing
paths, merges into one exit, a left turn cutting its corner into the right turn that
starts beside its end, and a right turn swinging wide into the straight that starts
beside its end all do.
Movements from one approach share its lane (they queue, they do not conflict).
"""

from __future__ import annotations

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import LaneIndex

from hprl.agents.town.map import Junction, Movement, Town

#: Centre-line distance under which two cars' bodies can touch (ours): a car is 2 m wide,
#: so side by side at 2.5 m they clear by only 0.5 m.
CONFLICT_DISTANCE = 2.5  # m
#: How far inside its centre line a left turn may run (ours): Table 1's least steer, the
#: widest path there is, runs 1.65-2.99 m inside from the start range of the turns (front
#: bumper 0-2 m short of the line), `benchmarks/left_turn_cut.py`.
LEFT_TURN_CUT = 3.0  # m
#: How far outside its centre line a right turn may reach (ours): the shipped right turns
#: from the trigger box run their centre up to 0.49 m outside it and their outer front
#: corner, the heading lagging the lane's, 1.32 m beyond their half-width
#: (`benchmarks/right_turn_swing.py`, 200 starts each); on route seed 40002 at 40 cars,
#: where the program's recovery took over in the turn, the centre ran 0.69 m out and the
#: corner struck the car beside the turn's end, 4 m away centre to centre.
RIGHT_TURN_SWING = 2.0  # m
#: turn -> how far its path's band reaches to the left of its centre line [m]
TURN_BAND = {"left": LEFT_TURN_CUT, "right": RIGHT_TURN_SWING}
SAMPLE_STEP = 0.25  # m along each connector and across a turn's band

Conflicts = frozenset[tuple[LaneIndex, LaneIndex]]


def path_offsets(movement: Movement) -> np.ndarray:
    """Lateral offsets [m] from its centre line that the movement's path spans (negative:
    left, the inside of a left turn and the outside of a right one)."""
    band = TURN_BAND.get(movement.turn, 0.0)
    return -np.linspace(0.0, band, round(band / SAMPLE_STEP) + 1)


def path_points(lane: AbstractLane, offsets: np.ndarray) -> np.ndarray:
    """Points covering a path: every offset at every sampled s along the connector."""
    s = np.linspace(0.0, lane.length, max(int(lane.length / SAMPLE_STEP), 2) + 1)
    return np.array([lane.position(x, d) for x in s for d in offsets])


def paths_conflict(first: np.ndarray, second: np.ndarray) -> bool:
    """Whether two paths (`path_points`) come closer than `CONFLICT_DISTANCE`. Squared
    distances as |a|² + |b|² - 2 a·b, one matrix product (a left turn's band has ~1,000
    points, and an (n, m, 2) array of differences is ten times slower), taken about the
    paths' common centre so that the sum loses no precision."""
    centre = np.vstack((first, second)).mean(axis=0)
    a, b = first - centre, second - centre
    squared = (a * a).sum(axis=1)[:, None] + (b * b).sum(axis=1)[None, :] - 2.0 * a @ b.T
    return bool((squared < CONFLICT_DISTANCE**2).any())


def junction_conflicts(town: Town, junction: Junction) -> Conflicts:
    """Every ordered pair of conflicting connectors of `junction` (the conflict matrix)."""
    paths = {m.connector: path_points(town.lane(m.connector), path_offsets(m))
             for m in junction.movements}
    return frozenset((a.connector, b.connector)
                     for a in junction.movements for b in junction.movements
                     if a.approach != b.approach
                     and paths_conflict(paths[a.connector], paths[b.connector]))
