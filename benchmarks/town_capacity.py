"""What a larger town would carry: the town against a grid of its junctions, the same
traffic in the same run.

The town is six junctions, three rows of two (docs/agents.md). This script measures what
a larger map of the same parts would carry: a ROWS x COLS grid of the town's four-way
junctions (`map.junction`, highway-env's geometry), `map.SPACING` apart, one lane each
way between neighbours (`map.link`), every outer arm a boundary arm as on the town
(`map.boundary_arm`: a 50 m feed, a 100 m exit), the junctions signalised in a
checkerboard. Both maps run `stats.traffic_stats` (the rule-abiding `GiveWayTraffic` on
random boundary-to-boundary routes, no ego) on the same seed; the table gives what each
carries (cars an hour over all junctions' stop lines), the cars that stood still 20 s or
more not behind a red, and the ratio of the flows. The grid is not the town: no option
was trained or scenario placed on it.

Run: .venv/bin/python benchmarks/town_capacity.py [--vehicles 40 120] [--steps 1500]
     [--rows 2] [--cols 3] [--seed 0] [--json]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass

import numpy as np
from highway_env.road.road import RoadNetwork

from hprl.agents.town.map import (
    ARMS,
    EXIT,
    FACING,
    FEED,
    SPACING,
    Town,
    boundary_arm,
    junction,
    link,
)
from hprl.agents.town.stats import TrafficStats, traffic_stats
from hprl.agents.town.world import TownModel, town_model


def grid_town(rows: int, cols: int) -> Town:
    """A rows x cols grid of the town's junctions (J<row><col>, J00 north-west)."""
    if rows < 1 or cols < 1:
        raise ValueError(f"a grid needs at least one row and column, not {rows}x{cols}")
    net = RoadNetwork()
    names = {(r, c): f"J{r}{c}" for r in range(rows) for c in range(cols)}
    centres = {rc: np.array([rc[1] * SPACING, rc[0] * SPACING]) for rc in names}

    def facing(rc: tuple[int, int], arm: str) -> tuple[tuple[int, int], str] | None:
        dr, dc, back = FACING[arm]
        other = (rc[0] + dr, rc[1] + dc)
        return (other, back) if other in names else None

    junctions = {}
    for rc, name in names.items():
        ends = {}
        for arm in ARMS:
            to = facing(rc, arm)
            ends[arm] = f"{name}.{arm}.sink" if to is None else f"{names[to[0]]}.{to[1]}.app"
        junctions[name] = junction(net, name, centres[rc], sum(rc) % 2 == 0, ends)
    entries, exits = {}, {}
    for rc, name in names.items():
        for k, arm in enumerate(ARMS):
            to = facing(rc, arm)
            if to is None:
                entries[f"{name}.{arm}"], exits[f"{name}.{arm}"] = boundary_arm(
                    net, name, centres[rc], k, EXIT, FEED)
            else:  # this arm's exit lane runs to the neighbour's approach
                other, back = to
                link(net, name, centres[rc], k, names[other], centres[other], ARMS.index(back))
    return Town(net, junctions, entries, exits)


def lane_length(town: Town) -> float:
    """m of lane on the map, junction boxes included."""
    return float(sum(lane.length for ends in town.network.graph.values()
                     for lanes in ends.values() for lane in lanes))


@dataclass(frozen=True)
class Run:
    label: str
    model: TownModel
    stats: TrafficStats

    @property
    def flow(self) -> float:
        """Cars an hour over all the map's stop lines."""
        return float(sum(self.stats.junction_flow.values()))

    def to_json(self) -> dict[str, object]:
        return {"map": self.label, "junctions": len(self.model.town.junctions),
                "lane_m": lane_length(self.model.town), "flow": self.flow,
                **self.stats.to_json()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--vehicles", type=int, nargs="+", default=[40, 120])
    parser.add_argument("--steps", type=int, default=1500, help="policy steps (5 Hz)")
    parser.add_argument("--rows", type=int, default=2)
    parser.add_argument("--cols", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.rows < 1 or args.cols < 1 or args.steps < 1 or min(args.vehicles) < 0:
        parser.error("--rows, --cols and --steps must be >= 1, --vehicles >= 0")
    maps = (("town", town_model()),
            (f"grid {args.rows}x{args.cols}", TownModel(grid_town(args.rows, args.cols))))
    runs = [Run(label, model, traffic_stats(n, args.steps, args.seed, model=model))
            for n in args.vehicles for label, model in maps]
    if args.json:
        print(json.dumps([run.to_json() for run in runs], indent=1))
        return
    print(f"{args.steps} policy steps ({args.steps / 5:.0f} s of traffic), seed {args.seed}")
    print("| cars | map | junctions | lane | on the map | flow (cars/h over all stop lines) "
          "| standing >= 20 s (longest) | crashes | ms/step |")
    print("|---|---|---|---|---|---|---|---|---|")
    for run in runs:
        s = run.stats
        print(f"| {s.vehicles} | {run.label} | {len(run.model.town.junctions)} | "
              f"{lane_length(run.model.town):.0f} m | {s.mean_vehicles:.0f} | {run.flow:.0f} | "
              f"{s.stuck} ({s.longest_stuck_s:.1f} s) | {s.traffic_crashes} | "
              f"{s.ms_per_step:.1f} |")
    for n in args.vehicles:
        town, grid = (run for run in runs if run.stats.vehicles == n)
        print(f"{n} cars: the grid carries {grid.flow / max(town.flow, 1.0):.2f}x the town's "
              f"flow, {lane_length(grid.model.town) / lane_length(town.model.town):.2f}x its "
              f"lane length")

if __name__ == "__main__":
    main()
