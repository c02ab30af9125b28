"""What the town's traffic does at a density: step cost, crashes, speeds, stuck cars.

`traffic_stats(vehicles, steps, seed)` runs the town with `vehicles` rule-abiding cars
(`density.Spawner`, no ego) for `steps` policy steps and reports what the density bars
read (`hprl town-stats`, `benchmarks/bench_density.py`). A car is stuck while it stands
still (under STILL m/s) for any reason but a red light: at the head of a queue at a red
or yellow stop line, or in a queue whose head is (the chain of standing leaders along
the routes ends there). A queue that runs round in a circle (gridlock) ends at no light,
so it counts as stuck. A junction's flow is the cars an hour whose front crossed one of its
stop lines: what it carries at that density, which stops growing once it saturates.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from hprl.agents.town.density import Spawner
from hprl.agents.town.signals import PROTECTED
from hprl.agents.town.tracking import lanes_after
from hprl.agents.town.traffic import GiveWayTraffic
from hprl.agents.town.world import RouteFollowing, TownModel, TownRoad

#: m/s under which a car stands still
STILL = 0.1
#: m along its route within which a standing car's leader holds it up (ours: IDM's
#: standstill distance plus two car lengths)
QUEUE_GAP = 20.0
#: sim frames per second and per policy step (the town envs': 15 Hz, 5 Hz policy)
FRAME_RATE, FRAMES_PER_STEP = 15, 3


@dataclass(frozen=True)
class TrafficStats:
    vehicles: int  # asked for
    steps: int  # policy steps run
    seed: int
    indexed: bool  # the spatial index (False: highway-env's own searches)
    mean_vehicles: float  # cars on the map, averaged over the steps
    ms_per_step: float  # CPU ms per policy step
    traffic_crashes: int  # cars that crashed (there is no ego)
    min_speed: float  # m/s, lowest speed of any car at any frame
    stuck: int  # cars that stood still >= STUCK_REPORT s, not behind a red
    longest_stuck_s: float  # the longest such standstill of any car [s]
    red_crossings: int  # cars whose front crossed a stop line at red
    #: junction -> cars an hour whose front crossed one of its stop lines into the box
    junction_flow: dict[str, float]
    signal_plan: str  # the signalised junction's (`signals.PLANS`)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


#: s of standing still (not behind a red) from which a car counts in `stuck`
STUCK_REPORT = 20.0


def _leader(road: TownRoad, car: RouteFollowing,
            by_lane: dict[Any, list[tuple[float, RouteFollowing]]]) -> RouteFollowing | None:
    """The nearest car ahead along `car`'s route within QUEUE_GAP (bumper to bumper)."""
    offset = 0.0
    s_car = float(car.lane.local_coordinates(car.position)[0])
    for lane_index in itertools.chain([car.lane_index], lanes_after(car.route_plan, car.leg)):
        if offset - s_car >= QUEUE_GAP + car.LENGTH:
            return None
        ahead = [(s + offset, v) for s, v in by_lane.get(lane_index, ())
                 if v is not car and s + offset > s_car]
        if ahead:
            s, v = min(ahead, key=lambda item: item[0])
            return v if s - s_car - car.LENGTH <= QUEUE_GAP else None
        offset += float(road.network.get_lane(lane_index).length)
    return None


def behind_red(road: TownRoad) -> set[int]:
    """ids of the standing cars held by a red or yellow light, directly or in its queue."""
    cars = [v for v in road.vehicles if isinstance(v, RouteFollowing)]
    by_lane: dict[Any, list[tuple[float, RouteFollowing]]] = {}
    for v in cars:
        by_lane.setdefault(v.lane_index, []).append(
            (float(v.lane.local_coordinates(v.position)[0]), v))
    held: dict[int, bool] = {}

    def is_held(car: RouteFollowing, seen: set[int]) -> bool:
        if id(car) in held:
            return held[id(car)]
        if car.speed >= STILL or id(car) in seen:
            return False  # moving, or a circle of standing cars
        leader = _leader(road, car, by_lane)
        if leader is None:
            light = road.signals.light_for(car.lane_index)
            result = (light is not None and light.state(road.signals.time) != "green"
                      and car.to_stop_line() > -car.LENGTH / 2)
        else:
            result = is_held(leader, seen | {id(car)})
        held[id(car)] = result
        return result

    return {id(v) for v in cars if is_held(v, set())}


def traffic_stats(vehicles: int, steps: int, seed: int, indexed: bool = True,
                  signal_plan: str = PROTECTED, model: TownModel | None = None) -> TrafficStats:
    """Run the town with `vehicles` cars for `steps` policy steps from `seed`, its
    signalised junctions on `signal_plan` (`signals.PLANS`); `model`: another map's
    (default: the town's)."""
    road = TownRoad(model, np_random=np.random.default_rng(seed), indexed=indexed,
                    signal_plan=signal_plan)
    road.spawner = Spawner(road, vehicles)
    road.spawner.populate()
    dt = 1.0 / FRAME_RATE
    standing: dict[int, float] = {}
    longest = 0.0
    stuck: set[int] = set()
    crashed: set[int] = set()
    counts, min_speed, red_crossings = [], float("inf"), 0
    entered = dict.fromkeys(road.town.junctions, 0)
    cpu = 0.0
    for _ in range(steps):
        for _ in range(FRAMES_PER_STEP):
            before = {id(v): v.to_stop_line() for v in road.vehicles
                      if isinstance(v, GiveWayTraffic)}
            start = time.process_time()
            road.act()
            road.step(dt)
            road.signals.update(dt)
            cpu += time.process_time() - start
            for v in road.vehicles:
                if not isinstance(v, GiveWayTraffic):
                    continue
                min_speed = min(min_speed, float(v.speed))
                if v.crashed:
                    crashed.add(id(v))
                if not before.get(id(v), 0.0) > 0.0 >= v.to_stop_line():
                    continue
                if (junction := road.town.by_approach.get(v.lane_index)) is not None:
                    entered[junction.name] += 1
                light = road.signals.light_for(v.lane_index)
                if light is not None and light.state(road.signals.time) == "red":
                    red_crossings += 1
        held = behind_red(road)
        for v in road.vehicles:
            if v.speed < STILL and id(v) not in held:
                standing[id(v)] = standing.get(id(v), 0.0) + FRAMES_PER_STEP * dt
                longest = max(longest, standing[id(v)])
                if standing[id(v)] >= STUCK_REPORT:
                    stuck.add(id(v))
            else:
                standing.pop(id(v), None)
        counts.append(len(road.vehicles))
    return TrafficStats(vehicles, steps, seed, indexed, float(np.mean(counts)) if counts else 0.0,
                        1000.0 * cpu / max(steps, 1), len(crashed),
                        0.0 if min_speed == float("inf") else min_speed, len(stuck),
                        round(longest, 3), red_crossings,
                        {name: 3600.0 * n / (steps * FRAMES_PER_STEP * dt)
                         for name, n in entered.items()}, signal_plan)
