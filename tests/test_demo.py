"""`hprl demo` (README's first command) end to end: the spec, its monitors and shield, the
example trace, and every shipped model, scene and town, loaded and run."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from hprl.agents.catalog import ALGO_NAMES, NAMES
from hprl.agents.models import shipped_models
from hprl.cli import app


def test_demo_loads_and_runs_every_shipped_model(tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["demo", "--episodes", "1", "-o", str(tmp_path)])
    assert res.exit_code == 0, res.output
    sections = res.output.split("== ")
    scenes, shielded, town = sections[4], sections[5], sections[6]
    for agent, algo in shipped_models():
        for section in (scenes, shielded):
            assert f"  {agent:<18} {algo:<5} success" in section, (agent, algo)
    shipped = shipped_models("town")
    assert shipped, "no town model shipped"
    for agent in NAMES:
        for algo in ALGO_NAMES:
            row = f"  {agent:<18} {algo:<5} success" in town
            assert row == ((agent, algo) in shipped), (agent, algo)
            assert (f"{agent} {algo}" in town.splitlines()[0]) != row
    assert (tmp_path / "driving_shield.py").is_file()
