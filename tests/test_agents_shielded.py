"""Agents behind the shield on the town: the wrapper keeps a reckless driver within the
spec, a shipped agent drives behind it, and docs/agents.md's shielded-env example runs."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from hprl.agents.models import load_model
from hprl.agents.shielded import run_shielded
from hprl.agents.town.env import TownEnv
from hprl.agents.town.world import TownTraffic
from hprl.ltl.spec import load_spec
from hprl.monitors import SpecMonitor, Verdict
from hprl.shield import Shield, ShieldWrapper, UnprovedShieldWarning

ROOT = Path(__file__).resolve().parent.parent
SPEC = load_spec(str(ROOT / "specs" / "driving.ltl"))


def _shield() -> Shield:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnprovedShieldWarning)
        return Shield.from_spec(SPEC)


def test_wrapper_keeps_a_reckless_driver_within_the_spec() -> None:
    """The ego at 10 m/s on the link with a stopped car 30 m ahead, and a policy that
    floors it: through the shield no property is ever violated, the car stops short of
    the obstacle, and the interventions are reported."""
    env = TownEnv(config={"route": ("S.w", "U.e"), "start_s": 5.0, "start_speed": 10.0})
    wrapped = ShieldWrapper(env, _shield(), observe=env.spec_signals)
    wrapped.reset(seed=3)
    ego = env.ego
    s = ego.lane.local_coordinates(ego.position)[0]
    ahead = env.road.add(TownTraffic, ego.route_plan, s + ego.LENGTH + 30.0, 0.0,
                         leg=ego.leg, target_speed=0.0)
    monitor = SpecMonitor(SPEC)
    reasons: set[str] = set()
    for _ in range(60):
        row = {k: v for k, v in env.spec_signals().items() if k in SPEC.observations}
        _, _, terminated, truncated, info = wrapped.step(np.array([1.0, 0.0]))
        reasons.update(info["shield"]["interventions"])
        sent = info["shield"]["sent"]
        verdicts = monitor.step({**row, "throttle": sent.throttle, "brake": sent.brake,
                                 "steer": sent.steer})
        assert Verdict.VIOLATED not in verdicts.values(), (row, sent)
        assert not info["crashed"], row
        if terminated or truncated:
            break
    assert wrapped.interventions > 0 and "lon_distance" in reasons
    assert ego.speed == 0.0 and not ahead.crashed


def test_a_shipped_agent_drives_behind_the_shield() -> None:
    r = run_shielded(load_model("left_turn", "ddpg"), "left_turn", "ddpg", SPEC, _shield(),
                     episodes=2, first_seed=10_000)
    assert r.steps > 10 and r.violations == 0 and r.collision_rate == 0.0
    assert r.success_rate == 1.0 and r.timeouts == 0


def test_the_docs_shielded_env_example_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    """The docs' example of `make_env(name, algo, shield=...)`, run as written from the
    repository root: the agent's episode ends and the shield's decision is reported."""
    text = (ROOT / "docs" / "agents.md").read_text(encoding="utf-8")
    [code] = [block for block in re.findall(r"```python\n(.*?)```", text, re.S)
              if "shield=" in block]
    monkeypatch.chdir(ROOT)
    scope: dict[str, object] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnprovedShieldWarning)
        exec(compile(code, "docs/agents.md", "exec"), scope)
    info = scope["info"]
    assert isinstance(info, dict) and "shield" in info
    assert {"interventions", "proposed", "sent"} <= set(info["shield"])
