"""Crossing a junction from the stop line the program released the ego at: the left and
right turns, and straight_through."""

from __future__ import annotations

import numpy as np
from highway_env.road.road import LaneIndex

from hprl.agents.rewards import turn_terms
from hprl.agents.table1 import TABLE1
from hprl.agents.town.option_envs.base import TownOptionEnv
from hprl.agents.town.option_envs.drive_straight import TownDriveStraight
from hprl.agents.town.routes import Route
from hprl.agents.town.tracking import next_on_route
from hprl.agents.town.traffic import GiveWayTraffic
from hprl.agents.town.world import short_of_line
from hprl.agents.world import StopLine


class _TownCrossing(TownOptionEnv):
    """From the stop line (the program released the ego: its light is green, or no rival
    at the unsignalised junction) to EXIT_GOAL into the exit lane, settled.

    Observation (the paper's turn tuple δx_c, δx_t, δx_n, v_ego, δ_angle): signed offset
    from the tracked lane's centre, distance to the way-point TARGET_INTO_EXIT into the
    exit lane, distance to the nearest object, speed, and heading minus the lane's
    heading (the CARLA way-point yaw)."""

    OBS_NAMES = ("dx_centre", "dx_target", "dx_nearest", "v_ego", "d_angle")
    OBS_BOUNDS = ((-5.0, 0.0, 0.0, 0.0, -np.pi), (5.0, 100.0, 50.0, 25.0, np.pi))
    DX_TARGET = 1
    #: m, front bumper to the stop line at the start: covers drive_straight's handover.
    #: No farther: a turn steers at least 0.2 towards its side from the start (Table 1),
    #: so it is already turning on the approach. From 2-3 m before the line, 0.05 rad and
    #: 0.4 m towards the inside (the corner of the initiation set), even the least steer
    #: cuts inside the left-turn arc off the road (9.6% of 500 starts drawn in that band;
    #: none from 0-2 m; from 2 m the corner clears the edge by 0.07 m), and the models
    #: failed more there. drive_straight hands over at 2 m: at ≤ 10 m/s it ends 0-2 m.
    START_BEFORE = (0.0, TownDriveStraight.HANDOVER_BEFORE)
    #: s into the cycle of S's lights at the start: the ego's approach S.s is green for
    #: 5-15 s more
    SIGNAL_START = (0.0, 10.0)
    CROSS_PROBABILITY = 0.7
    CROSS_SPEED = (5.0, 9.0)  # m/s, cross traffic at the start
    #: m at the far end of an approach where no cross traffic is placed
    CROSS_MARGIN = 5.0
    ENTER_TIME = 3.5  # s, the longest the ego takes from its start into the junction box
    EXIT_GOAL = 2.0  # m into the exit lane: the sub-goal
    TARGET_INTO_EXIT = 5.0  # m into the exit lane: the way-point of δx_t
    TIME_LIMIT = 40  # 8 s

    def _signal_start(self, cycle: float) -> float:
        return float(self.np_random.uniform(*self.SIGNAL_START))

    def _start(self, route: Route) -> tuple[Route, int, float]:
        approach = self.road.network.get_lane(route[1])
        return route, 1, short_of_line(approach,
                                       float(self.np_random.uniform(*self.START_BEFORE)))

    def _build(self) -> None:
        super()._build()
        self._add_cross_traffic()

    def _add_cross_traffic(self) -> None:
        """A car on each other approach of the ego's junction with probability
        CROSS_PROBABILITY, on a random movement. At `S` the split phases hold them at red;
        at `U` they give way. The program releases the ego only when it goes first
        (property 4), so a car is placed only where it can still stop comfortably once the
        ego has entered the box (within ENTER_TIME); that is farther from the conflict than
        the ego, which starts at its stop line, so none has priority."""
        rng, town, planner = self.np_random, self.road.town, self.road.planner
        junction, mine = town.by_connector[next_on_route(self.ego.route_plan, self.ego.leg)
                                           or self.ego.lane_index]
        for approach in junction.approaches:
            if approach == mine.approach or rng.random() >= self.CROSS_PROBABILITY:
                continue
            moves = [m for m in junction.movements if m.approach == approach]
            move = moves[int(rng.integers(len(moves)))]
            lane = self.road.network.get_lane(approach)
            speed = float(rng.uniform(*self.CROSS_SPEED))
            nearest = speed * self.ENTER_TIME - speed**2 / (2 * GiveWayTraffic.COMFORT_ACC_MIN)
            farthest = lane.length - self.CROSS_MARGIN
            if nearest >= farthest:
                continue
            to_line = float(rng.uniform(nearest, farthest))
            self.road.add(GiveWayTraffic, planner.route(approach, move.exit),
                          StopLine.s_on(lane) - to_line, speed, target_speed=speed)

    def _goal(self, route: Route, leg: int) -> tuple[LaneIndex, float]:
        """EXIT_GOAL into the exit lane after the next connector."""
        connector = next(i for i in range(leg, len(route))
                         if route[i] in self.road.town.by_connector)
        return route[connector + 1], self.EXIT_GOAL

    def features(self) -> np.ndarray:
        lat, d_angle, _ = self.handover_state(self.ego.lane_index)
        exit_lane = self.road.network.get_lane(self.goal_lane)
        target = exit_lane.position(self.TARGET_INTO_EXIT, 0.0)
        dx_t = float(np.linalg.norm(target - self.ego.position))
        return np.array([lat, dx_t, self.nearest_object(), self.ego.speed, d_angle])

    def reward_terms(self) -> dict[str, float]:
        lat, dx_t, dx_n, _, d_angle = self.features()
        return turn_terms(lat, dx_t, dx_n, d_angle, self.start_distance, self.failed(),
                          self.is_success())


class TownLeftTurn(_TownCrossing):
    """The left turn (paper eq 4); Table 1 steers it only left."""

    NAME = "left_turn"
    THROTTLE, STEER = TABLE1[NAME].throttle, TABLE1[NAME].steer
    ROUTES = (("S.s", "S.w"), ("U.s", "S.s"))
    #: 3 throttle and 11 steer levels, 0.03 apart (ours): on 6 levels, 0.06 apart, the
    #: DQN's misses reached the exit lane 0.00-0.06 rad short of drive_straight's heading
    #: bound (94.7% of 1000 validation starts; on 11, 96.8% and 99.3% for two seeds)
    DQN_BINS = (3, 11)


class TownRightTurn(_TownCrossing):
    """The right turn (paper eq 4); Table 1 steers it only right."""

    NAME = "right_turn"
    THROTTLE, STEER = TABLE1[NAME].throttle, TABLE1[NAME].steer
    ROUTES = (("S.s", "U.e"), ("U.s", "U.e"))
    DQN_BINS = (3, 6)


class TownStraightThrough(_TownCrossing):
    """Straight through a junction the program released the ego into: from the stop line
    to EXIT_GOAL into the exit lane across the box, with drive_straight's Table 1 ranges
    (the paper's drive-straight agent crosses junctions; ours hands over before the line,
    where the program decides). Triggered from drive_straight's termination set or from
    where the program stopped the ego at the line (its hand-back set: up to 2 m off and
    0.35 rad closing), so it must straighten the ego out while crossing; at U the cross
    traffic gives way as for the turns."""

    NAME = "straight_through"
    THROTTLE, STEER = TABLE1[NAME].throttle, TABLE1[NAME].steer
    ROUTES = (("S.s", "S.n"), ("U.s", "U.n"))
    DQN_BINS = TownDriveStraight.DQN_BINS  # drive_straight's 5 throttle and 5 steer levels
