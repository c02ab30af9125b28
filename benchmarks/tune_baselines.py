"""Tune Fig. 2a's baselines: the flat DQN's and h-DQN's own hyper-parameters, so that
`sample_efficiency.py --hyperparams` compares the program with each baseline at its best
found settings rather than at the options' (`dqn_config`).

One Optuna study per baseline (TPE sampler, seeded; the first trial is `dqn_config`'s own
settings, so the best is never worse than them on this objective). A trial trains the
baseline --steps env steps from training seed TUNE_SEED, which is not one of the
comparison's training seeds 0..K-1, and scores it greedily at --points evenly spaced points
on --episodes tuning episodes (task seeds from TUNE_EVAL_SEED, disjoint from the
comparison's held-out 5000-5009). Its value is the mean success over those points, the
area under its success curve: a setting that learns the task sooner scores higher, which is
what Fig. 2a compares. The search space (`SPACE`): the parameters rl-zoo's DQN sampler
tunes that `training.TUNABLE` sets, plus n-step returns, with ranges narrowed around
`dqn_config`'s values for a budget of about a dozen trials.

Writes OUT/tuned.json after every finished trial: per baseline the best trial's `params`
(what sample_efficiency.py reads), its `value`, and every trial with its curve.

Run: .venv/bin/python benchmarks/tune_baselines.py --trials 12 --steps 40000 --points 4
     --episodes 20 --workers 2 --out DIR
(--workers: one trial a process, each single-threaded).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import Future, ProcessPoolExecutor, wait
from dataclasses import asdict
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import optuna
from sample_efficiency import BASELINES, METHODS, run_method

from hprl.agents import dqn_config
from hprl.agents.baselines.curves import Point

#: ours: a training seed the comparison (seeds 0..K-1, K <= 5 in docs/results.md) never uses
TUNE_SEED = 100
#: ours: task seeds of the tuning episodes, disjoint from sample_efficiency's EVAL_SEED block
TUNE_EVAL_SEED = 6000
#: name -> ("log", lo, hi) | ("uniform", lo, hi) | ("choice", values); each holds
#: dqn_config's value, the study's first trial
SPACE: dict[str, tuple[Any, ...]] = {
    "learning_rate": ("log", 1e-4, 3e-3),
    "gamma": ("choice", (0.95, 0.98, 0.99, 0.995)),
    "batch_size": ("choice", (32, 64, 128, 256)),
    "exploration_fraction": ("uniform", 0.05, 0.5),
    "exploration_final_eps": ("uniform", 0.0, 0.1),
    "target_update_interval": ("choice", (100, 500, 1000, 5000)),
    "learning_starts": ("choice", (0, 500, 2000, 5000)),
    "n_steps": ("choice", (1, 3, 5)),
}


def sample(trial: optuna.Trial) -> dict[str, float]:
    """One point of SPACE, drawn by the study's sampler."""
    params: dict[str, float] = {}
    for name, (kind, *bounds) in SPACE.items():
        if kind == "log":
            params[name] = trial.suggest_float(name, bounds[0], bounds[1], log=True)
        elif kind == "uniform":
            params[name] = trial.suggest_float(name, bounds[0], bounds[1])
        else:
            params[name] = trial.suggest_categorical(name, list(bounds[0]))
    return params


def defaults() -> dict[str, float]:
    """dqn_config's values of the SPACE parameters: the first trial of each study."""
    return {name: dqn_config.HYPERPARAMS[name] for name in SPACE}


def value(points: list[Point]) -> float:
    """A trial's objective: mean success over its scored points."""
    return sum(p.success_rate for p in points) / len(points)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=12, help="trials per baseline")
    parser.add_argument("--steps", type=int, default=40000, help="env steps a trial")
    parser.add_argument("--points", type=int, default=4, help="scored points a trial")
    parser.add_argument("--episodes", type=int, default=20, help="tuning episodes a point")
    parser.add_argument("--baselines", default=",".join(BASELINES),
                        help=f"comma-separated, of {', '.join(BASELINES)}")
    parser.add_argument("--workers", type=int, default=1, help="processes, a trial each")
    parser.add_argument("--sampler-seed", type=int, default=0, help="TPE's seed")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    chosen = [m for m in args.baselines.split(",") if m]
    if not chosen or any(m not in BASELINES for m in chosen):
        parser.error(f"--baselines: expected some of {', '.join(BASELINES)}, "
                     f"not {args.baselines!r}")
    for flag in ("trials", "points", "episodes", "workers"):
        if getattr(args, flag) < 1:
            parser.error(f"--{flag} must be at least 1")
    every = args.steps // args.points
    if every < 1 or every * args.points != args.steps:
        parser.error("--steps must be a multiple of --points")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    studies = {}
    for k, m in enumerate(chosen):
        studies[m] = optuna.create_study(
            direction="maximize", study_name=m,
            sampler=optuna.samplers.TPESampler(seed=args.sampler_seed + k))
        studies[m].enqueue_trial(defaults())
    todo = [m for _ in range(args.trials) for m in chosen]  # the baselines interleaved
    eval_seeds = range(TUNE_EVAL_SEED, TUNE_EVAL_SEED + args.episodes)
    curves: dict[str, dict[int, list[Point]]] = {m: {} for m in chosen}
    started = time.perf_counter()
    running: dict[Future[list[Point]], tuple[str, optuna.Trial, dict[str, float]]] = {}
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        while todo or running:
            while todo and len(running) < args.workers:
                m = todo.pop(0)
                trial = studies[m].ask()
                params = sample(trial)
                running[pool.submit(run_method, m, TUNE_SEED, args.steps, every, eval_seeds,
                                    False, params)] = (m, trial, params)
            done, _ = wait(running, return_when="FIRST_COMPLETED")
            for future in done:
                m, trial, params = running.pop(future)
                points = future.result()
                curves[m][trial.number], score = points, value(points)
                studies[m].tell(trial, score)
                print(f"{m} trial {trial.number}: {score:.3f} "
                      f"({', '.join(f'{p.success_rate:.0%}' for p in points)}) {params}",
                      flush=True)
                write(args, studies, curves, time.perf_counter() - started)
    for m, study in studies.items():
        print(f"{m}: best trial {study.best_trial.number}, value {study.best_value:.3f}, "
              f"{study.best_params}")
    print(f"wall {time.perf_counter() - started:.0f} s; wrote {args.out / 'tuned.json'}")


def write(args: argparse.Namespace, studies: dict[str, optuna.Study],
          curves: dict[str, dict[int, list[Point]]], wall: float) -> None:
    """OUT/tuned.json: the best so far per baseline, every finished trial, the settings."""
    result: dict[str, Any] = {
        "steps": args.steps, "points": args.points, "episodes": args.episodes,
        "train_seed": TUNE_SEED, "eval_seeds": [TUNE_EVAL_SEED, TUNE_EVAL_SEED + args.episodes - 1],
        "wall_s": wall}
    for m, study in studies.items():
        finished = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        if not finished:
            continue
        best = max(finished, key=lambda t: (t.value, -t.number))
        result[m] = {"label": METHODS[m], "params": best.params, "value": best.value,
                     "trial": best.number,
                     "trials": [{"number": t.number, "value": t.value, "params": t.params,
                                 "curve": [asdict(p) for p in curves[m][t.number]]}
                                for t in finished]}
    args.out.mkdir(parents=True, exist_ok=True)
    tmp = args.out / "tuned.json.tmp"
    tmp.write_text(json.dumps(result, indent=1) + "\n")
    tmp.replace(args.out / "tuned.json")


if __name__ == "__main__":
    main()
