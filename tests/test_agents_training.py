"""Training and evaluation end to end (real SB3, real highway-env) and the CLI's errors."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
import torch
from typer.testing import CliRunner

from hprl import agents
from hprl.agents import models
from hprl.agents.cli import app
from hprl.agents.models import ModelError, check_shipped_models, load_model
from hprl.agents.training import build_model, evaluate, train

runner = CliRunner()


@pytest.mark.parametrize("algo", ["dqn", "ddpg"])
def test_short_training_runs_end_to_end(algo: str, tmp_path: Path) -> None:
    out = tmp_path / f"m_{algo}.zip"
    wall = train("change_right_lane", algo, 700, seed=1, out=out, log_dir=tmp_path / "logs")
    assert wall > 0 and out.is_file()
    assert (tmp_path / "logs" / "monitor.monitor.csv").is_file()
    assert any((tmp_path / "logs" / "tb").rglob("events.out.tfevents.*"))
    model = load_model("change_right_lane", algo, out)
    assert model.num_timesteps == 700
    result = evaluate(model, "change_right_lane", algo, episodes=2, first_seed=5)
    assert result.episodes == 2 and 0.0 <= result.success_rate <= 1.0


def test_cli_train_then_eval_json(tmp_path: Path) -> None:
    out = tmp_path / "cli.zip"
    res = runner.invoke(app, ["train", "change_left_lane", "--algo", "dqn", "--steps", "300",
                              "--seed", "2", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert out.is_file()
    res = runner.invoke(app, ["eval", "change_left_lane", "--algo", "dqn", "--episodes", "2",
                              "--first-seed", "3", "--model", str(out), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert {"agent", "algo", "episodes", "success_rate", "collision_rate",
            "mean_return"} <= set(data)
    assert (data["agent"], data["algo"], data["episodes"]) == ("change_left_lane", "dqn", 2)
    # The same file for another manoeuvre -> clear error, from the agent it records or,
    # for a model saved without the record, from its spaces.
    res = runner.invoke(app, ["eval", "drive_straight", "--algo", "dqn", "--model", str(out)])
    assert res.exit_code == 2
    assert res.stderr == f"error: {out}: a change_left_lane model, not drive_straight\n"
    bare = tmp_path / "bare.zip"
    build_model("change_left_lane", "dqn", seed=0).save(bare)
    with pytest.raises(ModelError, match=f"^{bare}: observation space .* does not match"):
        load_model("drive_straight", "dqn", bare)


@pytest.mark.parametrize(("args", "message"), [
    (["train", "fly", "--steps", "10"], "unknown agent 'fly'"),
    (["train", "drive_straight", "--algo", "ppo"], "unknown algo 'ppo'"),
    (["eval", "drive_straight", "--algo", "a2c"], "unknown algo 'a2c'"),
    (["eval", "left_turn", "--model", "/nonexistent/x.zip"], "model file not found"),
    (["eval", "left_turn", "--model", "/tmp"], "--model /tmp: is a directory, not a model file"),
    (["eval", "left_turn", "--first-seed", "-1"], "--first-seed: seed -1 is out of range"),
    (["eval", "left_turn", "--first-seed", str(2**32 - 5), "--episodes", "10"],
     "seed 4294967291 (with the 9 after it) is out of range: seeds are 0 .. 4294967295"),
    (["train", "left_turn", "--seed", "-1"], "--seed: seed -1 is out of range"),
    (["train", "left_turn", "--seed", "99999999999999999999"], "is out of range"),
    (["train", "left_turn", "--out", "/proc/version"], "cannot write /proc/version.zip: "),
    (["train", "left_turn", "--out", "/proc/x/y.zip"], "cannot write /proc/x/y.zip"),
    (["train", "left_turn", "--out", "/dev/null/m.zip"], "cannot write /dev/null/m.zip"),
    (["train", "left_turn", "--set", "foo=1"], "hyper-parameter 'foo' cannot be set for dqn"),
    (["train", "left_turn", "--set", "learning_rate"], "--set learning_rate: expected NAME="),
    (["train", "left_turn", "--set", "batch_size=6.5"], "'batch_size' is a whole number"),
    (["train", "left_turn", "--algo", "ddpg", "--set", "exploration_fraction=0.5"],
     "'exploration_fraction' cannot be set for ddpg"),
    (["train", "left_turn", "--algo", "ddpg", "--set", "n_steps=3"],
     "'n_steps' cannot be set for ddpg"),
    (["train", "left_turn", "--select-seed", str(2**32 - 50), "--select-every", "5"],
     "--select-seed: seed 4294967246 (with the 99 after it) is out of range"),
    (["train", "left_turn", "--select-seed", str(2**32 - 200), "--select-every", "5",
      "--select-episodes", "300"],
     "--select-seed: seed 4294967096 (with the 299 after it) is out of range"),
    (["eval"], "missing AGENT (or --chain A,B,...)"),
    (["eval", "left_turn", "--model-dir", "/tmp"], "--model-dir goes with --chain"),
    (["eval", "left_turn", "--chain", "left_turn,drive_straight"],
     "--chain names its agents: give no AGENT and no --model"),
    (["eval", "--chain", "left_turn,fly"], "unknown agent 'fly'"),
    (["eval", "--chain", "left_turn,right_turn"],
     "no town chain left_turn,right_turn; known: change_left_lane,drive_straight; "),
    (["eval", "--chain", "left_turn,drive_straight", "--model-dir", "/nonexistent"],
     "--model-dir /nonexistent: not a directory"),
    (["eval", "--chain", "left_turn,drive_straight", "--model-dir", "/proc"],
     "model file not found: /proc/left_turn_dqn.zip"),
])
def test_cli_bad_input_is_one_line_error(args: list[str], message: str) -> None:
    res = runner.invoke(app, args)
    assert res.exit_code == 2
    assert message in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_checkpoint_selection_keeps_the_best_on_validation_seeds(tmp_path: Path) -> None:
    """`--select-every`: each checkpoint is scored on `--select-episodes` seeds from 5000
    and the saved model is the best one, scored again the same way; `--set` reaches the
    learner."""
    out = tmp_path / "m.zip"
    res = runner.invoke(app, ["train", "change_right_lane", "--steps", "900", "--select-every",
                              "300", "--select-episodes", "40", "--out", str(out),
                              "--set", "learning_rate=0.0005", "--set", "n_steps=3"])
    assert res.exit_code == 0, res.output
    log = json.loads((tmp_path / "m.selection.json").read_text())
    assert [r["steps"] for r in log] == [300, 600, 900]
    assert {r["first_seed"] for r in log} == {5000} and {r["episodes"] for r in log} == {40}
    best = max(log, key=lambda r: (r["success_rate"], -r["collision_rate"], r["mean_return"]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an n-step model loads without SB3's false alarm
        model = load_model("change_right_lane", "dqn", out)
    assert model.learning_rate == 0.0005 and model.n_steps == 3
    again = evaluate(model, "change_right_lane", "dqn", 40, 5000)
    assert again.as_dict() | {"steps": best["steps"]} == best


def test_a_model_is_refused_for_another_agent_with_the_same_spaces(tmp_path: Path) -> None:
    """change_left_lane and change_right_lane DQNs share their spaces: the agent a model
    records when trained is what tells them apart, for eval, --init and the shipped ones."""
    out = tmp_path / "left.zip"
    train("change_left_lane", "dqn", 50, seed=0, out=out)
    assert load_model("change_left_lane", "dqn", out) is not None
    with pytest.raises(ModelError, match=f"^{out}: a change_left_lane model, not "
                                         "change_right_lane$"):
        load_model("change_right_lane", "dqn", out)
    res = runner.invoke(app, ["eval", "change_right_lane", "--model", str(out)])
    assert res.exit_code == 2
    assert res.stderr == f"error: {out}: a change_left_lane model, not change_right_lane\n"
    for agent, algo in models.shipped_models():
        assert load_model(agent, algo).__dict__[models.AGENT_KEY] == agent


@pytest.mark.parametrize("algo", ["dqn", "ddpg"])
def test_init_fine_tunes_from_the_given_networks(algo: str, tmp_path: Path) -> None:
    """`--init`: the learner starts from the model's networks, targets included (no
    update happens before learning_starts, so they come out unchanged), and they compete
    at step 0; a fresh learner of the same seed starts elsewhere."""
    start = tmp_path / "start.zip"
    train("change_left_lane", algo, 100, seed=4, out=start)
    out = tmp_path / "tuned.zip"
    res = runner.invoke(app, ["train", "change_left_lane", "--algo", algo, "--steps", "40",
                              "--seed", "9", "--init", str(start), "--out", str(out),
                              "--set", "learning_starts=1000", "--select-every", "20",
                              "--select-episodes", "3"])
    assert res.exit_code == 0, res.output
    log = json.loads((tmp_path / "tuned.selection.json").read_text())
    assert [r["steps"] for r in log] == [0, 20, 40]
    tuned = load_model("change_left_lane", algo, out).policy.state_dict()
    initial = load_model("change_left_lane", algo, start).policy.state_dict()
    assert tuned.keys() == initial.keys()
    assert all(torch.equal(tuned[k], initial[k]) for k in tuned)
    fresh = tmp_path / "fresh.zip"
    train("change_left_lane", algo, 40, seed=9, out=fresh, overrides={"learning_starts": 1000})
    other = load_model("change_left_lane", algo, fresh).policy.state_dict()
    assert not all(torch.equal(other[k], initial[k]) for k in other)
    res = runner.invoke(app, ["train", "drive_straight", "--algo", algo, "--init",
                              str(start), "--out", str(tmp_path / "x.zip")])
    assert res.exit_code == 2
    assert res.stderr == f"error: --init: {start}: a change_left_lane model, not drive_straight\n"
    assert not (tmp_path / "x.zip").exists()


def test_cli_train_out_directory_and_overwrite(tmp_path: Path) -> None:
    args = ["train", "change_left_lane", "--steps", "50", "--out", str(tmp_path)]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    saved = tmp_path / "change_left_lane_dqn.zip"
    said = res.stdout.splitlines()[-2:]  # after the progress bar
    assert said[0].startswith(f"saved {saved} (50 steps, seed 0, ")
    assert said[1] == f"  hprl eval change_left_lane --algo dqn --model {saved}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["change_left_lane_dqn.zip"]
    before = saved.read_bytes()
    res = runner.invoke(app, args)  # no silent overwrite
    assert res.exit_code == 2 and res.stderr == f"error: {saved} exists; pass --force to " \
        "overwrite it\n"
    assert saved.read_bytes() == before
    res = runner.invoke(app, [*args, "--force", "--seed", "3"])
    assert res.exit_code == 0, res.output
    assert saved.read_bytes() != before
    res = runner.invoke(app, ["train", "change_left_lane", "--steps", "50", "--out",
                              str(tmp_path / "bare")])  # SB3's habit, said aloud
    assert res.exit_code == 0 and f"saved {tmp_path / 'bare.zip'} " in res.stdout


def test_cli_module_imports_no_heavy_dependency() -> None:
    code = ("import sys, hprl.agents.cli, hprl.agents\n"
            "from hprl.agents import Control\n"
            "print([m for m in ('torch', 'stable_baselines3', 'highway_env') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == "[]"


def test_every_advertised_name_resolves() -> None:
    for name in agents.__all__:  # every advertised name resolves lazily
        getattr(agents, name)


def test_check_shipped_models_names_a_missing_file(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(models, "MODEL_DIR", tmp_path)
    with pytest.raises(ModelError, match=r"model file not found: .*drive_straight_dqn\.zip"):
        check_shipped_models(episodes=1)
