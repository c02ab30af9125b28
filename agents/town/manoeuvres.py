"""Option-style manoeuvre envs on the town map (gymnasium ids in `learning.py`; the shipped
`agents/models/town_*.zip` are trained on them).

Each env is the town with a start distribution drawn from the option's initiation set
(`options.OPTIONS`) at a place where the program triggers it, and an episode that ends in
the termination set (success), a collision, off the road, or at the time limit. The
observation and action spaces are the shipped envs' (the paper's tuples, Table 1), so the
retrained models keep their interfaces, and so are the reward terms (`rewards.py`), except
that drive_straight's following-gap term is the spec's SAFE_GAP_LON-based `safe_gap`.
Starts vary with and without a lead and with the lights at any point of their cycle.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, ClassVar, cast

import numpy as np
from highway_env.road.road import LaneIndex

from hprl.agents.control import (
    EMERGENCY_STOP,
    MAX_BRAKE_DECEL,
    Control,
    braking_closure,
    coast_distance,
)
from hprl.agents.envs import (
    CAP,
    SPECS,
    ChangeLeftLaneEnv,
    ChangeRightLaneEnv,
    DriveStraightEnv,
    LeftTurnEnv,
    ManoeuvreEnv,
    RightTurnEnv,
)
from hprl.agents.perception import target_gap
from hprl.agents.rewards import (
    lane_change_terms,
    safe_gap,
    spec_const,
    straight_terms,
    turn_terms,
)
from hprl.agents.town.env import TownEnv
from hprl.agents.town.options import FOLLOWERS, OPTIONS, OptionSets
from hprl.agents.town.perception import route_lead, route_lead_gap
from hprl.agents.town.priority import own_light
from hprl.agents.town.routes import Route
from hprl.agents.town.tracking import next_on_route
from hprl.agents.town.traffic import BrakingTraffic, GiveWayTraffic
from hprl.agents.town.world import (
    TownEgo,
    TownRoad,
    TownTraffic,
    short_of_line,
    town_model,
)
from hprl.agents.world import StopLine, wrap_angle

#: m along the two-lane section where drive_straight hands over to a planned lane change
LANE_CHANGE_AT = 30.0
#: m, free target-lane gap a tight-lead start gets: C_EPS plus a car length of slack (ours)
C_EPS_ROOM = 14.0


class TownOptionEnv(TownEnv):
    """Common start sampling and termination; subclasses say where and towards what."""

    NAME: ClassVar[str]
    PAPER_ENV: ClassVar[type[ManoeuvreEnv]]
    #: policy steps an episode may last (the scene env's limit unless a scene needs more)
    TIME_LIMIT: ClassVar[int]
    LEAD_PROBABILITY: ClassVar[float] = 0.5
    LEAD_GAP: ClassVar[tuple[float, float]] = (10.0, 40.0)  # m, bumper gap at the start
    #: lead speed range [m/s]; None: the ego's start speed
    LEAD_SPEED: ClassVar[tuple[float, float] | None] = None
    #: (entry, exit) routes the option is triggered on
    ROUTES: ClassVar[tuple[tuple[str, str], ...]]
    #: DQN grid (throttle, steer) where it differs from the scene env's (`envs.SPECS`)
    DQN_BINS: ClassVar[tuple[int, int] | None] = None

    goal_lane: LaneIndex
    goal_s: float
    time: float  # s, AbstractEnv's policy clock
    steps: int  # sim frames so far
    _options: dict[str, Any] | None = None
    #: feature index of δx_t (the progress term's distance), and its value at the start
    DX_TARGET: ClassVar[int]
    start_distance: float

    @property
    def sets(self) -> OptionSets:
        return OPTIONS[self.NAME]

    def _build(self) -> None:
        rng = self.np_random
        cycle = town_model().plans["S"].cycle
        self.road = TownRoad(np_random=rng, signal_start=self._signal_start(cycle))
        self.signals = self.road.signals
        options, planner = self._options or {}, self.road.planner
        entry, exit_ = options.get("route", self.ROUTES[int(rng.integers(len(self.ROUTES)))])
        planned = planner.between(entry, exit_)
        if "via" in options:  # e.g. a lane change the program plans
            planned = (planner.route(planned[0], options["via"])
                       + planner.route(options["via"], planned[-1])[1:])
        route, leg, s = self._start(planned)
        lat, heading, speed = self.sets.initiation.sample(rng)
        self.ego = self.vehicle = self.road.add(TownEgo, route, s, speed, lat, heading, leg)
        if rng.random() < self.LEAD_PROBABILITY:
            lane = self.road.network.get_lane(route[leg])
            gap = float(rng.uniform(*self._lead_gap_range())) + self.ego.LENGTH
            v = self._lead_speed(speed)
            if s + gap < lane.length:  # on its own lane's route: the ego's may change lanes
                self._add_lead(self.road.planner.route(route[leg], route[-1]), 0, s + gap, v)
        self._aim()

    def _add_lead(self, route: Route, leg: int, s: float, speed: float) -> None:
        """The lead placed at the start, at `s` on `route[leg]`."""
        self.road.add(TownTraffic, route, s, speed, leg=leg, target_speed=speed)

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Options (chains): "route": (entry, exit) instead of one of ROUTES; "via": a lane
        the route must use; "leg" (drive_straight): the route lane to start on."""
        self._options = options
        return cast(tuple[np.ndarray, dict[str, Any]], super().reset(seed=seed, options=options))

    def continue_from(self, previous: TownOptionEnv) -> np.ndarray:
        """Take over `previous`'s world where its option terminated (the program's
        handover): same road, traffic, lights and ego; a new goal on the ego's route."""
        self.road, self.signals = previous.road, previous.signals
        self.ego = self.vehicle = previous.ego
        self.schedule = previous.schedule
        self.time, self.steps = float(previous.time), int(previous.steps)
        self.red_light_crossings = 0
        self._aim()
        obs: np.ndarray = self.observation_type.observe()
        return obs

    def _aim(self) -> None:
        """Set the goal from the ego's position on its route, and the progress scale."""
        self.goal_lane, self.goal_s = self._goal(self.ego.route_plan, self.ego.leg)
        self.start_distance = max(float(self.features()[self.DX_TARGET]), 1.0)

    def goal(self) -> tuple[LaneIndex, float]:
        """(lane, s) of the option's sub-goal."""
        return self.goal_lane, self.goal_s

    def _goal(self, route: Route, leg: int) -> tuple[LaneIndex, float]:
        """(lane, s) where the option's sub-goal is, ahead of `route[leg]`."""
        raise NotImplementedError

    def _signal_start(self, cycle: float) -> float:
        return float(self.np_random.uniform(0.0, cycle))

    def _lead_gap_range(self) -> tuple[float, float]:
        """Bumper gap range of the lead placed at the start [m]."""
        return self.LEAD_GAP

    def _lead_speed(self, ego_speed: float) -> float:
        """Speed of the lead placed at the start [m/s]."""
        if self.LEAD_SPEED is None:
            return ego_speed
        return float(self.np_random.uniform(*self.LEAD_SPEED))

    def _start(self, route: Route) -> tuple[Route, int, float]:
        """(route, leg, s along it) of the trigger point, drawn at reset."""
        raise NotImplementedError

    def handover_state(self, lane_index: LaneIndex) -> tuple[float, float, float]:
        """(lateral offset, heading error, speed) of the ego on `lane_index`."""
        lane = self.road.network.get_lane(lane_index)
        s, lat = lane.local_coordinates(self.ego.position)
        return (float(lat), wrap_angle(self.ego.heading - float(lane.heading_at(s))),
                float(self.ego.speed))

    def _goal_reached(self) -> bool:
        lane = self.road.network.get_lane(self.goal_lane)
        return bool(self.ego.lane_index == self.goal_lane
                    and lane.local_coordinates(self.ego.position)[0] >= self.goal_s)

    def program_takes_over(self) -> bool:
        """Whether the program must take the ego back now (only options with a
        `to_program` set: drive_straight's braking cases)."""
        return False

    def program_can_stop(self) -> bool:
        """Whether the program's emergency stop can still stop in time."""
        return True

    def program_control(self) -> Control:
        """What the program sends while it has taken over: the emergency stop."""
        return EMERGENCY_STOP

    def reached_sub_goal(self) -> bool:
        """The sub-goal reached inside the termination set (the next option takes over)."""
        return bool(self._goal_reached() and not self.ego.crashed
                    and self.sets.termination.contains(*self.handover_state(self.goal_lane)))

    def handed_back(self) -> bool:
        """Handed back to the program in a state it can stop from and resume from."""
        box = self.sets.to_program
        return bool(box is not None and self.program_takes_over() and not self.ego.crashed
                    and self.program_can_stop()
                    and box.contains(*self.handover_state(self.ego.lane_index)))

    def is_success(self) -> bool:
        """The option terminated in its termination set: the sub-goal, or (drive_straight)
        a safe hand-back to the program."""
        return self.reached_sub_goal() or self.handed_back()

    def _is_terminated(self) -> bool:
        return (super()._is_terminated() or self._goal_reached()
                or (self.sets.to_program is not None and self.program_takes_over()))

    def failed(self) -> bool:
        """Also a failed handover: the goal reached, or the ego handed back to the program,
        outside the termination set (what follows cannot take over from there), so it pays
        r_c as a collision does."""
        ended = self._goal_reached() or (self.sets.to_program is not None
                                         and self.program_takes_over())
        return super().failed() or (ended and not self.is_success())

    def features(self) -> np.ndarray:
        raise NotImplementedError

    def _info(self, obs: Any, action: Any = None) -> dict[str, Any]:
        info = super()._info(obs, action)
        info["handover_state"] = self.handover_state(self.goal_lane)
        info["to_program"] = self.handed_back()
        return info


class TownDriveStraight(TownOptionEnv):
    """From anywhere on a feed lane to the handover point 2 m before the stop line, or
    back to the program where it must brake (this agent cannot: Table 1's throttle is
    0.2-1 and there is no brake): a lead within SAFE_GAP_LON (property 2), or a red light,
    or a yellow one it can still stop for, within RED_HANDOVER of the stop line
    (property 1). The hand-back succeeds if the program's emergency stop (full brake,
    8 m/s²) can stop short of the lead, even if the lead brakes as hard as traffic can
    (`braking_closure`), and of the stop line, in a lane state
    drive_straight can resume from after the stop; otherwise it pays r_c. It earns no
    sub-goal bonus: rushing a lead is not progress.

    The observation is the paper's tuple plus `d_angle`, the heading error on the lane
    (ours): the termination set asks for a heading within 0.05 rad of the lane's, which the
    paper's tuple cannot see (models without it missed the box misaligned in 9 of 40
    test episodes)."""

    NAME, PAPER_ENV = "drive_straight", DriveStraightEnv
    THROTTLE, STEER = DriveStraightEnv.THROTTLE, DriveStraightEnv.STEER
    OBS_NAMES = (*DriveStraightEnv.OBS_NAMES, "d_angle")
    OBS_BOUNDS = ((*DriveStraightEnv.OBS_BOUNDS[0], -np.pi),
                  (*DriveStraightEnv.OBS_BOUNDS[1], np.pi))
    ROUTES = (("S.s", "S.n"), ("S.w", "U.e"), ("U.s", "U.n"), ("U.e", "S.s"))
    #: m, front bumper to the stop line where a turn takes over: no farther than a turn
    #: can start from (`_TownTurn.START_BEFORE`)
    HANDOVER_BEFORE = 2.0
    DX_TARGET = 0
    TIME_LIMIT = SPECS["drive_straight"][1]
    LEAD_GAP = (2.0, 30.0)  # m, start bumper gap above SAFE_GAP_LON (initiation: D_lon)
    #: m, front bumper to a red stop line where the program takes over (ours: the e-stop
    #: distance at 15 m/s, 14 m, plus a policy step at 15 m/s and a margin)
    RED_HANDOVER = 25.0
    STOP_MARGIN = 1.0  # m, left to the lead after the program's emergency stop (ours)
    BRAKE_PROBABILITY = 0.5  # the lead brakes during the episode
    BRAKE_AT = (1.0, 8.0)  # s after the start
    BRAKE_TO = (0.0, 0.5)  # × its speed
    #: s it stays slow, then drives on (ours: a lead that crawls for good left the
    #: program stopping and resuming behind it until any chain timed out)
    BRAKE_FOR = 6.0
    #: m/s, the speed it tracks (ours): 2 m/s under the trigger box's 10 m/s, so that it
    #: hands over to a turn or lane change inside that box (tracking 10 m/s, the DQN
    #: arrived at 10.04-10.16 m/s in 4 of 50 drive_straight > right_turn chains)
    V_TARGET = min(OPTIONS[n].initiation.speed[1] for n in FOLLOWERS["drive_straight"]) - 2.0
    #: 5 throttle levels, 0.2 apart (ours): throttle t settles at t * 20 m/s
    #: (`control.DRAG`), so 0.4 holds V_TARGET; on the scene's 4 levels (0.2, 0.47, ...)
    #: the DQN hovered at 9-9.5 m/s, where left_turn fails more often after it
    DQN_BINS = (5, SPECS["drive_straight"][2][1])

    #: draws of a start state with room to slow down before a reset gives up (ours: the
    #: scene's starts never lack room; 9 in 100 of the three-leg chain's are drawn again)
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
        """6-12 m/s and at most 2 m/s slower than the ego at the start (it may brake later:
        then the program takes over)."""
        return float(self.np_random.uniform(max(6.0, ego_speed - 2.0), max(12.0, ego_speed)))

    def _start(self, route: Route) -> tuple[Route, int, float]:
        """Anywhere on the start lane, but not where a red light would hand the ego back
        at once (the program does not trigger drive_straight there)."""
        leg = int((self._options or {}).get("leg", 0))
        lane = self.road.network.get_lane(route[leg])
        end = float(lane.length) - 10.0
        if route[leg] in self.road.town.by_approach:
            end = min(end, float(lane.length) - StopLine.LENGTH - self.RED_HANDOVER - 5.0)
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
        change starts, or the end of the route."""
        for i in range(leg, len(route)):
            lane = self.road.network.get_lane(route[i])
            if route[i] in self.road.town.by_approach:
                return route[i], short_of_line(lane, self.HANDOVER_BEFORE)
            if i + 1 < len(route) and route[i + 1][:2] == route[i][:2]:
                return route[i], LANE_CHANGE_AT
        last = self.road.network.get_lane(route[-1])
        return route[-1], float(last.length) - 2 * TownEgo.LENGTH

    def features(self) -> np.ndarray:
        lane = self.road.network.get_lane(self.goal_lane)
        target = lane.position(self.goal_s, 0.0)
        _, lat, d_angle = self._lane_coordinates()
        return np.array([float(np.linalg.norm(target - self.ego.position)), lat,
                         self.ego.speed, route_lead_gap(self.road, self.ego), d_angle])

    def reward_terms(self) -> dict[str, float]:
        dx_t, lat, v, gap, _ = self.features()
        return straight_terms(lat, v, gap, dx_t, self.start_distance, self.failed(),
                              self.reached_sub_goal(), gap_term=safe_gap,
                              v_target=self.V_TARGET)


class _TownTurn(TownOptionEnv):
    """From the stop line (the program released the ego: its light is green, or no rival
    at the unsignalised junction) to 2 m into the exit lane, settled."""

    OBS_NAMES, OBS_BOUNDS = LeftTurnEnv.OBS_NAMES, LeftTurnEnv.OBS_BOUNDS
    THROTTLE = LeftTurnEnv.THROTTLE
    DX_TARGET = 1
    #: m, front bumper to the stop line at the start: covers drive_straight's handover.
    #: No farther: a turn steers at least 0.2 towards its side from the start (Table 1),
    #: so it is already turning on the approach. From 2-3 m before the line, 0.05 rad and
    #: 0.4 m towards the inside (the corner of the initiation set), even the least steer
    #: cuts inside the left-turn arc off the road (9.6% of 500 starts drawn in that band;
    #: none from 0-2 m; from 2 m the corner clears the edge by 0.07 m), and the models
    #: failed more there. drive_straight hands over at 2 m: at ≤ 10 m/s it ends 0-2 m.
    START_BEFORE = (0.0, 2.0)
    CROSS_PROBABILITY = 0.7
    ENTER_TIME = 3.5  # s, the longest the ego takes from its start into the junction box
    TIME_LIMIT = SPECS["left_turn"][1]

    def _signal_start(self, cycle: float) -> float:
        return float(self.np_random.uniform(0.0, 10.0))  # S.s green for 5-15 s more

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
        at `U` they give way. The program releases the turn only when the ego goes first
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
            speed = float(rng.uniform(5.0, 9.0))
            nearest = speed * self.ENTER_TIME - speed**2 / (2 * GiveWayTraffic.COMFORT_ACC_MIN)
            if nearest >= lane.length - 5.0:
                continue
            to_line = float(rng.uniform(nearest, lane.length - 5.0))
            self.road.add(GiveWayTraffic, planner.route(approach, move.exit),
                          float(lane.length) - StopLine.LENGTH - to_line, speed,
                          target_speed=speed)

    def _goal(self, route: Route, leg: int) -> tuple[LaneIndex, float]:
        """2 m into the exit lane after the next connector."""
        connector = next(i for i in range(leg, len(route))
                         if route[i] in self.road.town.by_connector)
        return route[connector + 1], 2.0

    def features(self) -> np.ndarray:
        lat, d_angle, _ = self.handover_state(self.ego.lane_index)
        exit_lane = self.road.network.get_lane(self.goal_lane)
        dx_t = float(np.linalg.norm(exit_lane.position(5.0, 0.0) - self.ego.position))
        return np.array([lat, dx_t, self.nearest_object(), self.ego.speed, d_angle])

    def reward_terms(self) -> dict[str, float]:
        lat, dx_t, dx_n, _, d_angle = self.features()
        return turn_terms(lat, dx_t, dx_n, d_angle, self.start_distance, self.failed(),
                          self.is_success())


class TownLeftTurn(_TownTurn):
    NAME, PAPER_ENV, STEER = "left_turn", LeftTurnEnv, LeftTurnEnv.STEER
    ROUTES = (("S.s", "S.w"), ("U.s", "S.s"))
    #: 11 steer levels, 0.03 apart (ours; the scene env's 6 are 0.06 apart): the DQN's
    #: misses on 6 reached the exit lane 0.00-0.06 rad short of drive_straight's heading
    #: bound (94.7% of 1000 validation starts; on 11, 96.8% and 99.3% for two seeds)
    DQN_BINS = (3, 11)


class TownRightTurn(_TownTurn):
    NAME, PAPER_ENV, STEER = "right_turn", RightTurnEnv, RightTurnEnv.STEER
    ROUTES = (("S.s", "U.e"), ("U.s", "U.e"))


class TownStraightThrough(_TownTurn):
    """Straight through a junction the program released the ego into: from the stop line
    to 2 m into the exit lane across the box, with drive_straight's Table 1 ranges (the
    paper's drive-straight agent crosses junctions; ours hands over before the line, where
    the program decides). Triggered from drive_straight's termination set or from where
    the program stopped the ego at the line (its hand-back set: up to 2 m off and 0.35 rad
    closing), so it must straighten the ego out while crossing; at U the cross traffic
    gives way as for the turns."""

    NAME, PAPER_ENV = "straight_through", DriveStraightEnv
    THROTTLE, STEER = DriveStraightEnv.THROTTLE, DriveStraightEnv.STEER
    ROUTES = (("S.s", "S.n"), ("U.s", "U.n"))
    #: drive_straight's 5 throttle and 5 steer levels
    DQN_BINS = TownDriveStraight.DQN_BINS


class _TownLaneChange(TownOptionEnv):
    """On the link's two-lane section behind a slow or stopped lead, into the neighbour
    lane, closing gently enough for drive_straight, with traffic in the target lane.

    A lane change can only steer towards its target, so its yaw only grows: the gentlest
    change (constant minimum steer) needs ~15 m of travel to clear the lead, and a
    constant steer sharp enough for less arrives too steep for drive_straight. With
    probability TIGHT_PROBABILITY the lead is stopped TIGHT_GAP ahead (less by
    TIGHT_SLOPE per m of head start towards the target lane), which only a
    steer that starts sharp and eases off (feedback on the yaw) clears inside the
    termination set. Target-lane traffic is a pair of cars with a free gap of
    TARGET_GAP between them beside the ego, below and above the spec's C_EPS: while the
    target gap is below C_EPS the shield holds the ego at a stop (property 5, applied in
    the loop: the program's emergency stop through `Control`). A moving ego held behind
    a tight lead could not clear it after braking, so tight starts are either queued (the
    ego at rest behind the lead, any pair) or get a pair the ego fits beside."""

    LEAD_PROBABILITY = 1.0  # the reason to change lanes
    TIME_LIMIT = 50  # 10 s: 6 s of the scene env plus up to 4 s held by the shield
    LEAD_GAP = (15.0, 40.0)
    LEAD_SPEED = (0.0, 5.0)
    TIGHT_PROBABILITY = 0.9
    #: m, bumper gap to a stopped tight lead from a centred, aligned start, and its spread
    TIGHT_GAP = (6.5, 7.0)
    #: m of tight gap less per m of head start towards the target lane (ours, simulated:
    #: the sharp-then-gentle change covers ~2.5 m of road per m of lateral distance)
    TIGHT_SLOPE = 2.5
    HEAD_START_PER_RAD = 8.0  # m of lateral head start per rad of heading towards the target
    #: a tight start with the ego queued at rest behind the lead (any target gap)
    QUEUED_PROBABILITY = 0.5
    PAIR_PROBABILITY = 0.8
    TARGET_GAP = (4.0, 20.0)  # m, free length between the pair (C_EPS = 9 m)

    OBS_NAMES = ChangeLeftLaneEnv.OBS_NAMES
    #: The paper's tuple scaled to what a town lane change spans (the scene env's ±π yaw
    #: and 0-100 m δx_t leave the sharp-to-gentle switch, ~0.12 rad, at 0.04 of the
    #: learner's input range; δx_t, to a point 30 m ahead, spans 30.0-30.35 m here).
    OBS_BOUNDS = ((-0.7, -0.7, 29.9, 0.0), (0.7, 0.7, 30.4, 15.0))
    THROTTLE = ChangeLeftLaneEnv.THROTTLE
    ROUTES = (("S.w", "U.e"), ("S.s", "U.n"), ("S.n", "U.s"))
    DX_TARGET = 2
    #: m along the two-lane section at the start: covers drive_straight's handover
    START_S = (10.0, 50.0)
    FROM_LANE: ClassVar[int]
    TO_LANE: ClassVar[int]
    tight: bool  # this start's lead is a tight one
    holds: int  # policy steps the shield held the ego

    def _lead_gap_range(self) -> tuple[float, float]:
        """Tight gaps shrink with the start's head start towards the target lane, so the
        lead is as hard to clear from every start state (a constant steer cannot suit
        them all)."""
        self.tight = bool(self.np_random.random() < self.TIGHT_PROBABILITY)
        if not self.tight:
            return self.LEAD_GAP
        lat, heading_error, _ = self.handover_state(self.ego.lane_index)
        side = 1.0 if self.TO_LANE > self.FROM_LANE else -1.0  # right is positive
        head_start = side * (lat + self.HEAD_START_PER_RAD * heading_error)
        shift = -self.TIGHT_SLOPE * head_start
        return self.TIGHT_GAP[0] + shift, self.TIGHT_GAP[1] + shift

    def _lead_speed(self, ego_speed: float) -> float:
        return 0.0 if self.tight else super()._lead_speed(ego_speed)

    def _build(self) -> None:
        super()._build()
        self.holds = 0
        rng = self.np_random
        if rng.random() >= self.PAIR_PROBABILITY:
            return
        queued = self.tight and rng.random() < self.QUEUED_PROBABILITY
        if queued:  # stopped behind the lead: a hold costs no room
            self.ego.speed = 0.0
        fits = self.tight and not queued
        free = float(rng.uniform(C_EPS_ROOM, self.TARGET_GAP[1]) if fits
                     else rng.uniform(*self.TARGET_GAP))
        target = self.road.network.get_lane(self.goal_lane)
        s_ego = float(target.local_coordinates(self.ego.position)[0])
        if fits:  # the ego's front half at the gap's centre, the pair its speed
            speed = float(np.clip(self.ego.speed + rng.uniform(-1.0, 1.0), 3.0, 10.0))
            centre = s_ego + float(rng.uniform(0.0, 2.0))
        else:  # anywhere beside the gap, the pair at 6-10 m/s (a held ego is passed)
            speed = float(rng.uniform(6.0, 10.0))
            centre = s_ego + float(rng.uniform(-0.5, 0.5)) * free
        length = self.ego.LENGTH
        route = self.road.planner.route(self.goal_lane, self.ego.route_plan[-1])
        for s in (centre - free / 2 - length / 2, centre + free / 2 + length / 2):
            if 0.0 <= s < target.length:
                self.road.add(TownTraffic, route, s, speed, target_speed=speed)

    def shield_holds(self) -> bool:
        """Property 5 in the loop: the target gap is below C_EPS before the ego is in."""
        if self.ego.lane_index == self.goal_lane:
            return False
        others = [v for v in self.road.vehicles if v is not self.ego]
        return target_gap(self.ego, self.road.network.get_lane(self.goal_lane),
                          others) < spec_const("C_EPS")

    def _simulate(self, action: np.ndarray | Control | None = None) -> None:
        if action is not None and self.shield_holds():
            self.holds += 1
            action = EMERGENCY_STOP
        super()._simulate(action)

    def _info(self, obs: Any, action: Any = None) -> dict[str, Any]:
        info = super()._info(obs, action)
        info["shield_holds"] = self.holds
        return info

    def _start(self, route: Route) -> tuple[Route, int, float]:
        """The route re-planned to enter the link in FROM_LANE and change to TO_LANE."""
        planner = self.road.planner
        start = planner.route(route[0], ("L.a", "L.b", self.FROM_LANE))
        changed = start + planner.route(("L.a", "L.b", self.TO_LANE), route[-1])
        return changed, len(start) - 1, float(self.np_random.uniform(*self.START_S))

    def _goal(self, route: Route, leg: int) -> tuple[LaneIndex, float]:
        """Anywhere in the lane the route changes into next."""
        change = next(i for i in range(leg, len(route) - 1)
                      if route[i + 1][:2] == route[i][:2])
        return route[change + 1], 0.0

    def features(self) -> np.ndarray:
        _, d_yaw, _ = self.handover_state(self.goal_lane)
        lane = self.road.network.get_lane(self.goal_lane)
        s = lane.local_coordinates(self.ego.position)[0]
        dx_t = float(np.linalg.norm(lane.position(s + 30.0, 0.0) - self.ego.position))
        return np.array([wrap_angle(self.ego.heading), d_yaw, dx_t, self.ego.speed])

    def reward_terms(self) -> dict[str, float]:
        _, d_yaw, _, _ = self.features()
        return lane_change_terms(self.ego.lane_index == self.goal_lane,
                                 self.ego.control.steer, d_yaw, self.failed(),
                                 self.is_success())


class TownChangeLeftLane(_TownLaneChange):
    NAME, PAPER_ENV, STEER = "change_left_lane", ChangeLeftLaneEnv, ChangeLeftLaneEnv.STEER
    FROM_LANE, TO_LANE = 1, 0


class TownChangeRightLane(_TownLaneChange):
    NAME, PAPER_ENV, STEER = "change_right_lane", ChangeRightLaneEnv, ChangeRightLaneEnv.STEER
    FROM_LANE, TO_LANE = 0, 1


#: The option envs by manoeuvre name.
TOWN_OPTIONS: dict[str, type[TownOptionEnv]] = {cls.NAME: cls for cls in (
    TownDriveStraight, TownLeftTurn, TownRightTurn, TownChangeLeftLane, TownChangeRightLane,
    TownStraightThrough)}
