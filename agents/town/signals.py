"""Signal plans: conflict-free phases for a signalised junction, on `world.TrafficLight`s.

Approaches are grouped by greedy colouring of the approach conflict graph (two approaches
conflict if any of their movements do), so a phase never lets two conflicting movements
go; with one lane per approach every pair conflicts and the plan is four single-approach
phases (split phasing: every turn is protected, `PROTECTED`). The `PERMISSIVE` plan, the
other standard one, gives opposing approaches (whose straight movements do not cross)
green together: their left turns are permissive and yield to the oncoming traffic
(`priority.yields`). Each phase runs green, then yellow, then
an all-red clearance before the next phase's green. The lights are the existing
`TrafficLight`s, so `SignalController` keeps a stop line on each approach while it is not
green and IDM traffic stops there.
"""

from __future__ import annotations

from dataclasses import dataclass

from highway_env.road.road import LaneIndex

from hprl.agents.town.conflicts import Conflicts
from hprl.agents.town.map import Junction
from hprl.agents.world import Phase, TrafficLight

#: the signal plans a junction can run: every turn protected, or permissive left turns
PROTECTED, PERMISSIVE = "protected", "permissive"
PLANS = (PROTECTED, PERMISSIVE)


def approach_conflicts(junction: Junction, conflicts: Conflicts) -> set[frozenset[LaneIndex]]:
    """Pairs of approach lanes with at least one conflicting movement between them."""
    approach = {m.connector: m.approach for m in junction.movements}
    return {frozenset((approach[a], approach[b])) for a, b in conflicts}


@dataclass(frozen=True)
class SignalPlan:
    """Phase groups in cycle order and the durations of each phase [s]."""

    groups: tuple[tuple[LaneIndex, ...], ...]
    green: float = 15.0
    yellow: float = 3.0
    all_red: float = 3.0  # ours: a car (5 m) clears the longest path (20 m) at 10 m/s

    @property
    def slot(self) -> float:
        return self.green + self.yellow + self.all_red

    @property
    def cycle(self) -> float:
        return self.slot * len(self.groups)

    def lights(self, start: float = 0.0) -> list[TrafficLight]:
        """One light per approach lane; `start` is the cycle time [s] at t = 0."""
        phase = Phase(self.green, self.yellow, self.cycle - self.green - self.yellow)
        return [TrafficLight(lane, phase, start - g * self.slot)
                for g, group in enumerate(self.groups) for lane in group]


def opposing(junction: Junction, conflicts: Conflicts) -> set[frozenset[LaneIndex]]:
    """Pairs of approaches whose straight movements do not cross: they face each other."""
    straight = {m.approach: m.connector for m in junction.movements if m.turn == "straight"}
    return {frozenset((a, b)) for a in straight for b in straight
            if a != b and (straight[a], straight[b]) not in conflicts}


def plan_signals(junction: Junction, conflicts: Conflicts, kind: str = PROTECTED,
                 green: float = 15.0, yellow: float = 3.0, all_red: float = 3.0) -> SignalPlan:
    """Greedy colouring of the approaches (in arm order) into phase groups: conflict-free
    (`PROTECTED`), or with opposing approaches together (`PERMISSIVE`)."""
    if kind not in PLANS:
        raise ValueError(f"unknown signal plan {kind!r}; expected one of: {', '.join(PLANS)}")
    clash = approach_conflicts(junction, conflicts)
    if kind == PERMISSIVE:
        clash -= opposing(junction, conflicts)
    groups: list[list[LaneIndex]] = []
    for lane in junction.approaches:
        group = next((g for g in groups
                      if all(frozenset((lane, other)) not in clash for other in g)), None)
        if group is None:
            groups.append([lane])
        else:
            group.append(lane)
    return SignalPlan(tuple(tuple(g) for g in groups), green, yellow, all_red)
