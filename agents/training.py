"""Train and evaluate the agents with stable-baselines3 on the town's option envs."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from rich.console import Console
from rich.progress import track
from stable_baselines3 import DDPG, DQN
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ProgressBarCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise

from hprl.agents import ddpg_config, dqn_config
from hprl.agents.catalog import check_name, seed_problem
from hprl.agents.models import AGENT_KEY

ALGOS: dict[str, type[BaseAlgorithm]] = {"dqn": DQN, "ddpg": DDPG}


def check_algo(algo: str) -> None:
    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; expected 'dqn' or 'ddpg'")


#: Env settings `--set NAME=VALUE` may give (`TownEnv`'s config), with their type
ENV_SETTINGS: dict[str, type] = {"vehicles": int}


def env_settings(items: Mapping[str, float]) -> dict[str, Any]:
    """Checked env settings (`ENV_SETTINGS`): whole numbers >= 0."""
    out: dict[str, Any] = {}
    for key, value in items.items():
        if key not in ENV_SETTINGS:
            raise ValueError(f"{key!r} is not an env setting; expected one of "
                             + ", ".join(ENV_SETTINGS))
        if not float(value).is_integer() or value < 0:
            raise ValueError(f"env setting {key!r} is a whole number >= 0, got {value}")
        out[key] = ENV_SETTINGS[key](value)
    return out


def learner_env(name: str, algo: str,
                env_config: Mapping[str, Any] | None = None) -> gym.Env[Any, Any]:
    """The learner's view of agent `name`'s option env; `env_config`: env settings
    (`ENV_SETTINGS`, e.g. {"vehicles": 40} for traffic)."""
    from hprl.agents.town.learning import make_town_env

    return make_town_env(name, algo, env_settings(env_config or {}))


TUNABLE = ("learning_rate", "exploration_initial_eps", "exploration_fraction",
           "exploration_final_eps", "target_update_interval", "batch_size", "gamma", "tau",
           "learning_starts", "n_steps")


def hyperparams(algo: str, overrides: Mapping[str, float] | None = None) -> dict[str, Any]:
    """The configured hyper-parameters of `algo`, with `overrides` (names in `TUNABLE` that
    the algorithm has; a model card records them with its command)."""
    check_algo(algo)
    base = dict(dqn_config.HYPERPARAMS if algo == "dqn" else ddpg_config.HYPERPARAMS)
    for key, value in (overrides or {}).items():
        if key not in TUNABLE or key not in base:
            known = ", ".join(k for k in TUNABLE if k in base)
            raise ValueError(f"hyper-parameter {key!r} cannot be set for {algo}; "
                             f"expected one of {known}")
        if isinstance(base[key], int) and not float(value).is_integer():
            raise ValueError(f"hyper-parameter {key!r} is a whole number, got {value}")
        base[key] = int(value) if isinstance(base[key], int) else float(value)
    return base


def build_model(name: str, algo: str, seed: int, log_dir: Path | None = None,
                overrides: Mapping[str, float] | None = None,
                env_config: Mapping[str, Any] | None = None) -> BaseAlgorithm:
    """A fresh SB3 learner with the configured hyper-parameters (and `overrides`) on a
    monitored env (with `env_config`: `learner_env`)."""
    check_name(name)
    params = hyperparams(algo, overrides)
    monitor_file = None if log_dir is None else str(log_dir / "monitor")
    env = Monitor(learner_env(name, algo, env_config), monitor_file,
                  info_keywords=("success", "crashed"))
    tensorboard = None if log_dir is None else str(log_dir / "tb")
    if algo == "dqn":
        return DQN("MlpPolicy", env, seed=seed, tensorboard_log=tensorboard, verbose=0,
                   **params)
    n_actions = int(np.prod(env.action_space.shape or (1,)))
    noise = NormalActionNoise(np.zeros(n_actions), ddpg_config.NOISE_SIGMA * np.ones(n_actions))
    return DDPG("MlpPolicy", env, seed=seed, action_noise=noise, tensorboard_log=tensorboard,
                verbose=0, **params)


@dataclass(frozen=True)
class Selection:
    """Checkpoint selection on validation seeds, never the seeds a model card is measured on:
    every `every` steps the greedy policy runs `episodes` episodes from `first_seed`."""

    every: int
    first_seed: int = 5000  # ours: the validation seeds of docs/agents.md
    episodes: int = 100


class _SelectBest(BaseCallback):
    """Keep the checkpoint with the best validation score (success, then fewer collisions,
    then return): DQN's greedy policy swings between checkpoints, so the last is not the best."""

    def __init__(self, name: str, algo: str, selection: Selection, out: Path,
                 env_config: Mapping[str, Any] | None = None):
        super().__init__()
        self.name, self.algo, self.env_config = name, algo, env_config
        self.selection, self.out = selection, out
        self.best: tuple[float, float, float] | None = None
        self.log: list[dict[str, Any]] = []

    def _on_step(self) -> bool:
        if self.num_timesteps % self.selection.every == 0:
            self.consider(self.model, self.num_timesteps)
        return True

    def consider(self, model: BaseAlgorithm, steps: int) -> None:
        """Score `model` after `steps` steps; save it to `out` if it is the best so far."""
        result = evaluate(model, self.name, self.algo, self.selection.episodes,
                          self.selection.first_seed, self.env_config)
        score = (result.success_rate, -result.collision_rate, result.mean_return)
        self.log.append({"steps": steps, **result.as_dict()})
        if self.best is None or score > self.best:
            self.best = score
            _save(model, self.out)


def episode_text(episodes: Iterable[Mapping[str, Any]]) -> str:
    """Mean return and success rate of finished episodes (SB3's `ep_info_buffer`: the
    Monitor's "r" and "success"), as the training progress bar shows them."""
    done = list(episodes)
    if not done:
        return "no episode finished yet"
    mean = float(np.mean([e["r"] for e in done]))
    success = float(np.mean([bool(e["success"]) for e in done]))
    return f"{len(done)} episodes: return {mean:.1f}, success {success:.0%}"


class _TrainingProgress(ProgressBarCallback):
    """SB3's progress bar over steps, with `episode_text` of the last 100 episodes beside
    it, refreshed as episodes finish."""

    def _on_step(self) -> bool:
        super()._on_step()
        if any("episode" in info for info in self.locals.get("infos", ())):
            self.pbar.set_description_str(episode_text(self.model.ep_info_buffer or ()))
        return True


def _save(model: BaseAlgorithm, out: Path) -> None:
    """Save next to `out`, then move: a failed save leaves no half-written model behind."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.tmp.zip")
    try:
        model.save(tmp)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)


def train(name: str, algo: str, steps: int, seed: int, out: Path,
          log_dir: Path | None = None, progress_bar: bool = False,
          selection: Selection | None = None,
          overrides: Mapping[str, float] | None = None,
          env_config: Mapping[str, Any] | None = None,
          init: BaseAlgorithm | None = None) -> float:
    """Train for `steps` env steps, save to `out` (.zip); return wall time [s]. The env is
    `learner_env(name, algo, env_config)`, validation included. `progress_bar`: SB3's bar
    over steps with the mean return and success rate of the last 100 episodes.

    With `selection`, `out` is the best checkpoint on its validation seeds (the final model
    competes too) and `<out>.selection.json` lists every checkpoint's score.
    `init` (a model of the same agent and algorithm, `models.load_model`) fine-tunes: the
    learner starts from its networks (targets included) with an empty replay buffer and
    the configured schedules, so an option env that changed need not be learnt from
    scratch; with `selection` the starting networks compete as the checkpoint at step 0.
    Torch runs single-threaded: on these tiny MLPs its intra-op threads only contend
    (measured 6× slower per step with 2 threads on 2 cores).
    """
    torch.set_num_threads(1)
    if steps <= 0:
        raise ValueError(f"steps must be positive, got {steps}")
    if problem := seed_problem(seed):
        raise ValueError(problem)
    if selection is not None:
        if selection.every <= 0 or selection.episodes <= 0:
            raise ValueError("selection: checkpoint period and episodes must be positive")
        if problem := seed_problem(selection.first_seed, selection.episodes):
            raise ValueError(problem)
    if log_dir is not None:
        log_dir.mkdir(parents=True, exist_ok=True)
    model = build_model(name, algo, seed, log_dir, overrides, env_config)
    model.__dict__[AGENT_KEY] = name  # saved with the model, checked by `load_model`
    if init is not None:
        model.policy.load_state_dict(init.policy.state_dict())
    select = None if selection is None else _SelectBest(name, algo, selection, out, env_config)
    if select is not None and init is not None:
        select.consider(model, 0)
    callbacks: list[BaseCallback] = [c for c in (select,) if c is not None]
    if progress_bar:
        callbacks.append(_TrainingProgress())
    start = time.perf_counter()
    model.learn(total_timesteps=steps, tb_log_name=f"{name}_{algo}",
                callback=CallbackList(callbacks))
    wall = time.perf_counter() - start
    if select is None:
        _save(model, out)
        return wall
    if steps % select.selection.every:  # the final model competes too
        select.consider(model, steps)
    report = out.with_name(out.stem + ".selection.json")
    report.write_text(json.dumps(select.log, indent=1) + "\n")
    return wall


@dataclass(frozen=True)
class EvalResult:
    agent: str
    algo: str
    episodes: int
    first_seed: int
    success_rate: float
    collision_rate: float
    mean_return: float

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def evaluate(model: BaseAlgorithm, name: str, algo: str, episodes: int,
             first_seed: int = 0, env_config: Mapping[str, Any] | None = None,
             progress: bool = False) -> EvalResult:
    """Run `episodes` deterministic episodes seeded `first_seed`, `first_seed + 1`, … on
    `learner_env(name, algo, env_config)`; `progress`: a bar over the episodes on stderr."""
    if episodes <= 0:
        raise ValueError(f"episodes must be positive, got {episodes}")
    if problem := seed_problem(first_seed, episodes):
        raise ValueError(problem)
    torch.set_num_threads(1)
    env = learner_env(name, algo, env_config)
    successes = collisions = 0
    returns = []
    seeds: Iterable[int] = range(first_seed, first_seed + episodes)
    if progress:
        seeds = track(seeds, description=f"{name} {algo}", total=episodes,
                      console=Console(stderr=True))
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            done = terminated or truncated
        successes += bool(info["success"])
        collisions += bool(info["crashed"])
        returns.append(total)
    env.close()
    return EvalResult(name, algo, episodes, first_seed, successes / episodes,
                      collisions / episodes, float(np.mean(returns)))
