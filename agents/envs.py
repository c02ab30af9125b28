"""The five manoeuvre environments of the paper (Section 4.1), on highway-env roads.

Each env observes exactly the paper's tuple for its manoeuvre (computed with numpy, not
highway-env's pandas `KinematicObservation`), accepts a `[throttle, steer]` action inside the
manoeuvre's Table 1 range (or a full `Control`, for a shield), and pays the paper's reward
terms (eqs 3–5). Episodes end on the sub-goal (success), a collision or leaving the road; the
time limit is the gymnasium `TimeLimit` added by registration. Scenes are sparse (3–4 other
actors) so a step costs a few milliseconds (see benchmarks/bench_observation.py).

Reward constants (in `rewards.py`): the paper names C1, C2, C3, β and r_sub_goal but gives no
values; the values are ours. r_c = −C1 is paid on a collision and also on leaving the road
(ours: in CARLA the kerb is a collision; without it the turn agents learn to end episodes by
driving off).
β is the paper's (−1 below the target speed, +1 above, i.e. −|Δv|). The paper's unit
weights are kept; distances and speed errors are divided by a fixed scale
(ours) so that no term dwarfs the others and per-step rewards stay within a few units.
"""

from __future__ import annotations

from typing import Any, ClassVar, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import DiscretizeAction, RescaleAction, RescaleObservation
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.envs.common.action import ActionType
from highway_env.envs.common.observation import ObservationType, observation_factory
from highway_env.envs.intersection_env import IntersectionEnv
from highway_env.road.lane import AbstractLane
from highway_env.road.road import LaneIndex, Road, RoadNetwork
from highway_env.vehicle.kinematics import Vehicle

from hprl.agents.catalog import agent_problem
from hprl.agents.control import Control
from hprl.agents.rewards import lane_change_terms, straight_terms, turn_terms
from hprl.agents.world import (
    EgoVehicle,
    Phase,
    SignalController,
    StopLine,
    Traffic,
    TrafficLight,
    lane_gap,
    wrap_angle,
)

LANE_WIDTH = AbstractLane.DEFAULT_WIDTH
CAP = 200.0  # m, "nothing there" for distance signals
CAP_BEHIND = 5.0  # m past a stop line within which the ego still counts as on its lane



class ControlAction(ActionType):
    """`[throttle, steer]` within the manoeuvre's restricted range; brake is the shield's."""

    def __init__(self, env: ManoeuvreEnv, **kwargs: Any) -> None:
        super().__init__(env)
        self.low = np.array([env.THROTTLE[0], env.STEER[0]], dtype=np.float32)
        self.high = np.array([env.THROTTLE[1], env.STEER[1]], dtype=np.float32)

    def space(self) -> spaces.Box:
        return spaces.Box(self.low, self.high, dtype=np.float32)

    @property
    def vehicle_class(self) -> type[EgoVehicle]:
        return EgoVehicle

    def act(self, action: np.ndarray | Control) -> None:
        """Hold the command on the ego; a `Control` passes unrestricted (shield override)."""
        if not isinstance(action, Control):
            throttle, steer = np.clip(np.asarray(action, dtype=np.float64), self.low, self.high)
            action = Control(throttle=float(throttle), steer=float(steer))
        cast(EgoVehicle, self.controlled_vehicle).control = action


class PaperObservation(ObservationType):
    """The paper's per-manoeuvre feature tuple, computed directly with numpy."""

    def __init__(self, env: ManoeuvreEnv, **kwargs: Any) -> None:
        super().__init__(env)
        self.manoeuvre_env = env

    def space(self) -> spaces.Box:
        low, high = self.manoeuvre_env.OBS_BOUNDS
        return spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)

    def observe(self) -> np.ndarray:
        low, high = self.manoeuvre_env.OBS_BOUNDS
        obs: np.ndarray = np.clip(self.manoeuvre_env.features(), low, high).astype(np.float32)
        return obs


class ManoeuvreEnv(AbstractEnv):
    """Common scene plumbing: ego, lights, red-light bookkeeping, termination and info."""

    THROTTLE: ClassVar[tuple[float, float]]
    STEER: ClassVar[tuple[float, float]]
    OBS_NAMES: ClassVar[tuple[str, ...]]
    OBS_BOUNDS: ClassVar[tuple[tuple[float, ...], tuple[float, ...]]]
    #: Lane the manoeuvre moves the ego into (lane changes only), for `Perception`.
    target_lane: LaneIndex | None = None

    road: Road
    signals: SignalController
    ego: EgoVehicle

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        config: dict[str, Any] = super().default_config()
        config.update({
            "observation": {"type": "Paper"},
            "simulation_frequency": 15,
            "policy_frequency": 5,
            "show_trajectories": False,
        })
        return config

    def define_spaces(self) -> None:
        obs_config = self.config["observation"]
        self.observation_type = (PaperObservation(self) if obs_config["type"] == "Paper"
                                 else observation_factory(self, obs_config))
        self.action_type = ControlAction(self)
        self.observation_space = self.observation_type.space()
        self.action_space = self.action_type.space()

    def _reset(self) -> None:
        self.red_light_crossings = 0
        #: id(vehicle) -> sim time it first entered the junction (turn scenes), for priority.
        self.junction_entry: dict[int, float] = {}
        self._build()

    def on_junction_route(self, vehicle: Vehicle) -> bool:
        """Whether `vehicle` is on a lane into or through a junction (none by default)."""
        return False

    def in_junction_box(self, vehicle: Vehicle) -> bool:
        """Whether `vehicle` is inside a junction (none by default)."""
        return False

    def _build(self) -> None:
        """Create `self.road`, `self.signals` and the ego; subclasses place the actors."""
        raise NotImplementedError

    def _add_ego(self, lane_index: LaneIndex, s: float, speed: float, lateral: float = 0.0,
                 heading_error: float = 0.0) -> EgoVehicle:
        lane = self.road.network.get_lane(lane_index)
        ego = EgoVehicle(self.road, lane.position(s, lateral),
                         float(lane.heading_at(s)) + heading_error, speed)
        self.road.vehicles.append(ego)
        self.vehicle = self.ego = ego
        return ego

    def _add_traffic(self, lane_index: LaneIndex, s: float, speed: float,
                     cls: type[Traffic] = Traffic, destination: str | None = None) -> Traffic:
        lane = self.road.network.get_lane(lane_index)
        car = cls(self.road, lane.position(s, 0.0), float(lane.heading_at(s)), speed,
                  target_speed=speed)
        if destination is not None:
            car.plan_route_to(destination)
        self.road.vehicles.append(car)
        return car

    def place(self, vehicle: Vehicle, lane_index: LaneIndex, s: float, lat: float = 0.0,
              heading_error: float = 0.0, speed: float | None = None) -> None:
        """Put `vehicle` at lane coordinates (s, lat) with a heading error: hand-built states."""
        lane = self.road.network.get_lane(lane_index)
        vehicle.position = np.array(lane.position(s, lat), dtype=float)
        vehicle.heading = float(lane.heading_at(s)) + heading_error
        vehicle.lane_index, vehicle.lane = lane_index, lane
        if speed is not None:
            vehicle.speed = speed

    def _simulate(self, action: np.ndarray | Control | None = None) -> None:
        """Run the sim frames of one policy step, advancing lights and counting red crossings."""
        if action is not None:
            self.action_type.act(action)
        dt = 1.0 / self.config["simulation_frequency"]
        for _ in range(int(self.config["simulation_frequency"] // self.config["policy_frequency"])):
            before = self._stop_line_progress()
            self.road.act()
            self.road.step(dt)
            self.steps += 1
            after = self._stop_line_progress()
            for light, s0, s1 in zip(self.signals.lights, before, after, strict=True):
                if s0 < 0.0 <= s1 and light.state(self.signals.time) == "red":
                    self.red_light_crossings += 1
            self.signals.update(dt)
            for vehicle in self.road.vehicles:
                if self.in_junction_box(vehicle):
                    self.junction_entry.setdefault(id(vehicle), self.signals.time)

    def _stop_line_progress(self) -> list[float]:
        """Ego front bumper minus stop line, per light, along the light's lane [m]."""
        progress = []
        for light in self.signals.lights:
            lane = self.road.network.get_lane(light.lane_index)
            s, lat = lane.local_coordinates(self.ego.position)
            aligned = abs(wrap_angle(self.ego.heading - float(lane.heading_at(s)))) < np.pi / 2
            inside = abs(lat) <= LANE_WIDTH / 2 and aligned and s <= lane.length + CAP_BEHIND
            progress.append(s + self.ego.LENGTH / 2 - light.stop_s(self.road) if inside else -CAP)
        return progress

    def distance_to_stop_line(self) -> float:
        """Ego front bumper to the stop line of the light ahead on its lane [m], else CAP."""
        light = self.signals.light_for(self.ego.lane_index)
        if light is None:
            return CAP
        gap = -self._stop_line_progress()[self.signals.lights.index(light)]
        return gap if gap >= 0.0 else CAP

    def features(self) -> np.ndarray:
        """The paper's observation tuple (unclipped, physical units)."""
        raise NotImplementedError

    def reward_terms(self) -> dict[str, float]:
        """The paper's reward terms for the current state (sub-goal bonus included)."""
        raise NotImplementedError

    def is_success(self) -> bool:
        raise NotImplementedError

    def is_off_road(self) -> bool:
        raise NotImplementedError

    def failed(self) -> bool:
        """Collision or off the road: both pay r_c (in CARLA, leaving the road hits the kerb)."""
        return bool(self.ego.crashed or self.is_off_road())

    def _reward(self, action: Any) -> float:
        return float(sum(self.reward_terms().values()))

    def _is_terminated(self) -> bool:
        return bool(self.ego.crashed or self.is_success() or self.is_off_road())

    def _is_truncated(self) -> bool:
        return False  # the registered gymnasium TimeLimit truncates

    def _info(self, obs: Any, action: Any = None) -> dict[str, Any]:
        return {
            "success": self.is_success(),
            "crashed": bool(self.ego.crashed),
            "off_road": self.is_off_road(),
            "speed": float(self.ego.speed),
            "light": self.signals.state_for(self.ego.lane_index),
            "dist_stop_line": self.distance_to_stop_line(),
            "red_light_crossings": self.red_light_crossings,
            "rewards": self.reward_terms(),
        }

    def lead_gap(self) -> float:
        """Bumper gap to the vehicle or obstacle ahead in the ego lane (stop lines excluded)."""
        lane = self.road.network.get_lane(self.ego.lane_index)
        s_ego = lane.local_coordinates(self.ego.position)[0]
        gaps = [lane_gap(self.ego, o, lane) for o in self.road.vehicles + self.road.objects
                if o is not self.ego and not isinstance(o, StopLine)
                and lane.on_lane(o.position, margin=0.5)
                and lane.local_coordinates(o.position)[0] > s_ego]
        return float(min(gaps, default=CAP))

    def nearest_object(self) -> float:
        """Centre distance minus a car length to the nearest other vehicle or object [m]."""
        dists = [np.linalg.norm(o.position - self.ego.position) - self.ego.LENGTH
                 for o in self.road.vehicles + self.road.objects
                 if o is not self.ego and not isinstance(o, StopLine)]
        return float(max(min(dists, default=CAP), 0.0))


class _StraightRoadEnv(ManoeuvreEnv):
    """Two-lane straight road (lane 0 is the left lane, +y is to the right), no lights."""

    N_LANES = 2

    def _make_straight_road(self) -> None:
        net = RoadNetwork.straight_road_network(lanes=self.N_LANES, length=500.0, speed_limit=15.0)
        self.road = Road(network=net, np_random=self.np_random)
        self.signals = SignalController(self.road, [])

    def is_off_road(self) -> bool:
        lat = self.road.network.get_lane(("0", "1", 0)).local_coordinates(self.ego.position)[1]
        return bool(not -LANE_WIDTH / 2 <= lat <= (self.N_LANES - 0.5) * LANE_WIDTH)


class DriveStraightEnv(_StraightRoadEnv):
    """Track speed, keep lane, keep a safe gap (paper eq 3).

    Observation (δx_t, δx_c, v_ego, δx_lon): distance to the target way-point, signed offset
    from the lane centre, speed, bumper gap to the lead (capped at 200 m). Action: Table 1,
    throttle 0.2–1, steer ±0.1. Sub-goal: reach the way-point 120 m ahead within 1 m of the
    lane centre (passing it off-centre ends the episode as a failure).
    """

    THROTTLE = (0.2, 1.0)
    STEER = (-0.1, 0.1)
    OBS_NAMES = ("dx_target", "dx_centre", "v_ego", "dx_lead")
    OBS_BOUNDS = ((0.0, -5.0, 0.0, 0.0), (200.0, 5.0, 25.0, CAP))
    ROUTE_LENGTH = 120.0

    def _build(self) -> None:
        self._make_straight_road()
        rng = self.np_random
        lane_id = int(rng.integers(self.N_LANES))
        lane_index = ("0", "1", lane_id)
        s0 = 30.0
        self._add_ego(lane_index, s0, rng.uniform(6.0, 12.0), rng.uniform(-0.5, 0.5),
                      rng.uniform(-0.03, 0.03))
        self.lane_index = lane_index
        self.target = self.road.network.get_lane(lane_index).position(s0 + self.ROUTE_LENGTH, 0)
        self.start_distance = self.ROUTE_LENGTH
        self._add_traffic(lane_index, s0 + rng.uniform(25.0, 45.0), rng.uniform(8.0, 12.0))
        other = ("0", "1", 1 - lane_id)
        self._add_traffic(other, rng.uniform(0.0, 80.0), rng.uniform(8.0, 12.0))

    def _lane_coordinates(self) -> tuple[float, float]:
        s, lat = self.road.network.get_lane(self.lane_index).local_coordinates(self.ego.position)
        return float(s), float(lat)

    def features(self) -> np.ndarray:
        _, lat = self._lane_coordinates()
        dx_t = float(np.linalg.norm(self.target - self.ego.position))
        return np.array([dx_t, lat, self.ego.speed, self.lead_gap()])

    def _reached(self) -> bool:
        return self._lane_coordinates()[0] >= 30.0 + self.ROUTE_LENGTH

    def is_success(self) -> bool:
        return bool(self._reached() and abs(self._lane_coordinates()[1]) < 1.0
                    and not self.ego.crashed)

    def _is_terminated(self) -> bool:
        return super()._is_terminated() or self._reached()

    def reward_terms(self) -> dict[str, float]:
        dx_t, lat, v, gap = self.features()
        return straight_terms(lat, v, gap, dx_t, self.start_distance, self.failed(),
                              self.is_success())


class _TurnEnv(ManoeuvreEnv):
    """Protected turn at highway-env's 4-way intersection, from the south approach "o0".

    Observation (δx_c, δx_t, δx_n, v_ego, δ_angle): signed offset from the route lane centre,
    distance to the target way-point 5 m into the exit lane, distance to the nearest object,
    speed, and heading minus the route lane's heading at the ego (the CARLA way-point yaw).
    The ego starts 3 m before the junction with a green light; the crossing and oncoming
    approaches are red, so their IDM cars queue at the stop lines (yielding in unprotected
    turns is the program's job, property 4). Sub-goal: 2 m into the exit lane, within 1 m of
    its centre and 0.4 rad of its heading.
    """

    THROTTLE = (0.3, 0.6)
    OBS_NAMES = ("dx_centre", "dx_target", "dx_nearest", "v_ego", "d_angle")
    OBS_BOUNDS = ((-5.0, 0.0, 0.0, 0.0, -np.pi), (5.0, 100.0, 50.0, 25.0, np.pi))
    EXIT: ClassVar[str]  # exit node: "1" = left of o0, "3" = right
    PHASE = Phase(green=15.0, yellow=3.0, red=20.0)
    START_BEFORE = 3.5  # m from the ego centre to the junction entry at reset

    def _build(self) -> None:
        IntersectionEnv._make_road(cast(IntersectionEnv, self))
        # Our lights regulate the junction; RegulatedRoad's yield predictions cost >50% of a step.
        self.road = Road(network=self.road.network, np_random=self.np_random)
        rng = self.np_random
        approaches = [("o" + k, "ir" + k, 0) for k in "0123"]
        red_offset = self.PHASE.green + self.PHASE.yellow
        ego_offset = red_offset if (self._options or {}).get("ego_light") == "red" else 0.0
        self.signals = SignalController(self.road, [
            TrafficLight(lane, self.PHASE, ego_offset if lane[0] == "o0" else red_offset)
            for lane in approaches])
        self.route = [("o0", "ir0", 0), ("ir0", "il" + self.EXIT, 0),
                      ("il" + self.EXIT, "o" + self.EXIT, 0)]
        approach = self.road.network.get_lane(self.route[0])
        self._add_ego(self.route[0], approach.length - self.START_BEFORE, rng.uniform(5.0, 8.0),
                      rng.uniform(-0.3, 0.3), rng.uniform(-0.03, 0.03))
        exit_lane = self.road.network.get_lane(self.route[2])
        self.target = exit_lane.position(5.0, 0.0)
        self.start_distance = float(np.linalg.norm(self.target - self.ego.position))
        cross = "1" if rng.random() < 0.5 else "3"
        self._add_traffic(("o" + cross, "ir" + cross, 0), rng.uniform(40.0, 70.0),
                          rng.uniform(6.0, 9.0), destination="o" + str((int(cross) + 2) % 4))
        self._add_traffic(("o2", "ir2", 0), rng.uniform(40.0, 70.0), rng.uniform(6.0, 9.0),
                          destination="o0")
        self._add_traffic(self.route[2], rng.uniform(15.0, 30.0), rng.uniform(8.0, 10.0),
                          destination="o" + self.EXIT)

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """`options={"ego_light": "red"}` starts the ego in front of a red light (tests)."""
        self._options = options
        return cast(tuple[np.ndarray, dict[str, Any]], super().reset(seed=seed, options=options))

    def _route_coordinates(self) -> tuple[int, float, float, float]:
        """(route leg, s, lateral offset, heading error) of the ego on its route lane."""
        pos = self.ego.position
        lanes = [self.road.network.get_lane(index) for index in self.route]
        leg = 1
        s, lat = lanes[1].local_coordinates(pos)
        if s > lanes[1].length:
            leg = 2
        elif s < 0:
            leg = 0
        if leg != 1:
            s, lat = lanes[leg].local_coordinates(pos)
        heading_error = wrap_angle(self.ego.heading - float(lanes[leg].heading_at(s)))
        return leg, float(s), float(lat), heading_error

    def features(self) -> np.ndarray:
        _, _, lat, d_angle = self._route_coordinates()
        dx_t = float(np.linalg.norm(self.target - self.ego.position))
        return np.array([lat, dx_t, self.nearest_object(), self.ego.speed, d_angle])

    def is_success(self) -> bool:
        leg, s, lat, d_angle = self._route_coordinates()
        return bool(leg == 2 and s >= 2.0 and abs(lat) < 1.0 and abs(d_angle) < 0.4
                    and not self.ego.crashed)

    def is_off_road(self) -> bool:
        return bool(abs(self._route_coordinates()[2]) > LANE_WIDTH)

    def on_junction_route(self, vehicle: Vehicle) -> bool:
        _from, _to, _ = vehicle.lane_index
        return bool(_to.startswith("ir") or _from.startswith("ir"))

    def in_junction_box(self, vehicle: Vehicle) -> bool:
        return bool(vehicle.lane_index[0].startswith("ir"))

    def reward_terms(self) -> dict[str, float]:
        lat, dx_t, dx_n, _, d_angle = self.features()
        return turn_terms(lat, dx_t, dx_n, d_angle, self.start_distance, self.failed(),
                          self.is_success())


class LeftTurnEnv(_TurnEnv):
    """Left turn o0 → o1 (paper eq 4); steer only left, −0.5…−0.2 (Table 1)."""

    STEER = (-0.5, -0.2)
    EXIT = "1"
    # Its 13 m arc needs less steer than the 0.2 floor allows from 3.5 m out (the car cuts
    # inside even at minimum steer), so the program hands over 1.5 m later.
    START_BEFORE = 2.0


class RightTurnEnv(_TurnEnv):
    """Right turn o0 → o3 (paper eq 4); steer only right, 0.2…0.5 (Table 1)."""

    STEER = (0.2, 0.5)
    EXIT = "3"


class _LaneChangeEnv(_StraightRoadEnv):
    """Change into the adjacent lane past a slow lead (paper eq 5).

    Observation (yaw_ego, δ_yaw, δx_t, v_ego): world heading, heading minus the target lane's
    heading, distance to the way-point 30 m ahead on the target lane centre, speed. Action:
    Table 1, throttle 0.4–0.5, steer 0.1–0.3 toward the change. Sub-goal: centre within 1 m
    of the target lane centre (the straight agent then straightens up). r_ch applies while
    the ego is outside the target lane, r_st while it is inside and still steering.
    """

    THROTTLE = (0.4, 0.5)
    OBS_NAMES = ("yaw_ego", "d_yaw", "dx_target", "v_ego")
    OBS_BOUNDS = ((-np.pi, -np.pi, 0.0, 0.0), (np.pi, np.pi, 100.0, 25.0))
    FROM_LANE: ClassVar[int]
    TO_LANE: ClassVar[int]

    def _build(self) -> None:
        self._make_straight_road()
        rng = self.np_random
        s0 = 30.0
        ego_lane = ("0", "1", self.FROM_LANE)
        self.target_lane = ("0", "1", self.TO_LANE)
        self._add_ego(ego_lane, s0, rng.uniform(7.0, 10.0), rng.uniform(-0.3, 0.3),
                      rng.uniform(-0.02, 0.02))
        self.target = self.road.network.get_lane(self.target_lane).position(s0 + 30.0, 0.0)
        self._add_traffic(ego_lane, s0 + rng.uniform(30.0, 50.0), rng.uniform(4.0, 6.0))
        if rng.random() < 0.5:
            s, speed = s0 + rng.uniform(40.0, 70.0), rng.uniform(8.0, 10.0)
        else:
            s, speed = s0 - rng.uniform(25.0, 40.0), rng.uniform(6.0, 8.0)
        self._add_traffic(self.target_lane, s, speed)

    def _target_coordinates(self) -> tuple[float, float]:
        lane = self.road.network.get_lane(cast(LaneIndex, self.target_lane))
        s, lat = lane.local_coordinates(self.ego.position)
        return float(s), float(lat)

    def features(self) -> np.ndarray:
        lane = self.road.network.get_lane(cast(LaneIndex, self.target_lane))
        s, _ = self._target_coordinates()
        d_yaw = wrap_angle(self.ego.heading - float(lane.heading_at(s)))
        dx_t = float(np.linalg.norm(self.target - self.ego.position))
        return np.array([wrap_angle(self.ego.heading), d_yaw, dx_t, self.ego.speed])

    def is_success(self) -> bool:
        return abs(self._target_coordinates()[1]) < 1.0 and not self.ego.crashed

    def reward_terms(self) -> dict[str, float]:
        _, d_yaw, _, _ = self.features()
        in_lane = abs(self._target_coordinates()[1]) < LANE_WIDTH / 2
        return lane_change_terms(in_lane, self.ego.control.steer, d_yaw, self.failed(),
                                 self.is_success())


class ChangeLeftLaneEnv(_LaneChangeEnv):
    """Lane 1 → lane 0 (left); steer −0.3…−0.1 (Table 1)."""

    STEER = (-0.3, -0.1)
    FROM_LANE, TO_LANE = 1, 0


class ChangeRightLaneEnv(_LaneChangeEnv):
    """Lane 0 → lane 1 (right); steer 0.1…0.3 (Table 1)."""

    STEER = (0.1, 0.3)
    FROM_LANE, TO_LANE = 0, 1


#: name -> (env class, time limit in policy steps at 5 Hz, DQN bins (throttle, steer)).
SPECS: dict[str, tuple[type[ManoeuvreEnv], int, tuple[int, int]]] = {
    "drive_straight": (DriveStraightEnv, 150, (4, 5)),
    "left_turn": (LeftTurnEnv, 40, (3, 6)),
    "right_turn": (RightTurnEnv, 40, (3, 6)),
    "change_left_lane": (ChangeLeftLaneEnv, 30, (2, 3)),
    "change_right_lane": (ChangeRightLaneEnv, 30, (2, 3)),
}


def env_id(name: str) -> str:
    """Gymnasium id of a manoeuvre, e.g. "hprl/drive_straight-v0"."""
    check_name(name)
    return f"hprl/{name}-v0"


def check_name(name: str, scene: str = "scenes") -> None:
    """A ValueError unless `name` is an agent of `scene` (`catalog.agent_problem`)."""
    if problem := agent_problem(name, scene):
        raise ValueError(problem)


for _name, (_cls, _steps, _) in SPECS.items():
    if f"hprl/{_name}-v0" not in gym.registry:
        gym.register(f"hprl/{_name}-v0", entry_point=_cls, max_episode_steps=_steps)


class GridAction(DiscretizeAction):
    """`DiscretizeAction` on an evenly spaced grid that includes the range ends (Table 1's
    ends are actions), instead of bin centres, which never reach them."""

    def __init__(self, env: gym.Env[Any, Any], bins: tuple[int, ...]) -> None:
        super().__init__(env, bins)
        self.bin_centers = [np.linspace(lo, hi, n)
                            for lo, hi, n in zip(self.low, self.high, self.bins, strict=True)]


def learner_view(env: gym.Env[Any, Any], algo: str, bins: tuple[int, int],
                 grid: type[DiscretizeAction] = DiscretizeAction) -> gym.Env[Any, Any]:
    """The learner's wrappers: observation rescaled to [-1, 1], then the action either
    discretised (`algo="dqn"`, with `grid`) or rescaled to [-1, 1]² (`algo="ddpg"`)."""
    if algo not in ("dqn", "ddpg"):
        raise ValueError(f"unknown algo {algo!r}; expected 'dqn' or 'ddpg'")
    unit = np.ones(env.observation_space.shape or (), dtype=np.float32)
    env = RescaleObservation(env, -unit, unit)
    if algo == "dqn":
        return grid(env, bins=bins)
    return RescaleAction(env, -np.ones(2, np.float32), np.ones(2, np.float32))


def make_env(name: str, algo: str | None = None,
             config: dict[str, Any] | None = None) -> gym.Env[Any, Any]:
    """Build a manoeuvre env; with `algo`, add the learner's wrappers.

    `algo="dqn"` discretises the Table 1 range into a grid of bin centres
    (`DiscretizeAction`, as the shipped models were trained), `algo="ddpg"` exposes it as
    [-1, 1]² (`RescaleAction`); both rescale the bounded paper observation to [-1, 1]
    (`RescaleObservation`). `algo=None` leaves the raw env (physical units,
    `[throttle, steer]` actions) for tests, benchmarks and the program.
    """
    env = gym.make(env_id(name), config=config or {})
    if algo is None:
        return env
    return learner_view(env, algo, SPECS[name][2])
