"""`hprl run --backend ray`: the same jobs as Ray tasks give the same episodes as the local
backend, in job order; without Ray the CLI says how to install it (one line, exit 2).
One small Ray session for the module, its files under pytest's tmp folder."""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import ray
from typer.testing import CliRunner

from hprl.agents import backends, campaign
from hprl.cli import app

ROOT = Path(__file__).resolve().parent.parent
SETUP = campaign.Setup(ROOT / "specs" / "driving.ltl", ROOT / "proofs", require_proof=False)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    temp = tmp_path_factory.mktemp("ray")  # short: Ray's socket paths live under it
    ray.init(num_cpus=2, include_dashboard=False, _temp_dir=str(temp),
             object_store_memory=100 * 2**20, log_to_driver=False)
    yield
    ray.shutdown()


def test_ray_tasks_run_the_same_episodes_as_the_local_backend(
        cluster: None, monkeypatch: pytest.MonkeyPatch) -> None:
    def not_here(*args: object) -> None:
        raise AssertionError("an episode ran in the driver, not in a Ray worker")

    todo = campaign.jobs(["red_light_runner"], 2, 40_000, ["dqn"])
    seen: list[campaign.Job] = []
    started = time.perf_counter()
    with monkeypatch.context() as patch:  # the workers import campaign afresh: unpatched
        patch.setattr(campaign, "run_episode", not_here)
        remote = campaign.run(SETUP, todo, backends.ray_cluster(),
                              lambda r: seen.append(r.job), record=True)
    ray_s = time.perf_counter() - started
    started = time.perf_counter()
    local = campaign.run(SETUP, todo, backends.local(1))
    print(f"ray {ray_s:.1f} s, local (1 process) {time.perf_counter() - started:.1f} s")
    assert sorted(seen, key=todo.index) == todo  # progress once per job, as each finished
    assert [r.job for r in remote] == todo
    assert [dataclasses.replace(r.outcome, shield_seconds=0.0, trace=[]) for r in remote] == [
        dataclasses.replace(r.outcome, shield_seconds=0.0) for r in local]
    assert all(r.outcome.trace for r in remote)  # `record` reached the tasks
    assert len({r.outcome.steps for r in remote if r.job.shielded}) == 2  # two worlds
    assert ray.is_initialized()  # the backend leaves a session it did not start running


def test_hprl_run_without_ray_says_how_to_install_it(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails as if not installed
    out = CliRunner().invoke(app, ["run", "lead_braking", "--backend", "ray"])
    assert out.exit_code == 2, out.output
    [line] = out.output.strip().splitlines()
    assert line.startswith("--backend ray needs Ray") and line.endswith("pip install ray")
