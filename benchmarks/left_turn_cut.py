"""How far inside its connector a left turn must run, whatever its policy: the widest path
Table 1 allows (its least steer, held from the start) from each point of the turns'
start range (front bumper 0-2 m short of the stop line, `crossing.START_BEFORE`), driven
by the town's ego (highway-env's bicycle model) on the town's map.

Run: .venv/bin/python benchmarks/left_turn_cut.py

Steering more only tightens the path, so the least steer's largest inside offset from the
connector's centre line is the least any left turn from that start cuts the corner by.
A car standing at the line of the next approach clockwise is a lane width (4 m) beside the
end of the turn, centre to centre: with 2 m wide cars, a cut of 2 m or more reaches it.
"""

from __future__ import annotations

from hprl.agents.control import Control
from hprl.agents.table1 import TABLE1
from hprl.agents.town.option_envs.crossing import TownLeftTurn
from hprl.agents.town.world import TownEgo, TownRoad, short_of_line

FRAME = 1 / 15  # s, the env's simulation step
SPEED = 6.0  # m/s at the start (the path of a bicycle model does not depend on it)


def widest_cut(entry: str, exit_: str, bumper_before: float) -> float:
    """Largest inside offset [m] from the connector's centre line on the least-steer path."""
    road = TownRoad()
    route = road.planner.between(entry, exit_)
    approach = road.network.get_lane(route[1])
    ego = road.add(TownEgo, route, short_of_line(approach, bumper_before), SPEED, leg=1)
    connector = road.network.get_lane(route[2])
    ego.control = Control(throttle=0.0, steer=min(TABLE1["left_turn"].steer, key=abs))
    worst = 0.0
    for _ in range(int(10.0 / FRAME)):
        ego.act()
        ego.step(FRAME)
        s, lateral = connector.local_coordinates(ego.position)
        if s > connector.length:
            break
        if s >= 0.0:
            worst = min(worst, float(lateral))  # left of the centre line: inside the turn
    return -worst


def main() -> None:
    starts = (0.0, 1.0, 2.0)
    print("left turn (least steer)  " + "  ".join(f"bumper {d:.0f} m short" for d in starts))
    for entry, exit_ in TownLeftTurn.ROUTES:
        cuts = [widest_cut(entry, exit_, d) for d in starts]
        print(f"{entry} -> {exit_:<18}" + "  ".join(f"{c:17.2f} m" for c in cuts))


if __name__ == "__main__":
    main()
