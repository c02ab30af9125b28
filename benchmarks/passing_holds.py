"""Where the pass's clearance rests on its prediction: the passing scenario, shielded, and
what the shield did once a pass had begun.

The program begins a pass only with the oncoming clearance the spec asks for
(`passing.oncoming_clearance`), predicted for the oncoming cars in sight, each holding
its speed. This script counts the passes the shield still had to hold after they began
(a `lane_clearance` intervention once the lane change was triggered, until the ego is
back on its lane), how far the ego's body was in the oncoming lane then, and the nearest
oncoming car (bumper to bumper along the arm) while the body was in that lane. In the
scenario the second oncoming car comes into sight at the arm's far end 6-12 s in; with
--accelerate every oncoming car speeds up to its lane's limit (15 m/s), as rule-abiding
traffic may, instead of holding the 7-9 m/s it starts at.

Last, the sight a pass from rest needs (`sight`): the oncoming lane free ahead of the
ego's front for the prediction the program uses and for one that covers every
rule-abiding car (speeding up at traffic's ACC_MAX to the lane's limit).

Run: .venv/bin/python benchmarks/passing_holds.py [--algo dqn] [--seeds 50]
     [--first-seed 40000] [--accelerate]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from highway_env.road.lane import AbstractLane
from highway_env.road.road import LaneIndex

from hprl.agents import campaign
from hprl.agents.rewards import spec_const
from hprl.agents.town import events, passing
from hprl.agents.town.map import ROAD_SPEED
from hprl.agents.town.world import TownEgo, TownRoad, TownTraffic

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class Pass:
    """One episode's pass, as the shield and the geometry saw it."""

    end: str = ""
    began: float | None = None  # s, the overtake's lane change triggered
    room: float | None = None  # m of the arm ahead of the ego's front bumper then
    held: int = 0  # policy steps the shield held for lane_clearance (only ever after that)
    held_intrusion: float = 0.0  # m, the body's deepest in the oncoming lane while held
    intrusion: float = 0.0  # m, the body's deepest in the oncoming lane
    nearest: float = float("inf")  # m, nearest oncoming car while the body was in that lane


def base_lane(road: TownRoad) -> tuple[LaneIndex, AbstractLane]:
    """The lane a pass leaves and returns to (the arm's eastbound lane), index and lane."""
    index = road.town.passing[next(iter(road.town.passing))]
    return index, road.network.get_lane(index)


def intrusion(road: TownRoad, ego: Any) -> float:
    """m of the ego's body past its lane's left edge (into the oncoming lane); 0 off it."""
    _, base = base_lane(road)
    lateral = min(float(base.local_coordinates(corner)[1]) for corner in ego.polygon()[:4])
    return max(-lateral - float(base.width) / 2, 0.0)


def arm_left(road: TownRoad, ego: Any) -> float:
    """m of the two-way arm ahead of the ego's front bumper (to the map's edge)."""
    _, base = base_lane(road)
    return float(base.length - base.local_coordinates(ego.position)[0]) - ego.LENGTH / 2


def nearest_oncoming(road: TownRoad, ego: Any) -> float:
    """Bumper gap along the arm to the nearest oncoming car ahead of the ego [m]."""
    base_index, base = base_lane(road)
    s_ego = float(base.local_coordinates(ego.position)[0])
    gaps = [float(base.local_coordinates(v.position)[0]) - s_ego - (v.LENGTH + ego.LENGTH) / 2
            for v in road.vehicles if v.lane_index in road.town.oncoming[base_index]]
    return min((g for g in gaps if g > -ego.LENGTH), default=float("inf"))


def episode(setup: campaign.Setup, algo: str, seed: int) -> Pass:
    """One shielded passing episode, watched step by step: the shield's decisions (its
    step wrapped for the episode) and the world after each step."""
    _, make = campaign.prepare(setup, algo)
    program = make(True)
    shield_step = program.watch.step
    found, now = Pass(), {"changing": False, "held": False}

    def step(seen: Any, proposed: Any) -> Any:
        decision = shield_step(seen, proposed)
        now["changing"] = bool(seen["lane_change"])  # a triggered lane change in force
        now["held"] = "lane_clearance" in decision.interventions
        return decision

    def observe(world: Any) -> None:
        road, ego = world.road, world.ego
        if found.began is None and now["changing"]:
            found.began = float(road.signals.time)
            found.room = arm_left(road, ego)
        deep = intrusion(road, ego)
        found.intrusion = max(found.intrusion, deep)
        if now["held"]:
            found.held += 1
            found.held_intrusion = max(found.held_intrusion, deep)
        if deep > 0.0:
            found.nearest = min(found.nearest, nearest_oncoming(road, ego))

    program.watch.step = step  # type: ignore[method-assign]
    try:
        env, obs, mission = campaign.start(campaign.scenario("passing"), seed)
        found.end = program.run(env, obs, mission, seed, observe=observe).end
        env.close()
    finally:
        del program.watch.step  # the shared shield's own step again
    return found


def sight(gap: float, speed: float) -> tuple[float, float]:
    """m of oncoming lane ahead of the ego's front a pass from rest `gap` m behind a
    stopped car needs against an oncoming car at `speed` m/s: (it holds its speed, it
    speeds up at ACC_MAX to ROAD_SPEED), so that C_EPS is left at the pass's end."""
    ahead = gap + TownTraffic.LENGTH + passing.RETURN_MARGIN + TownEgo.LENGTH / 2
    end = ahead + passing.CHANGE_LENGTH  # the ego's centre travels this far
    time = passing.pass_time(0.0, end)
    rising = min(time, (ROAD_SPEED - speed) / TownTraffic.ACC_MAX)
    fastest = (speed * rising + TownTraffic.ACC_MAX * rising**2 / 2
               + ROAD_SPEED * (time - rising))
    base = spec_const("C_EPS") + end + TownTraffic.LENGTH / 2
    return base + speed * time, base + fastest


def accelerating() -> None:
    """Oncoming cars of the events speed up to their lane's limit (rule-abiding)."""
    add = events.Schedule._add_vehicle

    def add_fast(self: events.Schedule, event: events.VehicleAt) -> None:
        add(self, event)
        car = self.road.vehicles[-1]
        car.target_speed = float(car.lane.speed_limit)

    events.Schedule._add_vehicle = add_fast  # type: ignore[method-assign]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", default="dqn", choices=("dqn", "ddpg"))
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--first-seed", type=int, default=40000)
    parser.add_argument("--accelerate", action="store_true",
                        help="oncoming cars speed up to their lane's limit")
    args = parser.parse_args()
    if args.accelerate:
        accelerating()
    setup = campaign.Setup(ROOT / "specs" / "driving.ltl", ROOT / "proofs", False)
    passes = [episode(setup, args.algo, seed)
              for seed in range(args.first_seed, args.first_seed + args.seeds)]
    for seed, p in enumerate(passes, args.first_seed):
        if p.held or p.end != "goal":
            print(f"seed {seed}: {p.end}, began {p.began} s, held {p.held} steps, "
                  f"{p.held_intrusion:.2f} m in the oncoming lane then, "
                  f"nearest oncoming car {p.nearest:.1f} m")
    began = [p for p in passes if p.began is not None]
    held = [p for p in began if p.held]
    print(f"{args.algo}{' --accelerate' if args.accelerate else ''}: {len(passes)} episodes, "
          f"{sum(p.end == 'goal' for p in passes)} goals, "
          f"{sum(p.end == 'collision' for p in passes)} collisions; {len(began)} passes began, "
          f"{len(held)} held after they began (body in the oncoming lane then: up to "
          f"{max((p.held_intrusion for p in held), default=0.0):.2f} m); deepest in the "
          f"oncoming lane {max((p.intrusion for p in passes), default=0.0):.2f} m; nearest "
          f"oncoming car while in it {min((p.nearest for p in passes), default=np.inf):.1f} m")
    rooms = [p.room for p in began if p.room is not None]
    if rooms:
        print(f"the arm ahead of the ego's front where a pass began: "
              f"{min(rooms):.0f}-{max(rooms):.0f} m")
    for gap in (6.5, 15.0):
        steady, fastest = sight(gap, 8.0)
        print(f"a pass from rest {gap} m behind the car, against one at 8 m/s, needs "
              f"{steady:.0f} m of the oncoming lane in sight if it holds its speed, "
              f"{fastest:.0f} m if it may speed up to {ROAD_SPEED:.0f} m/s")


if __name__ == "__main__":
    main()
