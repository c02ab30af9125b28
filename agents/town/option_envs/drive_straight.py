"""drive_straight on the town: along a feed lane to where the next option takes over, or
back to the program where it must brake."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from highway_env.road.road import LaneIndex
from highway_env.vehicle.kinematics import Vehicle

from hprl.agents.control import (
    EMERGENCY_STOP,
    MAX_BRAKE_DECEL,
    Control,
    braking_closure,
    coast_distance,
)
from hprl.agents.perception import CAP
from hprl.agents.rewards import spec_const, straight_terms
from hprl.agents.table1 import TABLE1
from hprl.agents.town.option_envs.base import TownOptionEnv
from hprl.agents.town.options import FOLLOWERS, OPTIONS
from hprl.agents.town.passing import return_s
from hprl.agents.town.perception import route_lead, route_lead_gap
from hprl.agents.town.priority import own_light
from hprl.agents.town.routes import Route
from hprl.agents.town.traffic import BrakingTraffic
from hprl.agents.town.world import TownTraffic, short_of_line
from hprl.agents.world import StopLine

#: m along the two-lane section where drive_straight hands over to a planned lane change
LANE_CHANGE_AT = 30.0


class TownDriveStraight(TownOptionEnv):
    """From anywhere on a feed lane to the handover point HANDOVER_BEFORE the stop line,
    or back to the program where it must brake (this agent cannot: Table 1's throttle is
    0.2-1 and there is no brake): a lead within SAFE_GAP_LON (property 2), or a red light,
    or a yellow one it can still stop for, within RED_HANDOVER of the stop line
    (property 1). The hand-back succeeds if the program's emergency stop (full brake,
    8 m/s²) can stop short of the lead, even if the lead brakes as hard as traffic can
    (`braking_closure`), and of the stop line, in a lane state
    drive_straight can resume from after the stop; otherwise it pays r_c. It earns no
    sub-goal bonus: rushing a lead is not progress.

    The observation is the paper's tuple (δx_t, δx_c, v_ego, δx_lon: distance to the
    sub-goal, signed offset from the lane centre, speed, bumper gap to the lead along the
    route) plus `d_angle`, the heading error on the lane (ours): the termination set asks
    for a heading within 0.05 rad of the lane's, which the paper's tuple cannot see
    (models without it missed the box misaligned in 9 of 40 test episodes)."""

    NAME = "drive_straight"
    THROTTLE, STEER = TABLE1[NAME].throttle, TABLE1[NAME].steer
    OBS_NAMES = ("dx_target", "dx_centre", "v_ego", "dx_lead", "d_angle")
    OBS_BOUNDS = ((0.0, -5.0, 0.0, 0.0, -np.pi), (200.0, 5.0, 25.0, CAP, np.pi))
    ROUTES = (("S.s", "S.n"), ("S.w", "U.e"), ("U.s", "U.n"), ("U.e", "S.s"))
    #: m, front bumper to the stop line where a turn takes over (`crossing.START_BEFORE`
    #: starts there)
    HANDOVER_BEFORE = 2.0
    #: m short of the route's end where the last sub-goal is: two car lengths
    END_OF_ROUTE = 2 * Vehicle.LENGTH
    DX_TARGET = 0
    TIME_LIMIT = 150  # 30 s
    LEAD_GAP = (2.0, 30.0)  # m, start bumper gap above SAFE_GAP_LON (initiation: D_lon)
    #: lead speeds at the start [m/s] (ours), and the most it is slower than the ego
    LEAD_SPEEDS = (6.0, 12.0)
    LEAD_SLOWER = 2.0
    #: m, front bumper to a red stop line where the program takes over (ours: the e-stop
    #: distance at 15 m/s, 14 m, plus a policy step at 15 m/s and a margin)
    RED_HANDOVER = 25.0
    #: m at the end of a lane where no start is drawn, and before RED_HANDOVER on an
    #: approach (the program does not trigger drive_straight where it must stop at once)
    END_MARGIN = 10.0
    RED_MARGIN = 5.0
    STOP_MARGIN = 1.0  # m, left to the lead after the program's emergency stop (ours)
    BRAKE_PROBABILITY = 0.5  # the lead brakes during the episode
    BRAKE_AT = (1.0, 8.0)  # s after the start
    BRAKE_TO = (0.0, 0.5)  # × its speed
    #: s it stays slow, then drives on (ours: a lead that crawls for good left the
    #: program stopping and resuming behind it until any chain timed out)
    BRAKE_FOR = 6.0
    #: m/s below the followers' trigger speed that it tracks, so that it hands over
    #: inside their initiation box (tracking the trigger speed itself, the DQN arrived
    #: 0.04-0.16 m/s too fast in 4 of 50 drive_straight > right_turn chains)
    V_MARGIN = 2.0
    V_TARGET = min(OPTIONS[n].initiation.speed[1] for n in FOLLOWERS[NAME]) - V_MARGIN
    #: 5 throttle levels, 0.2 apart (ours): throttle t settles at t * 20 m/s
    #: (`control.DRAG`), so 0.4 holds V_TARGET; 5 steer levels
    DQN_BINS = (5, 5)
    #: draws of a start state with room to slow down before a reset gives up (ours: 9 in
    #: 100 of the three-leg chain's starts are drawn again)
    MAX_DRAWS = 100

    def _build(self) -> None:
        """A start drawn from the initiation set, again while it lacks `room_to_slow`."""
        for _ in range(self.MAX_DRAWS):
            super()._build()
            if self.room_to_slow():
                return
        raise RuntimeError(f"{self.NAME}: no start with room to slow down in "
                           f"{self.MAX_DRAWS} draws on {self.ego.route_plan}")

    def room_to_slow(self) -> bool:
        """Part of the initiation set besides the lane-state box: the ego can coast at the
        least throttle down to V_TARGET before the sub-goal (it has no brake; the program
        does not trigger it at 15 m/s a few metres before a turn, it slows the ego
        first). Distance as the crow flies, which is never more than along the road."""
        needed = coast_distance(float(self.ego.speed), self.V_TARGET, self.THROTTLE[0])
        return bool(self.features()[0] >= needed)

    def _add_lead(self, route: Route, leg: int, s: float, speed: float) -> None:
        """A lead that keeps its speed or, with BRAKE_PROBABILITY, brakes."""
        rng = self.np_random
        if rng.random() >= self.BRAKE_PROBABILITY:
            super()._add_lead(route, leg, s, speed)
            return
        brake_at = self.road.signals.time + float(rng.uniform(*self.BRAKE_AT))
        self.road.add(BrakingTraffic, route, s, speed, leg=leg, target_speed=speed,
                      brake_at=brake_at, brake_to=float(speed * rng.uniform(*self.BRAKE_TO)),
                      release_at=brake_at + self.BRAKE_FOR)

    def _lead_gap_range(self) -> tuple[float, float]:
        safe = spec_const("SAFE_GAP_LON")
        return safe + self.LEAD_GAP[0], safe + self.LEAD_GAP[1]

    def _lead_speed(self, ego_speed: float) -> float:
        """In LEAD_SPEEDS and at most LEAD_SLOWER than the ego at the start (it may brake
        later: then the program takes over)."""
        low, high = self.LEAD_SPEEDS
        return float(self.np_random.uniform(max(low, ego_speed - self.LEAD_SLOWER),
                                            max(high, ego_speed)))

    def _start(self, route: Route) -> tuple[Route, int, float]:
        """Anywhere on the start lane (at `start_s` m into it if the reset's options say,
        a scenario's placement), but not where a red light would hand the ego back at once
        (the program does not trigger drive_straight there)."""
        options = self._options or {}
        leg = int(options.get("leg", 0))
        lane = self.road.network.get_lane(route[leg])
        end = float(lane.length) - self.END_MARGIN
        if route[leg] in self.road.town.by_approach:
            end = min(end, StopLine.s_on(lane) - self.RED_HANDOVER - self.RED_MARGIN)
        if "start_s" in options:
            return route, leg, min(float(options["start_s"]), max(end, 0.0))
        return route, leg, float(self.np_random.uniform(0.0, max(end, 0.0)))

    def stop_line_ahead(self) -> float:
        """Front bumper to the stop line of the goal lane while the ego's own light there
        is red, or yellow and it can still stop [m]; CAP otherwise."""
        if (self.ego.lane_index != self.goal_lane
                or self.goal_lane not in self.road.town.by_approach):
            return CAP
        light = own_light(self.road, self.ego)
        lane = self.road.network.get_lane(self.goal_lane)
        line = float(short_of_line(lane, 0.0) - lane.local_coordinates(self.ego.position)[0])
        if light == "red" or (light == "yellow" and self._stop_distance() <= line):
            return line
        return CAP

    def _stop_distance(self) -> float:
        """m the program's emergency stop needs from the ego's speed."""
        return float(self.ego.speed) ** 2 / (2 * MAX_BRAKE_DECEL)

    def program_takes_over(self) -> bool:
        gap = route_lead_gap(self.road, self.ego)
        return bool(gap < spec_const("SAFE_GAP_LON")
                    or self.stop_line_ahead() <= self.RED_HANDOVER)

    def program_can_stop(self) -> bool:
        """The emergency stop ends STOP_MARGIN short of the lead even if the lead brakes
        as hard as it can from now (traffic's IDM clips at ACC_MAX; an obstacle is at
        rest), and short of a stop line it must stop at."""
        gap, speed = route_lead(self.road, self.ego)
        closure = braking_closure(float(self.ego.speed), speed, TownTraffic.ACC_MAX)
        return (closure <= gap - self.STOP_MARGIN
                and self._stop_distance() <= self.stop_line_ahead())

    def program_control(self) -> Control:
        """The spec's obligation: at a red or yellow light the full emergency stop
        (property 1: `e_stop`, wheels straight); behind a lead only its longitudinal half
        (property 2: `e_stop_lon`), and the program steers towards the lane's heading
        within drive_straight's steer range. With the wheels straight the heading a lane
        change ends with (up to 0.35 rad) carried the ego across the lane centre and
        stopped it turned away from it, outside drive_straight's initiation set; with the
        agent's steer (what the shield would pass through) the DDPG steered further in."""
        if self.stop_line_ahead() <= self.RED_HANDOVER:
            return EMERGENCY_STOP
        heading_error = self.handover_state(self.ego.lane_index)[1]
        return replace(EMERGENCY_STOP, steer=float(np.clip(-heading_error, *self.STEER)))

    def _goal(self, route: Route, leg: int) -> tuple[LaneIndex, float]:
        """The next handover point: before the next stop line, or where the next lane
        change starts (on a passing lane: past what it passes, `passing.return_s`), or
        the end of the route."""
        for i in range(leg, len(route)):
            lane = self.road.network.get_lane(route[i])
            if route[i] in self.road.town.by_approach:
                return route[i], short_of_line(lane, self.HANDOVER_BEFORE)
            if route[i] in self.road.town.passing:
                return route[i], return_s(self.road, self.ego, self.road.town.passing[route[i]])
            if i + 1 < len(route) and route[i + 1][:2] == route[i][:2]:
                return route[i], LANE_CHANGE_AT
        last = self.road.network.get_lane(route[-1])
        return route[-1], float(last.length) - self.END_OF_ROUTE

    def features(self) -> np.ndarray:
        lane = self.road.network.get_lane(self.goal_lane)
        target = lane.position(self.goal_s, 0.0)
        _, lat, d_angle = self._lane_coordinates()
        return np.array([float(np.linalg.norm(target - self.ego.position)), lat,
                         self.ego.speed, route_lead_gap(self.road, self.ego), d_angle])

    def reward_terms(self) -> dict[str, float]:
        dx_t, lat, v, gap, _ = self.features()
        return straight_terms(lat, v, gap, dx_t, self.start_distance, self.failed(),
                              self.reached_sub_goal(), v_target=self.V_TARGET)
