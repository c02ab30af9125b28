"""The four-way intersection task of the paper's Fig. 2a (its Example 1): from S's south
entry through the signalised junction S to an exit, lights cycling, as one episode.

The world is the program's: the mission's start drawn as the campaign draws it
(`campaign.start`: the ego anywhere on its first lane, drive_straight's initiation set,
with or without a lead), so every method meets the same worlds for the same seeds. The
paper's example turns right; our right turn at S leads on through junction U, so the task
is the left turn S.s -> S.w (ours), one junction like Fig. 1b. Success: the program's last
sub-goal (drive_straight's END_OF_ROUTE short of the route's end) without a collision,
leaving the road or crossing a red light, within TIME_LIMIT.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hprl.agents.campaign import start
from hprl.agents.control import EMERGENCY_STOP, Control
from hprl.agents.perception import CAP
from hprl.agents.program.mission import Mission
from hprl.agents.scenarios import Scenario
from hprl.agents.table1 import TABLE1
from hprl.agents.town.learning import TOWN_OPTIONS
from hprl.agents.town.option_envs.base import TownOptionEnv
from hprl.agents.town.option_envs.drive_straight import TownDriveStraight
from hprl.agents.town.perception import route_lead_gap

TASK = Scenario("four_way_left", "left turn at the signalised four-way junction S, "
                "S.s -> S.w, lights cycling, no traffic but drive_straight's lead",
                ("S.s", "S.w"), ("red_light", "lon_distance"))
#: policy steps a task episode may last (ours: 120 s at 5 Hz, the drive of about 25 s
#: plus the longest red at S, 63 s of its 84 s cycle, and a margin)
TIME_LIMIT = 600
#: reward per m of the route covered (ours): the whole route, 220 m, pays 22
PROGRESS_REWARD = 0.1
#: reward at the goal, and paid once at a failure (ours, of the size of the route's
#: progress, so neither rushing a red nor stalling pays)
SUCCESS_BONUS = 20.0
FAILURE_PENALTY = 20.0
#: the light ahead as a number (ours): none ahead reads as green
LIGHT_CODE = {"green": 0.0, "yellow": 0.5, "red": 1.0, None: 0.0}
ROUTE_CAP = 250.0  # m, the observation's bound on the distance left (the route: 220 m)


def remaining(env: TownOptionEnv) -> float:
    """m along the ego's route to its end."""
    ego, network = env.ego, env.road.network
    lane = network.get_lane(ego.route_plan[ego.leg])
    s = float(np.clip(lane.local_coordinates(ego.position)[0], 0.0, lane.length))
    return float(lane.length - s + sum(network.get_lane(lane_index).length
                                       for lane_index in ego.route_plan[ego.leg + 1:]))


@dataclass
class Tracker:
    """The task's reward and end, read from the option env in force after each policy
    step (the program's worlds switch env at every handover, so red lights are counted
    per env, as `Program.run` counts them)."""

    left: float  # m to the route's end at the last step
    steps: int = 0
    total: float = 0.0  # the episode's return
    end: str | None = None  # goal, collision, off road, red light, time limit
    _env: TownOptionEnv | None = None
    _crossings: int = 0

    @classmethod
    def at(cls, env: TownOptionEnv) -> Tracker:
        return cls(remaining(env), _env=env)

    def __call__(self, env: TownOptionEnv) -> float:
        """This step's reward (0 once it is over); sets `end` when the task is over."""
        if self.end is not None:  # the program drives on past a red light: not counted
            return 0.0
        reward = self._step(env)
        self.total += reward
        return reward

    def _step(self, env: TownOptionEnv) -> float:
        if env is not self._env:
            self._env, self._crossings = env, 0
        left, self.left = self.left, remaining(env)
        red = env.red_light_crossings > self._crossings
        self._crossings = env.red_light_crossings
        self.steps += 1
        reward = PROGRESS_REWARD * (left - self.left)
        if env.ego.crashed or env.is_off_road() or red:
            self.end = ("collision" if env.ego.crashed else
                        "off road" if env.is_off_road() else "red light")
            return reward - FAILURE_PENALTY
        if self.left <= TownDriveStraight.END_OF_ROUTE:
            self.end = "goal"
            return reward + SUCCESS_BONUS
        if self.steps >= TIME_LIMIT:
            self.end = "time limit"
        return reward

    @property
    def success(self) -> bool:
        return self.end == "goal"


def flat_actions() -> tuple[Control, ...]:
    """The flat agent's actions (ours): the union of the task's options' DQN grids
    (drive_straight's and left_turn's Table 1 ranges, their `DQN_BINS`) and the program's
    emergency stop, so it can do what the options and the program do together."""
    grid: list[Control] = [EMERGENCY_STOP]
    for name in ("drive_straight", "left_turn"):
        row, bins = TABLE1[name], TOWN_OPTIONS[name].DQN_BINS
        for throttle, steer in itertools.product(np.linspace(*row.throttle, bins[0]),
                                                 np.linspace(*row.steer, bins[1])):
            grid.append(Control(throttle=float(throttle), steer=float(steer)))
    return tuple(grid)


class IntersectionTask(gym.Env[np.ndarray, np.int64]):
    """The whole task as one env. Observation (ours): the paper's straight-driving tuple
    over the whole route (δx_t to the route's end, δx_c, heading error, v_ego, δx_lon)
    plus what the junction asks for, the distance to the stop line and the light's state,
    rescaled to [-1, 1]; actions `flat_actions`; reward `Tracker`'s.

    `world` is the option env the world is stepped through; `hand_to` hands it to
    another option (the program's handover, for the meta-controller of `hdqn.py`)."""

    LOW = np.array([0.0, -5.0, -np.pi, 0.0, 0.0, 0.0, 0.0], np.float32)
    HIGH = np.array([ROUTE_CAP, 5.0, np.pi, 25.0, CAP, CAP, 1.0], np.float32)

    world: TownOptionEnv
    mission: Mission
    tracker: Tracker

    def __init__(self) -> None:
        self.actions = flat_actions()
        self.action_space = spaces.Discrete(len(self.actions))
        unit = np.ones(len(self.LOW), np.float32)
        self.observation_space = spaces.Box(-unit, unit, dtype=np.float32)
        self._seed = 0

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._seed = int(seed) if seed is not None else int(self.np_random.integers(2**31))
        world, _, self.mission = start(TASK, self._seed)
        self.world = world
        self.tracker = Tracker.at(world)
        return self.observe(), {}

    def observe(self) -> np.ndarray:
        env = self.world
        lat, d_angle, _ = env.handover_state(env.ego.lane_index)
        raw = np.array([remaining(env), lat, d_angle, env.ego.speed,
                        route_lead_gap(env.road, env.ego), env.distance_to_stop_line(),
                        LIGHT_CODE[env.signals.state_for(env.ego.lane_index)]])
        clipped = np.clip(raw, self.LOW, self.HIGH)
        obs: np.ndarray = (2 * (clipped - self.LOW) / (self.HIGH - self.LOW) - 1).astype(
            np.float32)
        return obs

    def advance(self, control: Control) -> tuple[float, bool, bool]:
        """One policy step of the world under `control`: (reward, terminated, truncated)."""
        self.world.step(control)
        reward = self.tracker(self.world)
        end = self.tracker.end
        return reward, end not in (None, "time limit"), end == "time limit"

    def step(self, action: np.int64) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        reward, terminated, truncated = self.advance(self.actions[int(action)])
        return self.observe(), reward, terminated, truncated, self.info()

    def info(self) -> dict[str, Any]:
        return {"success": self.tracker.success, "crashed": bool(self.world.ego.crashed),
                "end": self.tracker.end}

    def hand_to(self, name: str) -> np.ndarray:
        """Trigger option `name` where the world is (`driver.trigger`); its observation."""
        from hprl.agents.program.driver import trigger

        self.world, obs = trigger(name, self.world, self._seed)
        return obs
