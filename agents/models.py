"""The shipped trained models (`agents/models/<agent>_<algo>.zip`) and their loading."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from hprl.agents.catalog import ALGO_NAMES, TOWN_NAMES, check_name
from hprl.ltl.errors import HprlError

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

    from hprl.agents.training import EvalResult

MODEL_DIR = Path(__file__).parent / "models"
#: The smoke bar `check_shipped_models` holds each shipped model to on a few episodes.
MIN_SUCCESS = 0.90
MAX_COLLISIONS = 0.02
#: The attribute a model saved by `training.train` records its agent in (SB3 saves and
#: restores a model's attributes): change_left_lane and change_right_lane DQNs have the
#: same spaces, and one loaded as the other would steer the wrong way.
AGENT_KEY = "hprl_agent"


class ModelError(HprlError, ValueError):
    """A model file is missing or does not fit its agent's option env."""


def model_path(agent: str, algo: str) -> Path:
    """The shipped model of `agent`: `agents/models/AGENT_ALGO.zip`."""
    return MODEL_DIR / f"{agent}_{algo}.zip"


def shipped_models() -> list[tuple[str, str]]:
    """(agent, algo) pairs whose model file is present, in canonical order."""
    return [(a, g) for a in TOWN_NAMES for g in ALGO_NAMES if model_path(a, g).is_file()]


def load_model(agent: str, algo: str, path: Path | None = None) -> BaseAlgorithm:
    """Load a trained model and check its spaces against the agent's option env.

    Raises `ModelError` naming the file when it is missing, records another agent
    (`AGENT_KEY`; a model saved without the record is taken on its spaces alone) or its
    observation/action spaces differ from those of the learner's env
    (`training.learner_env(agent, algo)`).
    """
    from hprl.agents.training import ALGOS, check_algo, learner_env

    check_name(agent)
    check_algo(algo)
    path = path or model_path(agent, algo)
    if not path.is_file():
        raise ModelError(f"model file not found: {path}")
    env = learner_env(agent, algo)
    try:
        with warnings.catch_warnings():
            # SB3 2.9 saves the NStepReplayBuffer it chose for an n-step DQN and then warns,
            # loading it, that n_steps is ignored for a custom buffer (DLR-RM/
            # stable-baselines3#2274): the buffer is the right one, and playing needs none.
            warnings.filterwarnings("ignore", r"`n_steps=\d+` is ignored because a custom")
            model = ALGOS[algo].load(path, device="cpu")
    except Exception as exc:
        raise ModelError(f"{path}: not a loadable {algo} model ({exc})") from exc
    recorded = model.__dict__.get(AGENT_KEY)
    if recorded is not None and recorded != agent:
        raise ModelError(f"{path}: a {recorded} model, not {agent}")
    for kind, mine, theirs in (("observation", model.observation_space, env.observation_space),
                               ("action", model.action_space, env.action_space)):
        if mine != theirs:
            raise ModelError(f"{path}: {kind} space {mine} does not match {agent} env's {theirs}")
    env.close()
    return model


def check_shipped_models(episodes: int = 10, first_seed: int = 10_000) -> list[EvalResult]:
    """Load the model of every agent and algorithm, evaluate each on its option env and
    check the bar.

    Raises `ModelError` if a model is missing, mismatched, or below the bar (success
    ≥ 90%, collisions ≤ 2%).
    """
    from hprl.agents.training import evaluate

    results = []
    for agent, algo in ((a, g) for a in TOWN_NAMES for g in ALGO_NAMES):
        result = evaluate(load_model(agent, algo), agent, algo, episodes, first_seed)
        if result.success_rate < MIN_SUCCESS or result.collision_rate > MAX_COLLISIONS:
            raise ModelError(
                f"{model_path(agent, algo)}: success {result.success_rate:.0%}, collisions "
                f"{result.collision_rate:.0%} (bar: ≥{MIN_SUCCESS:.0%}, ≤{MAX_COLLISIONS:.0%})")
        results.append(result)
    return results
