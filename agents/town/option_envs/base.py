"""What every town option env shares: a start drawn from the option's initiation set
(`options.OPTIONS`) where the program triggers it, an episode that ends in the termination
set (success), a collision, off the road, or at the time limit, and the handover to the
next option (`continue_from`).

The observations are the paper's tuples and the actions Table 1's ranges (`table1.py`);
the rewards are the paper's terms (`rewards.py`). Starts vary with and without a lead and
with the lights at any point of their cycle.
"""

from __future__ import annotations

from typing import Any, ClassVar, cast

import numpy as np
from highway_env.road.road import LaneIndex

from hprl.agents.control import EMERGENCY_STOP, Control
from hprl.agents.town.env import TownEnv
from hprl.agents.town.options import OPTIONS, OptionSets
from hprl.agents.town.routes import Route
from hprl.agents.town.traffic import GiveWayTraffic
from hprl.agents.town.world import TownEgo, TownRoad, town_model
from hprl.agents.world import lane_state


class TownOptionEnv(TownEnv):
    """Common start sampling and termination; subclasses say where and towards what."""

    NAME: ClassVar[str]
    #: policy steps an episode may last
    TIME_LIMIT: ClassVar[int]
    #: the DQN's grid of (throttle, steer) levels over the Table 1 range
    DQN_BINS: ClassVar[tuple[int, int]]
    LEAD_PROBABILITY: ClassVar[float] = 0.5
    LEAD_GAP: ClassVar[tuple[float, float]] = (10.0, 40.0)  # m, bumper gap at the start
    #: lead speed range [m/s]; None: the ego's start speed
    LEAD_SPEED: ClassVar[tuple[float, float] | None] = None
    #: (entry, exit) routes the option is triggered on
    ROUTES: ClassVar[tuple[tuple[str, str], ...]]
    #: feature index of δx_t (the progress term's distance)
    DX_TARGET: ClassVar[int]
    #: m, the least progress scale (a start at its way-point must not divide by 0)
    MIN_PROGRESS_SCALE: ClassVar[float] = 1.0

    goal_lane: LaneIndex
    goal_s: float
    time: float  # s, AbstractEnv's policy clock
    _options: dict[str, Any] | None = None
    start_distance: float  # δx_t at the start (the progress term's scale)

    @property
    def sets(self) -> OptionSets:
        return OPTIONS[self.NAME]

    def _build(self) -> None:
        rng = self.np_random
        kind = self.config["signal_plan"]
        cycle = town_model().plans[kind]["S"].cycle
        self.road = TownRoad(np_random=rng, signal_start=self._signal_start(cycle),
                             signal_plan=kind)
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
        """The lead placed at the start, at `s` on `route[leg]`: rule-abiding like all
        traffic (a lead that ignored priority at U would drive into the cars giving way
        there)."""
        self.road.add(GiveWayTraffic, route, s, speed, leg=leg, target_speed=speed)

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
        self.start_distance = max(float(self.features()[self.DX_TARGET]),
                                  self.MIN_PROGRESS_SCALE)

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
        _, lat, heading_error = lane_state(self.road.network.get_lane(lane_index), self.ego)
        return lat, heading_error, float(self.ego.speed)

    def goal_reached(self) -> bool:
        """The ego at or past the sub-goal on the goal lane, in the termination set or
        not (the program triggers what follows from here)."""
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
        return bool(self.goal_reached() and not self.ego.crashed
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
        return (super()._is_terminated() or self.goal_reached()
                or (self.sets.to_program is not None and self.program_takes_over()))

    def failed(self) -> bool:
        """Also a failed handover: the goal reached, or the ego handed back to the program,
        outside the termination set (what follows cannot take over from there), so it pays
        r_c as a collision does."""
        ended = self.goal_reached() or (self.sets.to_program is not None
                                         and self.program_takes_over())
        return super().failed() or (ended and not self.is_success())

    def reward_terms(self) -> dict[str, float]:
        """The paper's reward terms for the current state (sub-goal bonus included)."""
        raise NotImplementedError

    def _reward(self, action: Any) -> float:
        return float(sum(self.reward_terms().values()))

    def _info(self, obs: Any, action: Any = None) -> dict[str, Any]:
        info = super()._info(obs, action)
        info["rewards"] = self.reward_terms()
        info["handover_state"] = self.handover_state(self.goal_lane)
        info["to_program"] = self.handed_back()
        return info
