"""The paper's Fig. 2a on the town: return and success against environment steps on the
four-way intersection task (`hprl.agents.baselines.task`) for the program-triggered
agents, a flat DQN and a hierarchical DQN, same budget and training seeds, and each
method's steps to success (the first point whose success rate over the seeds' held-out
episodes reaches --threshold).

Steps: the program's are its two options' training steps, half the budget each (it learns
nothing else); the flat DQN's its own; h-DQN's the low-level steps its meta-controller's
options ran, not counting the training of the shipped options it triggers, a count that
favours it. Every point is scored greedily on the same held-out task seeds.

Hyper-parameters: every learner uses `dqn_config`'s unless --hyperparams FILE gives a
baseline its own: FILE is `benchmarks/tune_baselines.py`'s tuned.json (per baseline, the
best trial's `params`); the program's options keep `dqn_config`'s.

Run: .venv/bin/python benchmarks/sample_efficiency.py --steps 40000 --seeds 2 --workers 2 --out DIR
(--workers: one (seed, method) job a process, each single-threaded).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict
from functools import partial
from multiprocessing import get_context
from pathlib import Path

import matplotlib
import numpy as np

from hprl.agents.baselines import flat, hdqn, triggered
from hprl.agents.baselines.curves import Point, curve
from hprl.agents.baselines.task import IntersectionTask
from hprl.agents.training import hyperparams

matplotlib.use("Agg")
import matplotlib.pyplot as plt

ROOT = Path(__file__).resolve().parent.parent
METHODS = {"program": "program-triggered (P + 2 DQN options)", "flat": "flat DQN",
           "hdqn": "hierarchical DQN (meta-controller)"}
THRESHOLD = 0.9  # ours: the success rate that counts as the task learnt
EVAL_SEED = 5000  # ours: docs/agents.md's validation seeds, never a training seed
POINTS = 10  # ours: scored points per curve


#: the methods whose hyper-parameters --hyperparams may set (the program's options keep
#: `dqn_config`'s: tuning them would only favour the program)
BASELINES = ("flat", "hdqn")


def run_method(method: str, seed: int, budget: int, every: int, eval_seeds: Sequence[int],
               require_proof: bool, overrides: Mapping[str, float] | None = None) -> list[Point]:
    """`method`'s curve for training seed `seed` (one job: the jobs share nothing);
    `overrides`: a baseline's hyper-parameters in place of `dqn_config`'s."""
    import torch

    from hprl.agents.models import load_model
    from hprl.agents.town.chains import learner_policy

    torch.set_num_threads(1)  # a job a core
    if method == "program":
        options = triggered.train_options(budget, seed, every)
        program = triggered.program_for(
            ROOT / "specs" / "driving.ltl", ROOT / "proofs", require_proof,
            {name: learner_policy(model, name, "dqn") for name, (model, _) in options.items()})
        return triggered.curve(options, program, eval_seeds)
    if method == "flat":
        model, snaps = flat.train_flat(budget, seed, every, overrides)
        return curve(snaps, model.policy.load_state_dict,
                     partial(flat.play, model, IntersectionTask()), eval_seeds)
    shipped = {name: learner_policy(load_model(name, "dqn"), name, "dqn")
               for name in triggered.TASK_OPTIONS}
    meta, snaps = hdqn.train_hdqn(shipped, budget, seed, every, overrides)
    return curve(snaps, meta.policy.load_state_dict,
                 partial(flat.play, meta, hdqn.MetaEnv(shipped)), eval_seeds)


def mean_curve(runs: Sequence[Sequence[Point]]) -> list[Point]:
    """The seeds' curves averaged point by point."""
    return [Point(group[0].steps, float(np.mean([p.mean_return for p in group])),
                  float(np.mean([p.success_rate for p in group])))
            for group in zip(*runs, strict=True)]


def steps_to_success(points: Sequence[Point], threshold: float) -> int | None:
    """The first point's steps with success >= threshold (None: not reached)."""
    return next((p.steps for p in points if p.success_rate >= threshold), None)


def steps_to_held_success(points: Sequence[Point], threshold: float) -> int | None:
    """The first point from which every later point has success >= threshold (None: the
    last point is below it): a noisy curve that touches the threshold once has not learnt
    the task."""
    held = None
    for p in reversed(points):
        if p.success_rate < threshold:
            break
        held = p.steps
    return held


def report(means: Mapping[str, Sequence[Point]], threshold: float, budget: int) -> list[str]:
    """Steps to success per method and the program's ratios to the baselines."""
    reached = {m: steps_to_success(means[m], threshold) for m in METHODS}
    lines = [f"steps to success (mean success >= {threshold:.0%}):"]
    lines += [f"  {m:<8} {reached[m] if reached[m] is not None else f'not reached within {budget}'}"
              for m in METHODS]
    ours = reached["program"]
    for m in ("flat", "hdqn"):
        theirs = reached[m]
        if ours is None:
            ratio = "n/a (program not reached)"
        elif theirs is None:
            ratio = f"< {ours / budget:.2f} (not reached within {budget})"
        else:
            ratio = f"{ours / theirs:.2f}"
        lines.append(f"  program/{m}: {ratio}")
    held = {m: steps_to_held_success(means[m], threshold) for m in METHODS}
    lines.append(f"steps from which the mean success stays >= {threshold:.0%}:")
    lines += [f"  {m:<8} {held[m] if held[m] is not None else 'not held at the last point'}"
              for m in METHODS]
    return lines


def plot(path: Path, means: Mapping[str, Sequence[Point]], threshold: float,
         title: str) -> None:
    """Mean return and success rate against env steps, one line per method."""
    fig, (ax_r, ax_s) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    for m, label in METHODS.items():
        xs = [p.steps for p in means[m]]
        ax_r.plot(xs, [p.mean_return for p in means[m]], marker="o", label=label)
        ax_s.plot(xs, [100 * p.success_rate for p in means[m]], marker="o", label=label)
    ax_s.axhline(100 * threshold, color="grey", linestyle=":", label="success threshold")
    ax_r.set_ylabel("mean return")
    ax_s.set_ylabel("task success [%]")
    ax_s.set_xlabel("environment steps")
    fig.suptitle(title)
    ax_s.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, help="env steps per method")
    parser.add_argument("--seeds", type=int, default=1, help="training seeds 0..K-1")
    parser.add_argument("--episodes", type=int, default=10, help="held-out episodes a point")
    parser.add_argument("--points", type=int, default=POINTS, help="scored points a curve")
    parser.add_argument("--threshold", type=float, default=THRESHOLD,
                        help="mean success that counts as learnt (--replot: the run's)")
    parser.add_argument("--workers", type=int, default=1,
                        help="processes, one (seed, method) job each at a time")
    parser.add_argument("--hyperparams", type=Path,
                        help="tune_baselines.py's tuned.json: the baselines' own settings")
    parser.add_argument("--allow-unproved", action="store_true",
                        help="run P's core and shield without their proof certificates")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--replot", action="store_true",
                        help="no training: the figure and report again from OUT/results.json")
    args = parser.parse_args()
    if args.replot:
        replot(parser, args)
        return
    if args.steps is None:
        parser.error("--steps is required (or --replot)")
    every = args.steps // args.points
    if every < 2 or every * args.points != args.steps or every % 2:
        parser.error("--steps must be an even multiple of 2 x --points")
    if args.workers < 1:
        parser.error("--workers must be at least 1")
    tuned = tuned_params(parser, args.hyperparams)
    eval_seeds = range(EVAL_SEED, EVAL_SEED + args.episodes)
    jobs = [(m, seed) for seed in range(args.seeds) for m in METHODS]
    started = time.perf_counter()
    curves: dict[tuple[str, int], list[Point]] = {}
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        running = {pool.submit(run_method, m, seed, args.steps, every, eval_seeds,
                               not args.allow_unproved, tuned.get(m)): (m, seed)
                   for m, seed in jobs}
        for done in as_completed(running):
            m, seed = running[done]
            curves[m, seed] = done.result()
            print(f"seed {seed}: {m} {curves[m, seed][-1]}", flush=True)
            if all((method, seed) in curves for method in METHODS):  # a seed done
                finished = [s for s in range(args.seeds)
                            if all((method, s) in curves for method in METHODS)]
                runs = [{method: curves[method, s] for method in METHODS} for s in finished]
                lines = write(args.out, runs, args, time.perf_counter() - started, tuned)
                print(f"after seeds {finished}:", *lines, sep="\n", flush=True)
    print(f"wall {time.perf_counter() - started:.0f} s; wrote {args.out}")


def tuned_params(parser: argparse.ArgumentParser,
                 path: Path | None) -> dict[str, dict[str, float]]:
    """Baseline -> its tuned hyper-parameters from `path` (none: {}), checked as
    `training.hyperparams` checks them; a bad file is a one-line error."""
    if path is None:
        return {}
    try:
        saved = json.loads(path.read_text())
        tuned = {m: dict(saved[m]["params"]) for m in BASELINES if m in saved}
        for params in tuned.values():
            hyperparams("dqn", params)
    except (OSError, ValueError, KeyError, TypeError) as err:
        parser.error(f"{path}: not a tuned.json of tune_baselines.py ({err})")
    if not tuned:
        parser.error(f"{path}: tunes none of {', '.join(BASELINES)}")
    return tuned


def replot(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """The figure and report of a finished (or partial) run, from its results.json."""
    path = args.out / "results.json"
    try:
        saved = json.loads(path.read_text())
        runs = [{m: [Point(**p) for p in run[m]] for m in METHODS} for run in saved["runs"]]
        args.steps, args.episodes = saved["steps"], saved["episodes"]
        args.threshold = saved["threshold"]  # the run's, not the default: write() saves it
    except (OSError, ValueError, KeyError, TypeError) as err:
        parser.error(f"{path}: not a results file of this benchmark ({err})")
    if not runs:
        parser.error(f"{path}: no finished seed")
    print(*write(args.out, runs, args, saved["wall_s"], saved.get("hyperparams", {})),
          sep="\n")


def write(out: Path, runs: Sequence[Mapping[str, Sequence[Point]]], args: argparse.Namespace,
          wall: float, tuned: Mapping[str, Mapping[str, float]]) -> list[str]:
    """The figure and results.json over `runs`; the report's lines."""
    means = {m: mean_curve([r[m] for r in runs]) for m in METHODS}
    lines = report(means, args.threshold, args.steps)
    lines += [f"  {m} tuned: {', '.join(f'{k}={v:g}' for k, v in sorted(tuned[m].items()))}"
              for m in BASELINES if m in tuned]
    out.mkdir(parents=True, exist_ok=True)
    plot(out / "sample_efficiency.png", means, args.threshold,
         f"four-way intersection, left turn S.s -> S.w: {len(runs)} seed(s), "
         f"{args.episodes} held-out episodes a point"
         + (f"; tuned: {', '.join(m for m in BASELINES if m in tuned)}" if tuned else ""))
    (out / "results.json").write_text(json.dumps(
        {"steps": args.steps, "seeds": len(runs), "episodes": args.episodes,
         "threshold": args.threshold, "wall_s": wall, "hyperparams": tuned,
         "runs": [{m: [asdict(p) for p in r[m]] for m in METHODS} for r in runs],
         "report": lines}, indent=1) + "\n")
    return lines

if __name__ == "__main__":
    main()
