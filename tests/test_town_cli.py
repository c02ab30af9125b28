"""`hprl train`, `hprl eval` and `hprl eval --chain A,B,...` on the town end to end (real
SB3, real highway-env, tiny models)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from hprl.agents.catalog import ALGO_NAMES, TOWN_NAMES
from hprl.agents.cli import app
from hprl.agents.models import MODEL_DIR, load_model, model_path
from hprl.agents.town.chains import learner_policy
from hprl.agents.town.learning import TOWN_OPTIONS, make_town_env
from hprl.agents.training import episode_text, evaluate, train

runner = CliRunner()
#: A smoke bar, not the issue's (>= 95% success, <= 1% collisions on 100+ episodes, measured
#: in the closing notes): on 10 episodes a model at that bar misses 4 or more with
#: probability 0.1% and collides twice with 0.4%; a model that lost its skill scores 0-50%.
SMOKE_SUCCESS, SMOKE_COLLISIONS = 0.7, 0.1


def test_cli_train_and_eval_keep_the_json_keys_and_show_progress(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """train's bar shows the steps and the finished episodes' return and success; eval's
    bar goes over the episodes on stderr, so `--json` leaves stdout one JSON object."""
    monkeypatch.chdir(tmp_path)  # runs/ (logs) goes there
    res = runner.invoke(app, ["train", "change_left_lane", "--algo", "ddpg", "--steps", "200",
                              "--out", str(tmp_path)], env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    saved = tmp_path / "change_left_lane_ddpg.zip"
    assert saved.is_file()
    monitor = tmp_path / "runs" / "change_left_lane_ddpg" / "monitor.monitor.csv"
    assert '"env_id": "hprl/town-change_left_lane-v0"' in monitor.read_text().splitlines()[0]
    assert res.stdout.splitlines()[-1] == (
        f"  hprl eval change_left_lane --algo ddpg --model {saved}")
    assert re.search(r"\d+ episodes: return -?\d+\.\d, success \d+%", res.output), res.output
    assert "200/200" in res.output
    res = runner.invoke(app, ["eval", "change_left_lane", "--algo", "ddpg", "--episodes", "2",
                              "--first-seed", "7", "--model", str(saved), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert {"agent", "algo", "episodes", "first_seed", "success_rate", "collision_rate",
            "mean_return"} <= set(data)
    assert (data["agent"], data["episodes"]) == ("change_left_lane", 2)
    assert "change_left_lane ddpg" in res.stderr and "100%" in res.stderr


def test_the_training_bar_reads_the_monitors_episodes() -> None:
    assert episode_text([]) == "no episode finished yet"
    done = [{"r": 10.0, "success": True}, {"r": -30.0, "success": False},
            {"r": 5.0, "success": True}, {"r": 3.0, "success": True}]
    assert episode_text(done) == "4 episodes: return -3.0, success 75%"


def test_a_model_as_chain_policy_drives_as_in_its_learner_env(tmp_path: Path) -> None:
    for algo in ("dqn", "ddpg"):
        out = tmp_path / f"{algo}.zip"
        train("drive_straight", algo, 150, seed=1, out=out)
        model = load_model("drive_straight", algo, out)
        policy = learner_policy(model, "drive_straight", algo)
        wrapped, raw = make_town_env("drive_straight", algo), TOWN_OPTIONS["drive_straight"]()
        for seed in (11, 12):
            obs, _ = wrapped.reset(seed=seed)
            raw_obs, _ = raw.reset(seed=seed)
            for _ in range(8):
                action, _ = model.predict(obs, deterministic=True)
                obs, _, done, _, _ = wrapped.step(action)
                raw_obs, _, raw_done, _, _ = raw.step(policy(raw, raw_obs))
                ego = wrapped.unwrapped.ego  # type: ignore[attr-defined]
                assert np.allclose(ego.position, raw.ego.position), (algo, seed)
                if done or raw_done:
                    break


def test_cli_eval_chain_on_the_town(tmp_path: Path) -> None:
    for name in ("change_right_lane", "drive_straight"):
        train(name, "dqn", 120, seed=0, out=tmp_path / f"{name}_dqn.zip")
    args = ["eval", "--chain", "change_right_lane,drive_straight",
            "--episodes", "2", "--first-seed", "5", "--model-dir", str(tmp_path)]
    res = runner.invoke(app, [*args, "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["chain"] == ["change_right_lane", "drive_straight"]
    assert data["episodes"] == 2 and 0.0 <= data["success_rate"] <= 1.0
    assert sum(data["completed"].values()) == 2
    res = runner.invoke(app, args)
    assert res.exit_code == 0
    lines = res.stdout.splitlines()
    rate = f"{data['success_rate']:.1%}"
    assert lines[0] == (f"change_right_lane > drive_straight (dqn), 2 episodes from seed 5: "
                        f"success {rate}")
    reached = [f"  {n} episode{'' if n == 1 else 's'} completed {done} of 2 options"
               for done, n in sorted(((int(k), v) for k, v in data["completed"].items()),
                                     reverse=True)]
    assert lines[1:-1] == reached
    assert lines[-1].endswith("with a program stop on the way")
    assert "{" not in res.stdout  # text, not a dict


def test_shipped_models_load_and_pass_a_reduced_evaluation() -> None:
    shipped = sorted(MODEL_DIR.glob("*.zip"))
    assert len(shipped) >= 10  # the five manoeuvres, DQN and DDPG
    names = {f"{agent}_{algo}" for agent in TOWN_NAMES for algo in ALGO_NAMES}
    for path in shipped:
        assert path.stem in names, path  # no model of anything but the town's agents
        agent, algo = path.stem.rsplit("_", 1)
        assert path == model_path(agent, algo)
        result = evaluate(load_model(agent, algo), agent, algo, episodes=10,
                          first_seed=10_000)
        assert result.success_rate >= SMOKE_SUCCESS, result
        assert result.collision_rate <= SMOKE_COLLISIONS, result


def test_the_town_envs_take_a_traffic_density() -> None:
    from hprl.agents.town.traffic import GiveWayTraffic
    from hprl.agents.training import learner_env

    env = learner_env("drive_straight", "dqn", {"vehicles": 20})
    env.reset(seed=3)
    road = env.unwrapped.road  # type: ignore[attr-defined]
    assert sum(isinstance(v, GiveWayTraffic) for v in road.vehicles) >= 15
    env.close()


def test_cli_eval_sets_the_traffic_density() -> None:
    res = runner.invoke(app, ["eval", "right_turn", "--algo", "dqn",
                              "--episodes", "2", "--first-seed", "7", "--set", "vehicles=15",
                              "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["episodes"] == 2


@pytest.mark.parametrize(("args", "message"), [
    (["--set", "vehicles=-1"], "whole number >= 0"),
    (["--set", "vehicles=2.5"], "whole number >= 0"),
    (["--set", "learning_rate=0.1"], "not an env setting"),
])
def test_cli_eval_refuses_bad_settings_in_one_line(args: list[str], message: str) -> None:
    res = runner.invoke(app, ["eval", "right_turn", "--algo", "dqn", "--episodes", "1", *args])
    assert res.exit_code == 2 and message in res.output
    assert len(res.output.strip().splitlines()) == 1


def test_cli_train_on_the_town_with_traffic(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["train", "right_turn", "--algo", "ddpg", "--steps", "100",
                              "--set", "vehicles=10", "--set",
                              "learning_rate=0.001", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "right_turn_ddpg.zip").is_file()
