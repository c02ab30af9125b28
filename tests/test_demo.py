"""`hprl demo` (README's first command) end to end: the spec, its monitors and shield, the
example trace, and every shipped model loaded and run on the town, then behind the
shield."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from hprl.agents.models import shipped_models
from hprl.cli import app


def test_demo_loads_and_runs_every_shipped_model(tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["demo", "--episodes", "1", "-o", str(tmp_path)])
    assert res.exit_code == 0, res.output
    sections = res.output.split("== ")
    assert len(sections) == 6  # nothing before step 1, then steps 1-5: one world
    agents, shielded = sections[4], sections[5]
    assert "option env of the town" in agents.splitlines()[0]
    shipped = shipped_models()
    assert len(shipped) >= 10
    for agent, algo in shipped:
        for section in (agents, shielded):
            assert f"  {agent:<18} {algo:<5} success" in section, (agent, algo)
    assert shielded.count("violations 0") == len(shipped)
    assert (tmp_path / "driving_shield.py").is_file()
