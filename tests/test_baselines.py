"""Fig. 2a's baselines on the four-way intersection task: the task ends as it says (the
program's run reaches the goal, a car steered off the road fails), h-DQN's meta-actions
run the real options and its clock counts their env steps, and the benchmark runs end to
end at a tiny size (real envs, real SB3 training), the baselines with their own tuned
hyper-parameters too."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from benchmark_scripts import ROOT, load_benchmark

from hprl.agents import dqn_config
from hprl.agents.baselines import flat, hdqn, triggered
from hprl.agents.baselines.task import FAILURE_PENALTY, SUCCESS_BONUS, TASK, IntersectionTask
from hprl.agents.campaign import start
from hprl.agents.control import Control
from hprl.agents.models import load_model
from hprl.agents.program.driver import Policy
from hprl.agents.town.chains import learner_policy

SEED = 5000


@pytest.fixture(scope="module")
def shipped() -> dict[str, Policy]:
    return {name: learner_policy(load_model(name, "dqn"), name, "dqn")
            for name in triggered.TASK_OPTIONS}


def test_the_programs_controls_reach_the_goal_and_steering_off_the_road_fails(
        shipped: dict[str, Policy]) -> None:
    program = triggered.program_for(ROOT / "specs" / "driving.ltl", ROOT / "proofs", False,
                                    shipped)
    program.record = True
    tracker = triggered.play(program, SEED)
    assert tracker.success and tracker.total > SUCCESS_BONUS, tracker
    # the same controls through the task env's own steps, from the same world
    env = IntersectionTask()
    env.reset(seed=SEED)
    rows = program.run(*start(TASK, SEED), SEED).trace
    for row in rows:
        _, terminated, truncated = env.advance(
            Control(throttle=row["throttle"], brake=row["brake"], steer=row["steer"]))
        if terminated or truncated:
            break
    assert env.info()["success"] and env.tracker.end == "goal"
    assert env.tracker.steps == len(rows)
    env.reset(seed=SEED)
    hard_left = int(np.argmin([c.steer for c in env.actions]))
    for _ in range(50):
        _, reward, terminated, truncated, info = env.step(np.int64(hard_left))
        if terminated or truncated:
            break
    assert terminated and info["end"] == "off road" and not info["success"]
    assert reward < -FAILURE_PENALTY / 2


def test_meta_actions_run_the_options_and_the_clock_counts_their_env_steps(
        shipped: dict[str, Policy]) -> None:
    env = hdqn.MetaEnv(shipped)
    env.reset(seed=SEED)
    before = env.task.world.ego.position.copy()
    _, _, terminated, _, info = env.step(np.int64(hdqn.META_ACTIONS.index("drive_straight")))
    world = env.task.world
    assert not terminated and info["env_steps"] > 1
    assert world.goal_reached() or world.program_takes_over()  # the option's own end
    assert np.linalg.norm(world.ego.position - before) > 5.0
    _, _, _, _, info = env.step(np.int64(hdqn.META_ACTIONS.index(hdqn.HOLD)))
    assert info["env_steps"] == hdqn.HOLD_STEPS
    assert env.tracker.steps == env.env_steps
    model, snapshots = hdqn.train_hdqn(shipped, 100, 0, 50)
    meta_env = model.get_env()
    assert meta_env is not None
    ran = meta_env.get_attr("env_steps")[0]
    assert model.num_timesteps == ran >= 100
    assert [steps for steps, _ in snapshots.taken] == [50, 100]


BENCH = ROOT / "benchmarks" / "sample_efficiency.py"


def test_the_benchmark_runs_end_to_end(tmp_path: Path) -> None:
    """Two seeds on two workers, each seed's three curves in results.json; --replot draws
    the figure and prints the report again from that file alone (with the run's threshold,
    not the default)."""
    subprocess.run([sys.executable, str(BENCH), "--steps", "400", "--points", "2",
                    "--episodes", "1", "--seeds", "2", "--workers", "2", "--threshold", "0.5",
                    "--allow-unproved", "--out", str(tmp_path)], check=True, timeout=900)
    assert (tmp_path / "sample_efficiency.png").stat().st_size > 10_000
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["seeds"] == 2
    for run in results["runs"]:
        assert {m: [p["steps"] for p in run[m]] for m in run} == {
            m: [200, 400] for m in ("program", "flat", "hdqn")}
    assert any(line.startswith("  program/flat: ") for line in results["report"])
    assert results["report"][0] == "steps to success (mean success >= 50%):"
    (tmp_path / "sample_efficiency.png").unlink()
    again = subprocess.run([sys.executable, str(BENCH), "--replot", "--out", str(tmp_path)],
                           check=True, capture_output=True, text=True, timeout=120)
    assert again.stdout.splitlines() == results["report"]
    assert (tmp_path / "sample_efficiency.png").stat().st_size > 10_000


def test_success_is_held_only_if_no_later_point_falls_below(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A curve that touches the threshold once and falls back has reached it, not held it."""
    bench = load_benchmark("sample_efficiency", monkeypatch)
    curve = [bench.Point(steps, 0.0, rate) for steps, rate in
             ((10, 0.2), (20, 0.9), (30, 0.5), (40, 0.9), (50, 1.0))]
    assert bench.steps_to_success(curve, 0.9) == 20
    assert bench.steps_to_held_success(curve, 0.9) == 40
    assert bench.steps_to_held_success(curve[:3], 0.9) is None


def test_the_task_observation_reads_the_lane_state_in_its_order() -> None:
    """The flat DQN's observation holds, rescaled, the lateral offset, the heading error
    and the speed where its docstring puts them (a kick off the lane moves the first two,
    not the speed's entry)."""
    task = IntersectionTask()
    task.reset(seed=SEED)
    ego = task.world.ego
    ego.position = ego.position + np.array([0.0, 1.5])  # off the lane centre
    ego.heading += 0.3
    obs = task.observe()
    lat, heading_error, speed = task.world.handover_state(ego.lane_index)
    raw = (obs + 1) / 2 * (task.HIGH - task.LOW) + task.LOW
    assert np.allclose(raw[1:4], [lat, heading_error, speed], atol=1e-4), raw


@pytest.mark.parametrize("method", ["flat", "hdqn"])
def test_a_baselines_own_hyper_parameters_reach_its_learner(
        method: str, shipped: dict[str, Policy]) -> None:
    """A tuned setting is what the baseline's DQN learns with: a learning start past the
    budget leaves its weights as they began, the default one (500 steps) does not."""
    def train(overrides: dict[str, float] | None) -> tuple[object, list[dict[str, torch.Tensor]]]:
        if method == "flat":
            model, snaps = flat.train_flat(600, 0, 300, overrides)
        else:
            model, snaps = hdqn.train_hdqn(shipped, 600, 0, 300, overrides)
        return model, [state for _, state in snaps.taken]

    model, (early, late) = train({"learning_starts": 10_000, "gamma": 0.9})
    assert (model.learning_starts, model.gamma) == (10_000, 0.9)  # type: ignore[attr-defined]
    assert all(torch.equal(early[k], late[k]) for k in early)
    _, (early, late) = train(None)
    assert not all(torch.equal(early[k], late[k]) for k in early)
    with pytest.raises(ValueError, match="cannot be set for dqn"):
        train({"net_arch": 8})


TUNE = ROOT / "benchmarks" / "tune_baselines.py"


def test_the_tuner_starts_from_the_options_settings_and_its_best_feeds_the_benchmark(
        tmp_path: Path) -> None:
    """Two trials per baseline: the first is dqn_config's settings, each value is the mean
    success of its curve, the best is the top value; sample_efficiency.py runs with it and
    says so, and refuses a file that is not the tuner's in one line."""
    subprocess.run([sys.executable, str(TUNE), "--trials", "2", "--steps", "200", "--points",
                    "2", "--episodes", "1", "--workers", "2", "--out", str(tmp_path)],
                   check=True, timeout=600)
    tuned = json.loads((tmp_path / "tuned.json").read_text())
    for method in ("flat", "hdqn"):
        trials = tuned[method]["trials"]
        assert len(trials) == 2
        assert trials[0]["params"] == {k: dqn_config.HYPERPARAMS[k] for k in trials[0]["params"]}
        assert trials[1]["params"] != trials[0]["params"]
        for trial in trials:
            assert [p["steps"] for p in trial["curve"]] == [100, 200]
            assert trial["value"] == pytest.approx(
                np.mean([p["success_rate"] for p in trial["curve"]]))
        best = max(trials, key=lambda t: (t["value"], -t["number"]))
        assert tuned[method]["params"] == best["params"]
    out = tmp_path / "fig"
    subprocess.run([sys.executable, str(BENCH), "--steps", "200", "--points", "2",
                    "--episodes", "1", "--allow-unproved", "--hyperparams",
                    str(tmp_path / "tuned.json"), "--out", str(out)], check=True, timeout=600)
    results = json.loads((out / "results.json").read_text())
    assert results["hyperparams"] == {m: tuned[m]["params"] for m in ("flat", "hdqn")}
    assert any(line.startswith("  flat tuned: ") for line in results["report"])
    (tmp_path / "bad.json").write_text(json.dumps({"flat": {"params": {"net_arch": 8}}}))
    bad = subprocess.run([sys.executable, str(BENCH), "--steps", "200", "--points", "2",
                          "--hyperparams", str(tmp_path / "bad.json"), "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert "bad.json: not a tuned.json of tune_baselines.py" in bad.stderr.splitlines()[-1]


def test_the_shipped_tuning_is_what_the_benchmark_reads(monkeypatch: pytest.MonkeyPatch) -> None:
    """benchmarks/tuned_baselines.json (docs/results.md's tuned run) passes the
    benchmark's checks, its first trials are dqn_config's settings, and the settings it
    gives each baseline are its best trial's."""
    bench = load_benchmark("sample_efficiency", monkeypatch)
    path = ROOT / "benchmarks" / "tuned_baselines.json"
    tuned = bench.tuned_params(argparse.ArgumentParser(), path)
    saved = json.loads(path.read_text())
    assert set(tuned) == {"flat", "hdqn"}
    for method, params in tuned.items():
        trials = saved[method]["trials"]
        assert trials[0]["params"] == {k: dqn_config.HYPERPARAMS[k] for k in params}
        best = max(trials, key=lambda t: (t["value"], -t["number"]))
        assert params == best["params"] and saved[method]["value"] == best["value"]
