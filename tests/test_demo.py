"""`hprl demo` (README's first command) end to end: the spec, its monitors and shield, the
example trace, then a short campaign of the program P on the proved core and shield."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from hprl.cli import DEMO_SCENARIOS, app

ROOT = Path(__file__).resolve().parent.parent


def test_demo_runs_the_campaign_on_the_proved_core_and_shield(tmp_path: Path) -> None:
    proofs = tmp_path / "proofs"
    shutil.copytree(ROOT / "proofs", proofs, ignore=shutil.ignore_patterns("__proofs__"))
    refused = CliRunner().invoke(app, ["demo", "--episodes", "1", "-o", str(tmp_path / "o"),
                                       "--proofs", str(proofs)])
    assert refused.exit_code == 2 and "no passing proof" in refused.output, refused.output
    own = tmp_path / "tmp"  # this run's TMPDIR: another verifier on the machine has its own
    own.mkdir()
    subprocess.run([str(Path(sys.executable).parent / "hprl-verify"), str(proofs),
                    "--cache-dir", str(tmp_path / "cache")], check=True, timeout=1200,
                   capture_output=True, env={**os.environ, "TMPDIR": str(own)})
    res = CliRunner().invoke(app, ["demo", "--episodes", "1", "-o", str(tmp_path / "o"),
                                   "--proofs", str(proofs)])
    assert res.exit_code == 0, res.output
    sections = res.output.split("== ")
    assert [s.split(".")[0] for s in sections[1:5]] == ["1", "2", "3", "4"]
    five = next(i for i, s in enumerate(sections) if s.startswith("5. where the shield "))
    decided = sections[five + 1]  # its table and the two outcomes
    assert "  unshielded: collided" in decided, decided  # the shipped models, unshielded
    assert "  shielded: reached the goal; the shield changed" in decided, decided
    for name in DEMO_SCENARIOS:
        table = next(s for s in sections if s.startswith(f"{name}:"))
        for algo in ("dqn", "ddpg"):
            assert f"  {algo:<5} proved" in table and f"  {algo:<5} off" in table, table
    assert sections[-1].startswith("summary:")
    assert "0 monitor violations (as proved)" in sections[-1], sections[-1]
    assert (tmp_path / "o" / "driving_shield.py").is_file()
