"""Handover chains: options run one after another in one world, each taking over where the
previous one terminated, as the program triggers them (`CHAINS`: lane change → straight,
turn → straight, straight → turn, straight → straight through → straight, straight →
lane change → straight).

A chain succeeds when every option reaches its termination set; the first failure
(collision, off the road, time limit, or goal reached outside the termination set) ends it.
Where drive_straight hands the ego back to the program before a later option, the program
stops it and triggers drive_straight again (`run_chain`), as the program P does.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from gymnasium import ActionWrapper, ObservationWrapper

from hprl.agents.town.learning import TOWN_OPTIONS, make_town_env
from hprl.agents.town.option_envs.base import TownOptionEnv
from hprl.agents.town.option_envs.drive_straight import TownDriveStraight
from hprl.agents.town.options import FOLLOWERS, OPTIONS, RESUMES
from hprl.agents.town.world import town_model

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

Policy = Callable[[TownOptionEnv, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class ChainResult:
    names: tuple[str, ...]
    #: how many options of the chain reached their termination set, in order
    completed: int
    #: hand-backs to the program on the way (each followed by its stop and a resume)
    stops: int = 0

    @property
    def success(self) -> bool:
        return self.completed == len(self.names)


def run_option(env: TownOptionEnv, policy: Policy, obs: np.ndarray) -> bool:
    """Step `env` under `policy` until its option terminates or times out; success?

    Where the program must brake already at the handover (drive_straight's `to_program`
    cases, e.g. a lane change that ends 8 m behind a target-lane car), the program
    brakes instead of triggering the option: the option does not act, and the handover
    succeeds if the program can stop and resume from there (`handed_back`)."""
    if env.sets.to_program is not None and env.program_takes_over():
        return env.handed_back()
    for _ in range(env.TIME_LIMIT):
        obs, _, terminated, _, info = env.step(policy(env, obs))
        if terminated:
            return bool(info["success"])
    return False


def program_wait() -> int:
    """Policy steps (5 Hz) the program may hold the ego at its stop after a hand-back
    before the chain counts as not completed: the longest red of the town's signal plans
    (a red that has just begun) plus the longest a lead stays braked
    (`TownDriveStraight.BRAKE_FOR`), each in full, and a second to start again. No fixed
    cap: one shorter than a red failed routes that met a red at its start."""
    plans = [plan for kind in town_model().plans.values() for plan in kind.values()]
    longest_red = max(plan.cycle - plan.green - plan.yellow for plan in plans)
    policy_hz = int(TownDriveStraight.default_config()["policy_frequency"])
    return math.ceil((longest_red + TownDriveStraight.BRAKE_FOR + 1.0) * policy_hz)
#: Hand-backs (program stops) one option of a chain may make before it must reach its
#: sub-goal (ours).
MAX_STOPS = 3


def program_stop(env: TownOptionEnv) -> bool:
    """The program's side of a hand-back: it brakes (`program_control`) for as long as it
    must (a lead within SAFE_GAP_LON, a red light close ahead), at most `program_wait()`
    steps. Whether the ego came through unharmed, in the initiation set of the option
    the program resumes."""
    resume = OPTIONS[RESUMES].initiation
    for _ in range(program_wait()):
        if not env.program_takes_over():
            return resume.contains(*env.handover_state(env.ego.lane_index))
        env.step(env.program_control())
        if env.ego.crashed or env.is_off_road():  # the envs' own off-road test
            return False
    return False


def run_chain(names: Sequence[str], policies: Sequence[Policy], seed: int,
              start: dict[str, Any]) -> ChainResult:
    """Run the options `names` in turn, the first one started from its initiation set
    (seeded; `start` are its reset options, e.g. the route), each later one taking over
    the world. A hand-back to the program (drive_straight's braking cases) is in the
    option's termination set; the program then stops the ego (`program_stop`), which
    must come through unharmed. That ends the chain's last option; before a later
    option, the program triggers the same option again from there (`options.RESUMES`,
    the only option that hands back), up to MAX_STOPS times, until it reaches the
    sub-goal where the next option is triggered. Each option must have a sub-goal of its
    own: one whose sub-goal is where the option before it ended (drive_straight after
    drive_straight) fails, as does a sequence the program never triggers (`FOLLOWERS`):
    ValueError."""
    for before, after in itertools.pairwise(names):
        if after not in FOLLOWERS[before]:
            raise ValueError(f"{after} never follows {before}; after {before} come: "
                             + ", ".join(FOLLOWERS[before]))
    envs: list[TownOptionEnv] = []
    completed = stops = 0
    try:
        for k, (name, policy) in enumerate(zip(names, policies, strict=True)):
            done, leg_stops = _run_leg(name, policy, k == len(names) - 1, seed, start, envs)
            stops += leg_stops
            if not done:
                break
            completed += 1
    finally:
        for env in envs:
            env.close()
    return ChainResult(tuple(names), completed, stops)


def _run_leg(name: str, policy: Policy, last: bool, seed: int, start: dict[str, Any],
             envs: list[TownOptionEnv]) -> tuple[bool, int]:
    """One option of a chain, taking over from `envs[-1]` (or started with `start`), each
    env it runs appended to `envs`: (whether it terminated where the chain may go on, how
    many program stops it took)."""
    for stops in range(MAX_STOPS + 1):
        env = TOWN_OPTIONS[name]()
        if envs:
            env.reset(seed=seed)
            obs = env.continue_from(envs[-1])
        else:
            obs, _ = env.reset(seed=seed, options=start)
        envs.append(env)
        if stops == 0 and len(envs) > 1 and env.goal() == envs[-2].goal():
            return False, stops  # no sub-goal of its own: the chain would not progress
        if not run_option(env, policy, obs):
            return False, stops
        if env.reached_sub_goal():
            return True, stops
        if not program_stop(env):
            return False, stops + 1
        if last:
            return True, stops + 1
    return False, MAX_STOPS + 1


def learner_policy(model: BaseAlgorithm, name: str, algo: str) -> Policy:
    """A trained model as a chain policy: the raw observation through the learner's
    observation wrapper, the model's action back through its action wrapper (the same
    wrappers `make_town_env(name, algo)` trains behind)."""
    act = cast(ActionWrapper[Any, Any, Any], make_town_env(name, algo))
    observe = cast(ObservationWrapper[Any, Any, Any], act.env)

    def policy(env: TownOptionEnv, obs: np.ndarray) -> np.ndarray:
        action, _ = model.predict(observe.observation(obs), deterministic=True)
        return np.asarray(act.action(action))
    return policy


@dataclass(frozen=True)
class ChainStats:
    names: tuple[str, ...]
    episodes: int
    first_seed: int
    success_rate: float
    #: options completed -> episodes (how far failed chains got)
    completed: dict[int, int]
    #: episodes with at least one program stop on the way
    with_stops: int = 0


def evaluate_chain(names: Sequence[str], policies: Sequence[Policy], episodes: int,
                   first_seed: int) -> ChainStats:
    """Run a chain of `CHAINS` on episodes seeded `first_seed`, `first_seed + 1`, ..."""
    start = chain_start(names)
    results = [run_chain(names, policies, seed, start)
               for seed in range(first_seed, first_seed + episodes)]
    done = Counter(r.completed for r in results)
    return ChainStats(tuple(names), episodes, first_seed,
                      sum(r.success for r in results) / episodes, dict(sorted(done.items())),
                      sum(r.stops > 0 for r in results))


def chain_start(names: Sequence[str]) -> dict[str, Any]:
    """Reset options of the first option of the chain `names` (one of `CHAINS`); KeyError
    naming the known chains otherwise."""
    for chain, start in CHAINS.values():
        if chain == tuple(names):
            return start
    raise KeyError(f"no town chain {','.join(names)}; known: "
                   + "; ".join(",".join(c) for c, _ in CHAINS.values()))


#: The chains and where each starts (reset options of its first option).
CHAINS: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    "change_left_lane>drive_straight": (("change_left_lane", "drive_straight"),
                                        {"route": ("S.w", "U.e")}),
    "change_right_lane>drive_straight": (("change_right_lane", "drive_straight"),
                                         {"route": ("S.w", "U.e")}),
    "left_turn>drive_straight": (("left_turn", "drive_straight"), {"route": ("U.s", "S.s")}),
    "straight_through>drive_straight": (("straight_through", "drive_straight"),
                                        {"route": ("S.s", "S.n")}),
    "right_turn>drive_straight": (("right_turn", "drive_straight"),
                                  {"route": ("S.s", "U.e")}),
    "drive_straight>left_turn": (("drive_straight", "left_turn"), {"route": ("U.s", "S.s")}),
    "drive_straight>right_turn": (("drive_straight", "right_turn"),
                                  {"route": ("U.s", "U.e")}),
    "drive_straight>straight_through>drive_straight": (
        ("drive_straight", "straight_through", "drive_straight"), {"route": ("U.s", "U.n")}),
    # from S's east exit (leg 2 of S.s -> U.e: a right turn at S) along the link
    "drive_straight>change_right_lane>drive_straight": (
        ("drive_straight", "change_right_lane", "drive_straight"),
        {"route": ("S.s", "U.e"), "via": ("L.a", "L.b", 1), "leg": 3}),
}
