"""Draw the town map (docs/img/town.png): every lane of the network as highway-env has it,
the stop lines, the named points (where routes start and end; blue on the map's edge, where
traffic enters and leaves) and the six junctions.

Run: .venv/bin/python docs/img/draw_town.py [OUT.png]
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from highway_env.road.lane import AbstractLane

from hprl.agents.town.map import build_town
from hprl.agents.world import StopLine

ROAD, CENTRE, STOP = "#9a9a9a", "white", "#d62728"


def _edges(lane: AbstractLane, samples: int = 40) -> tuple[np.ndarray, np.ndarray]:
    s = np.linspace(0.0, lane.length, samples)
    half = [lane.width_at(x) / 2 for x in s]
    left = np.array([lane.position(x, -h) for x, h in zip(s, half, strict=True)])
    right = np.array([lane.position(x, h) for x, h in zip(s, half, strict=True)])
    return left, right


def draw(out: Path) -> None:
    town = build_town()
    fig, ax = plt.subplots(figsize=(10, 11.5))
    lanes = [(a, b, i, lane) for a, tos in town.network.graph.items()
             for b, ls in tos.items() for i, lane in enumerate(ls)]
    for *_, lane in lanes:  # the road surface first, then the markings on top
        left, right = _edges(lane)
        ax.fill(*np.vstack([left, right[::-1]]).T, color=ROAD, lw=0)
    for a, b, i, lane in lanes:
        if (a, b, i) in town.by_connector:
            continue
        s = np.linspace(0.0, lane.length, 40)
        centre = np.array([lane.position(x, 0.0) for x in s])
        ax.plot(*centre.T, color=CENTRE, lw=0.6, ls=(0, (4, 4)))
    for junction in town.junctions.values():
        for approach in junction.approaches:
            lane = town.lane(approach)
            s = lane.length - StopLine.LENGTH
            ends = np.array([lane.position(s, -lane.width / 2), lane.position(s, lane.width / 2)])
            ax.plot(*ends.T, color=STOP if junction.signalised else "black", lw=2.5)
        kind = "signalised" if junction.signalised else "unsignalised"
        ax.annotate(f"{junction.name} ({kind})", junction.centre, xytext=(0, 34),
                    textcoords="offset points", ha="center", fontsize=11, weight="bold")
    for name, entry in town.entries.items():  # one label per named point, outside it
        start = town.lane(entry).position(0.0, 0.0)
        exit_lane = town.lane(town.exits[name])
        mid = (start + exit_lane.position(exit_lane.length, 0.0)) / 2
        centre = np.array(town.junctions[name.split(".")[0]].centre)
        outward = (mid - centre) / np.linalg.norm(mid - centre)
        edge = "#1f77b4" if name in town.boundary else "#7f7f7f"
        ax.annotate(name, mid + 9.0 * outward, fontsize=8, ha="center",
                    va="center", bbox={"fc": "white", "ec": edge, "lw": 0.8})
    link, two_way = town.lane(("L.a", "L.b", 1)), town.lane(town.exits["U.e"])
    ax.annotate("link: two lanes (lane changes), then a taper", link.position(60.0, 14.0),
                ha="center", fontsize=9)
    ax.annotate("two-way segment (passing)", two_way.position(100.0, -9.0), ha="center",
                fontsize=9)
    ax.set_aspect("equal")
    ax.invert_yaxis()  # highway-env's y points south
    ax.set_xlabel("x [m] (east)")
    ax.set_ylabel("y [m] (south)")
    ax.set_title("The town: red stop lines are signalised, black ones give way;\n"
                 "blue points are on the map's edge, grey ones between two junctions")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    draw(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("town.png"))
