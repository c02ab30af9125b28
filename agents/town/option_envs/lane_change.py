"""The lane changes on the link's two-lane section, with traffic in the target lane."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from highway_env.road.road import LaneIndex

from hprl.agents.control import EMERGENCY_STOP, Control
from hprl.agents.rewards import lane_change_terms, spec_const
from hprl.agents.table1 import TABLE1
from hprl.agents.town.option_envs.base import TownOptionEnv
from hprl.agents.town.option_envs.drive_straight import LANE_CHANGE_AT
from hprl.agents.town.perception import clearance
from hprl.agents.town.routes import Route
from hprl.agents.town.traffic import GiveWayTraffic
from hprl.agents.world import wrap_angle

#: m ahead on the target lane centre of the way-point δx_t measures to (the paper's)
TARGET_AHEAD = 30.0


class _TownLaneChange(TownOptionEnv):
    """On the link's two-lane section behind a slow or stopped lead, into the neighbour
    lane, closing gently enough for drive_straight, with traffic in the target lane.

    Observation (the paper's yaw_ego, δ_yaw, δx_t, v_ego): world heading, heading minus
    the target lane's heading, distance to the way-point TARGET_AHEAD ahead on the target
    lane centre, speed. Sub-goal: in the target lane; r_ch applies while the ego is
    outside it, r_st while it is inside and still steering (paper eq 5).

    A lane change can only steer towards its target, so its yaw only grows: the gentlest
    change (constant minimum steer) needs ~15 m of travel to clear the lead, and a
    constant steer sharp enough for less arrives too steep for drive_straight. With
    probability TIGHT_PROBABILITY the lead is stopped TIGHT_GAP ahead (QUEUED_GAP with
    the ego queued at rest behind it; less by TIGHT_SLOPE per m of head start towards
    the target lane), which only a steer that starts sharp and eases off (feedback on
    the yaw) clears inside the termination set. Target-lane traffic is a pair of cars
    with a free gap of TARGET_GAP between them beside the ego, below and above the spec's
    C_EPS: while the target gap is below C_EPS the shield holds the ego at a stop
    (property 5, applied in the loop: the program's emergency stop through `Control`). A
    moving ego held behind a tight lead could not clear it after braking, so tight starts
    are either queued (the ego at rest behind the lead, any pair or none) or get a pair
    the ego fits beside (a gap of C_EPS plus a car length at least). Queued starts reach
    closer, to where the program's stops behind a stopped car reach (6.0 m in the
    campaign), though the program begins a change only from TIGHT_GAP[0]
    (`driver.CLEAR_LEAD`: from 6.03 m the DQN's change clipped the car, passing seed
    40015)."""

    LEAD_PROBABILITY = 1.0  # the reason to change lanes
    TIME_LIMIT = 50  # 10 s: 6 s to change lanes plus up to 4 s held by the shield
    DQN_BINS = (2, 3)
    LEAD_GAP = (15.0, 40.0)
    LEAD_SPEED = (0.0, 5.0)
    TIGHT_PROBABILITY = 0.9
    #: m, bumper gap to a stopped tight lead from a centred, aligned start, and its
    #: spread: moving, and queued at rest, from where the program's stops behind a
    #: stopped car reach (6.0 m in the campaign) to where moving starts begin (ours:
    #: from rest a constant steer clears 70-80% of the leads 6.5-7.0 m ahead, 40% of
    #: those 6.0-6.5 m ahead)
    TIGHT_GAP = (6.5, 7.0)
    QUEUED_GAP = (6.0, 6.5)
    #: m of tight gap less per m of head start towards the target lane (ours, simulated:
    #: the sharp-then-gentle change covers ~2.5 m of road per m of lateral distance)
    TIGHT_SLOPE = 2.5
    HEAD_START_PER_RAD = 8.0  # m of lateral head start per rad of heading towards the target
    #: a tight start with the ego queued at rest behind the lead (any target gap or none)
    QUEUED_PROBABILITY = 0.5
    PAIR_PROBABILITY = 0.8
    TARGET_GAP = (4.0, 20.0)  # m, free length between the pair (C_EPS = 9 m)
    #: a pair the ego fits beside: at the ego's speed within PAIR_SPEED_SPREAD (clipped to
    #: FIT_SPEED), the gap's centre FIT_CENTRE ahead of the ego's centre [m]
    PAIR_SPEED_SPREAD = 1.0
    FIT_SPEED = (3.0, 10.0)
    FIT_CENTRE = (0.0, 2.0)
    #: any other pair: at PASS_SPEED (a held ego is passed), its gap's centre anywhere
    #: beside the ego (in gap lengths)
    PASS_SPEED = (6.0, 10.0)
    BESIDE = (-0.5, 0.5)

    OBS_NAMES = ("yaw_ego", "d_yaw", "dx_target", "v_ego")
    #: The paper's tuple bounded to what a town lane change spans: yaw within ±0.7 rad,
    #: δx_t 30.0-30.35 m (bounds of ±π and 0-100 m left the sharp-to-gentle switch,
    #: ~0.12 rad, at 0.04 of the learner's input range)
    OBS_BOUNDS = ((-0.7, -0.7, TARGET_AHEAD - 0.1, 0.0), (0.7, 0.7, TARGET_AHEAD + 0.4, 15.0))
    ROUTES = (("S.w", "U.e"), ("S.s", "U.n"), ("S.n", "U.s"))
    DX_TARGET = 2
    #: m either side of drive_straight's handover (LANE_CHANGE_AT) a start is drawn
    START_SPREAD = 20.0
    FROM_LANE: ClassVar[int]
    TO_LANE: ClassVar[int]
    tight: bool  # this start's lead is a tight one
    queued: bool  # and the ego at rest behind it
    holds: int  # policy steps the shield held the ego

    def _lead_gap_range(self) -> tuple[float, float]:
        """Tight gaps shrink with the start's head start towards the target lane, so the
        lead is as hard to clear from every start state (a constant steer cannot suit
        them all)."""
        rng = self.np_random
        self.tight = bool(rng.random() < self.TIGHT_PROBABILITY)
        self.queued = self.tight and bool(rng.random() < self.QUEUED_PROBABILITY)
        if not self.tight:
            return self.LEAD_GAP
        lat, heading_error, _ = self.handover_state(self.ego.lane_index)
        side = 1.0 if self.TO_LANE > self.FROM_LANE else -1.0  # right is positive
        head_start = side * (lat + self.HEAD_START_PER_RAD * heading_error)
        shift = -self.TIGHT_SLOPE * head_start
        low, high = self.QUEUED_GAP if self.queued else self.TIGHT_GAP
        return low + shift, high + shift

    def _lead_speed(self, ego_speed: float) -> float:
        return 0.0 if self.tight else super()._lead_speed(ego_speed)

    def _build(self) -> None:
        self.tight = self.queued = False  # a start without a lead has neither
        super()._build()
        self.holds = 0
        rng = self.np_random
        if self.queued:  # stopped behind the lead: a hold costs no room
            self.ego.speed = 0.0
        if rng.random() >= self.PAIR_PROBABILITY:
            return
        fits = self.tight and not self.queued
        room = spec_const("C_EPS") + self.ego.LENGTH
        free = float(rng.uniform(room, self.TARGET_GAP[1]) if fits
                     else rng.uniform(*self.TARGET_GAP))
        target = self.road.network.get_lane(self.goal_lane)
        s_ego = float(target.local_coordinates(self.ego.position)[0])
        if fits:  # the ego's front half at the gap's centre, the pair its speed
            jitter = float(rng.uniform(-self.PAIR_SPEED_SPREAD, self.PAIR_SPEED_SPREAD))
            speed = float(np.clip(self.ego.speed + jitter, *self.FIT_SPEED))
            centre = s_ego + float(rng.uniform(*self.FIT_CENTRE))
        else:  # anywhere beside the gap, the pair at PASS_SPEED
            speed = float(rng.uniform(*self.PASS_SPEED))
            centre = s_ego + float(rng.uniform(*self.BESIDE)) * free
        length = self.ego.LENGTH
        route = self.road.planner.route(self.goal_lane, self.ego.route_plan[-1])
        for s in (centre - free / 2 - length / 2, centre + free / 2 + length / 2):
            if 0.0 <= s < target.length:
                self.road.add(GiveWayTraffic, route, s, speed, target_speed=speed)

    def changing_to(self) -> LaneIndex | None:
        return None if self.ego.lane_index == self.goal_lane else self.goal_lane

    def shield_holds(self) -> bool:
        """Property 5 in the loop: the target gap is below C_EPS before the ego is in."""
        if self.ego.lane_index == self.goal_lane:
            return False
        return clearance(self.road, self.ego, self.goal_lane) < spec_const("C_EPS")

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
        s = self.np_random.uniform(LANE_CHANGE_AT - self.START_SPREAD,
                                   LANE_CHANGE_AT + self.START_SPREAD)
        return changed, len(start) - 1, float(s)

    def _goal(self, route: Route, leg: int) -> tuple[LaneIndex, float]:
        """Anywhere in the lane the route changes into next."""
        change = next(i for i in range(leg, len(route) - 1)
                      if route[i + 1][:2] == route[i][:2])
        return route[change + 1], 0.0

    def features(self) -> np.ndarray:
        _, d_yaw, _ = self.handover_state(self.goal_lane)
        lane = self.road.network.get_lane(self.goal_lane)
        s = lane.local_coordinates(self.ego.position)[0]
        dx_t = float(np.linalg.norm(lane.position(s + TARGET_AHEAD, 0.0) - self.ego.position))
        return np.array([wrap_angle(self.ego.heading), d_yaw, dx_t, self.ego.speed])

    def reward_terms(self) -> dict[str, float]:
        _, d_yaw, _, _ = self.features()
        return lane_change_terms(self.ego.lane_index == self.goal_lane,
                                 self.ego.control.steer, d_yaw, self.failed(),
                                 self.is_success())


class TownChangeLeftLane(_TownLaneChange):
    """Lane 1 into lane 0 (left); Table 1 steers it only left."""

    NAME = "change_left_lane"
    THROTTLE, STEER = TABLE1[NAME].throttle, TABLE1[NAME].steer
    FROM_LANE, TO_LANE = 1, 0


class TownChangeRightLane(_TownLaneChange):
    """Lane 0 into lane 1 (right); Table 1 steers it only right."""

    NAME = "change_right_lane"
    THROTTLE, STEER = TABLE1[NAME].throttle, TABLE1[NAME].steer
    FROM_LANE, TO_LANE = 0, 1
