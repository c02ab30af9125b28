"""The program P on the town: the paper's Algorithm 1 over a mission's sub-tasks.

Each policy step the program (1) reads the spec's signals from the town's perception
(`TownPerception`: route-following lead, junction priority with red-light runners as
rivals, the target lane of a lane change), the one source the shield and the monitors
read too; (2) takes the triggered option's proposal (its trained agent), or holds the
ego itself where the proved core says so (`proofs/program_core.py`: waiting at a
junction's line for green and priority, a lane change waiting for clearance) or where
drive_straight hands the ego back (braking behind a lead or for a red:
`TownDriveStraight.program_takes_over`); (3) sends
`control = check_functional_safety(obs, proposed)`, the generated shield, unless the run
is unshielded; (4) steps the world, the spec's monitors watching what was sent. An option
ends at its sub-goal and the next sub-task is triggered where it ended
(`TownOptionEnv.continue_from`); the route ends at the last one's goal.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np
from highway_env.road.road import LaneIndex

from hprl.agents.control import EMERGENCY_STOP, Control
from hprl.agents.program.mission import JUNCTION_OPTIONS, LANE_CHANGES, Mission, tasks_of
from hprl.agents.program.recovery import needs_recovery, recovered, recovery_control
from hprl.agents.rewards import spec_const
from hprl.agents.town.learning import TOWN_OPTIONS
from hprl.agents.town.option_envs.base import TownOptionEnv
from hprl.agents.town.option_envs.drive_straight import TownDriveStraight
from hprl.agents.town.option_envs.lane_change import TownChangeLeftLane
from hprl.agents.town.passing import CHANGE_LENGTH, return_s
from hprl.agents.town.perception import TownPerception, route_lead_gap
from hprl.agents.town.routes import Route, RouteError
from hprl.agents.town.world import TownRoad
from hprl.ltl.spec import Spec
from hprl.monitors import SpecMonitor, Verdict
from hprl.shield import Shield

Policy = Callable[[TownOptionEnv, np.ndarray], np.ndarray]
#: s a mission may take before it counts as not completed, besides queues at lights
#: (ours: the longest route's driving time at its lanes' limits, 65 s for the 939 m from
#: NW.n to SE.s, plus two full reds and a held lane change)
MAX_TIME = 240.0
#: cycles of its light a queue on a signalised approach of the route adds to MAX_TIME
#: (ours: on the two-junction town at 40 cars the queue on S's east approach, green 15 s
#: of its 84 s cycle, held routes through it for up to 340 s)
QUEUE_CYCLES = 3
#: m past drive_straight's handover point within which the ego counts as at the line
AT_LINE_SLACK = 0.5
#: m/s under which the ego held behind a lead counts as blocked by it (ours)
BLOCKED_SPEED = 0.5
#: m of the target lane a lane change around a blocking lead needs ahead of the ego (ours:
#: about twice the longest the trained options took, 11.6 m over 39 such changes)
LANE_CHANGE_ROOM = 25.0
#: m of bumper gap to the lead a lane change around it begins with at least: the tightest
#: the lane-change options were trained to clear (passing seed 40015: stopped 6.0 m behind
#: the car, the DQN's change clipped its corner)
CLEAR_LEAD = TownChangeLeftLane.TIGHT_GAP[0]


def time_limit(road: TownRoad, route: Route) -> float:
    """The world time [s] a mission along `route` may take: MAX_TIME, and QUEUE_CYCLES of
    each light on the route (a fixed cap shorter than a queue's discharge fails routes
    that are moving with their queue)."""
    lights = (road.signals.light_for(lane) for lane in route)
    return MAX_TIME + sum(QUEUE_CYCLES * light.phase.cycle for light in lights
                          if light is not None)


@dataclass
class Outcome:
    """One mission's result and, when recorded, its trace (a row per policy step)."""

    success: bool = False
    collision: bool = False
    off_road: bool = False
    red_light_crossings: int = 0
    steps: int = 0
    time: float = 0.0  # s of world time
    distance: float = 0.0  # m driven
    tasks_done: int = 0
    end: str = "time limit"  # what ended it: goal, collision, off road, time limit
    #: s of CPU spent in the shield's step (watching, unshielded): its overhead
    shield_seconds: float = 0.0
    #: property -> policy steps the shield changed the control to keep it
    interventions: Counter[str] = field(default_factory=Counter)
    #: property -> policy steps its monitor reported `violated` on what was sent
    violations: Counter[str] = field(default_factory=Counter)
    #: property -> its monitor's verdict at the end (LTL3: violated, satisfied, pending)
    verdicts: dict[str, str] = field(default_factory=dict)
    #: options that began (their first control let through) outside their initiation
    #: set: the program triggers at the sub-goal without checking the set
    outside_initiation: int = 0
    trace: list[dict[str, Any]] = field(default_factory=list)

    @property
    def mean_speed(self) -> float:
        return self.distance / self.time if self.time else 0.0


def trigger(name: str, previous: TownOptionEnv, seed: int) -> tuple[TownOptionEnv, np.ndarray]:
    """The option `name` taking over `previous`'s world where it ended (the handover)."""
    env = TOWN_OPTIONS[name]()
    env.reset(seed=seed)
    obs = env.continue_from(previous)
    previous.close()
    return env, obs


def as_control(action: np.ndarray) -> Control:
    """An agent's `[throttle, steer]` as the spec's controls (no brake: Table 1)."""
    throttle, steer = (float(x) for x in np.asarray(action, dtype=np.float64).reshape(2))
    return Control(throttle=throttle, steer=steer)


@dataclass
class _Drive:
    """Where a mission stands: the option in force, its env, and the program's own state
    for it."""

    env: TownOptionEnv
    obs: np.ndarray
    tasks: tuple[str, ...]
    mode: int  # the core's junction state (APPROACH, WAIT, CROSS)
    k: int = 0  # the sub-task in force
    blocked: int = 0  # policy steps the ego has been held at rest behind a lead
    triggered: bool = False  # the lane change in force has been triggered
    planned: bool = True  # the lane change in force is the mission's (else an overtake)
    crossings: int = 0  # red lights crossed under the options already ended
    recovering: bool = False  # the program steers the ego back onto its lane
    begun: bool = False  # the option in force has had a control of its own let through
    outside: int = 0  # options begun outside their initiation set

    def task(self) -> str:
        return self.tasks[self.k]

    def changing(self) -> bool:
        """A triggered lane change is in force: perception reads its target lane."""
        return self.task() in LANE_CHANGES and self.triggered


class Program:
    """The program P: triggers the mission's options, holds where its core says, and
    sends every control through `shield` (None: unshielded, the shield only watches so
    the core still sees the monitors' state)."""

    def __init__(self, spec: Spec, core: ModuleType, watch: Shield,
                 policies: Mapping[str, Policy], shielded: bool = True,
                 record: bool = False) -> None:
        self.spec, self.core, self.watch = spec, core, watch
        self.policies, self.shielded, self.record = policies, shielded, record

    def run(self, env: TownOptionEnv, obs: np.ndarray, mission: Mission, seed: int,
            max_time: float | None = None,
            observe: Callable[[TownOptionEnv], object] | None = None) -> Outcome:
        """Drive `mission` from `env` (reset at the mission's start, its first option),
        for at most `max_time` s of world time (None: `time_limit`); `observe` sees the
        option env in force after each policy step (the world the next option takes over:
        `Film` renders it)."""
        if max_time is None:
            max_time = time_limit(env.road, mission.route)
        out, drive = Outcome(), _Drive(env, obs, mission.tasks, self.core.APPROACH)
        self.watch.reset()
        monitor = SpecMonitor(self.spec)
        perceive = TownPerception(env.road, env.ego)
        policy_hz = int(env.config["policy_frequency"])
        for step in range(int(max_time * policy_hz)):
            signals = perceive(drive.env.goal_lane if drive.changing() else None)
            seen = self._observed(signals)
            sent = self._send(seen, self._decide(drive, signals, seen, perceive), out)
            before = drive.env.ego.position.copy()
            drive.obs, _, _, _, info = drive.env.step(sent)
            if observe is not None:
                observe(drive.env)
            out.distance += float(np.linalg.norm(drive.env.ego.position - before))
            self._watched(out, monitor, {**seen, "throttle": sent.throttle,
                                         "brake": sent.brake, "steer": sent.steer})
            out.steps = step + 1
            if drive.env.ego.crashed or drive.env.is_off_road():
                out.collision, out.off_road = bool(drive.env.ego.crashed), drive.env.is_off_road()
                out.end = "collision" if out.collision else "off road"
                break
            out.success = self._hand_over(drive, info, seed)
            out.tasks_done = drive.k
            if out.success:
                out.end = "goal"
                break
        out.verdicts = {p: v.value for p, v in monitor.verdicts.items()}
        out.red_light_crossings = drive.crossings + int(drive.env.red_light_crossings)
        out.outside_initiation = drive.outside
        out.time = out.steps / policy_hz
        return out

    def _decide(self, drive: _Drive, signals: Mapping[str, Any], seen: Mapping[str, Any],
                perceive: TownPerception) -> Control:
        """Algorithm 1's proposal: the option's control, or the program's hold where the
        proved core says so (at a junction's line; a lane change not yet triggered) or
        where drive_straight hands the ego back."""
        name, core = drive.task(), self.core
        if name not in LANE_CHANGES:  # a lane change is off its lane by design
            lat, heading_error, speed = drive.env.handover_state(drive.env.ego.lane_index)
            drive.recovering = (not recovered(lat, heading_error) if drive.recovering
                                else needs_recovery(heading_error))
            if drive.recovering:
                return recovery_control(lat, heading_error, speed)
        proposal = as_control(self.policies[name](drive.env, drive.obs))
        st, o = self.watch.state, self.watch.observation(seen)
        c = self.watch.module.Control(proposal.throttle, proposal.brake, proposal.steer)
        if name in JUNCTION_OPTIONS:
            drive.mode = core.junction_step(drive.mode, self._at_line(drive.env), st, o, c)
            return EMERGENCY_STOP if core.holds(drive.mode) else self._begin(drive, proposal)
        if name in LANE_CHANGES and not drive.triggered:
            # clearance as the shield first reads it, a policy step on: the lane change
            # enters its observation only then, the ego possibly held at rest till then
            step = 1.0 / float(drive.env.config["policy_frequency"])
            prospective = self.watch.observation(self._observed(
                perceive(drive.env.goal_lane, after=step)))
            drive.triggered = bool(core.may_change_lane(drive.planned, drive.blocked, st,
                                                        prospective, c))
            return self._begin(drive, proposal) if drive.triggered else EMERGENCY_STOP
        if drive.env.sets.to_program is not None and drive.env.program_takes_over():
            drive.blocked = drive.blocked + 1 if self._blocked(signals) else 0
            return drive.env.program_control()  # drive_straight's hand-back: brake
        drive.blocked = 0
        return self._begin(drive, proposal)

    @staticmethod
    def _begin(drive: _Drive, proposal: Control) -> Control:
        """The option's own control let through; the first time, the option begins here,
        and a state outside its initiation set is counted (the program does not hold it
        to the set: `Outcome.outside_initiation`)."""
        if not drive.begun:
            drive.begun = True
            state = drive.env.handover_state(drive.env.ego.lane_index)
            drive.outside += not drive.env.sets.initiation.contains(*state)
        return proposal

    def _send(self, seen: Mapping[str, Any], proposed: Control, out: Outcome) -> Control:
        """`check_functional_safety(obs, proposed)` (unshielded: the proposal, the shield
        only moving its monitors); its CPU time counted as the shield's."""
        started = time.process_time()
        if self.shielded:
            decision = self.watch.step(seen, proposed)
            sent: Control = decision.control
            out.interventions.update(decision.interventions)
        else:
            sent = proposed
            self.watch.advance(seen, sent)
        out.shield_seconds += time.process_time() - started
        return sent

    def _watched(self, out: Outcome, monitor: SpecMonitor, row: dict[str, Any]) -> None:
        """The spec's monitors on what was sent (and the row kept, when recording)."""
        verdicts = monitor.step(row)
        out.violations.update(p for p, v in verdicts.items() if v is Verdict.VIOLATED)
        if self.record:
            out.trace.append(row)

    def _hand_over(self, drive: _Drive, info: Mapping[str, Any], seed: int) -> bool:
        """After a step: re-plan around a lead that has blocked the ego for t_eps, or, at
        the option's sub-goal, trigger the next sub-task where it ended; True once the
        last one's goal is reached."""
        around = (self._around(drive.env)
                  if drive.task() == "drive_straight" and drive.blocked >= self.core.T_EPS
                  else None)
        if around is not None:  # change lanes around the lead that blocks the ego
            drive.tasks = drive.tasks[:drive.k] + self._replan(drive.env, around)
            drive.planned = False
        elif not drive.env.goal_reached():
            return False
        else:
            drive.planned = True
        drive.k += 1
        if drive.k == len(drive.tasks):
            return True
        drive.crossings += int(info["red_light_crossings"])
        drive.env, drive.obs = trigger(drive.tasks[drive.k], drive.env, seed)
        drive.mode, drive.triggered, drive.begun = self.core.APPROACH, False, False
        drive.blocked = drive.blocked if not drive.planned else 0  # an overtake counts it
        return False

    def _observed(self, signals: Mapping[str, Any]) -> dict[str, Any]:
        """The spec's observations among the perceived signals (they also hold the
        controls the ego last executed)."""
        return {key: signals[key] for key in self.spec.observations}

    @staticmethod
    def _blocked(signals: Mapping[str, Any]) -> bool:
        """Held at rest behind a lead within SAFE_GAP_LON (what t_eps counts)."""
        return bool(float(signals["speed"]) < BLOCKED_SPEED
                    and float(signals["dist_lead"]) < spec_const("SAFE_GAP_LON"))

    @staticmethod
    def _around(env: TownOptionEnv) -> LaneIndex | None:
        """The neighbouring lane of the ego's road segment the route can go on from, to
        change into around a lead that blocks it, with `LANE_CHANGE_ROOM` of it left
        ahead of the ego, and on a passing lane that much past where the pass returns
        (None where there is none, or where the lead is closer than CLEAR_LEAD: the ego
        waits behind the lead; a lane change begun near the segment's end ran past it,
        off the road)."""
        road, ego = env.road, env.ego
        if route_lead_gap(road, ego) < CLEAR_LEAD:
            return None
        for edge in road.planner.graph[ego.lane_index]:
            if not edge.lane_change:
                continue
            target = road.network.get_lane(edge.to)
            start = float(target.local_coordinates(ego.position)[0])
            if edge.to in road.town.passing:
                start = return_s(road, ego, road.town.passing[edge.to]) + CHANGE_LENGTH
            if target.length - start < LANE_CHANGE_ROOM:
                continue
            try:
                road.planner.route(edge.to, ego.route_plan[-1])
            except RouteError:
                continue
            return edge.to
        return None

    @staticmethod
    def _replan(env: TownOptionEnv, lane: LaneIndex) -> tuple[str, ...]:
        """Re-route the ego through `lane` from where it is; the sub-tasks from here on
        (drive_straight, the lane change, ...)."""
        ego, planner = env.ego, env.road.planner
        route = ego.route_plan[:ego.leg + 1] + planner.route(lane, ego.route_plan[-1])
        ego.route_plan = route
        return tasks_of(env.road.town, route[ego.leg:])

    @staticmethod
    def _at_line(env: TownOptionEnv) -> bool:
        """The ego at its junction's stop line (drive_straight's handover point or past
        it), where the program may trigger the junction's manoeuvre."""
        if env.ego.lane_index in env.road.town.by_connector:
            return True
        return bool(env.ego.to_stop_line()
                    <= TownDriveStraight.HANDOVER_BEFORE + AT_LINE_SLACK)
