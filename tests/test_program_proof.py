"""The program's decision core is proved by real Nagini against the spec's contracts, a
core that would trigger a turn at red is refused, and only the proved text runs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

from hprl.agents.program.core import CORE_FILE, ProgramError, load_core
from hprl.ltl import load_spec

ROOT = Path(__file__).resolve().parent.parent
SPEC = load_spec(ROOT / "specs" / "driving.ltl")


def test_the_core_is_proved_and_a_core_that_goes_at_red_is_not(tmp_path: Path) -> None:
    tree, bad = tmp_path / "proofs", tmp_path / "mutant"
    for folder in (tree, bad):
        (folder / "generated").mkdir(parents=True)
        shutil.copy(ROOT / "proofs" / "generated" / "driving_contracts.py",
                    folder / "generated")
    source = (ROOT / "proofs" / CORE_FILE).read_text(encoding="utf-8")
    (tree / CORE_FILE).write_text(source, encoding="utf-8")
    weak = source.replace("return not atom_6(o) and not (atom_3(o) and atom_10(o))",
                          "return not (atom_3(o) and atom_10(o))")
    assert weak != source
    (bad / CORE_FILE).write_text(weak, encoding="utf-8")
    own = tmp_path / "tmp"  # this run's TMPDIR: another verifier on the machine has its own
    own.mkdir()
    out = subprocess.run([str(Path(sys.executable).parent / "hprl-verify"), str(tree),
                          str(bad), "--json", "--cache-dir", str(tmp_path / "cache")],
                         capture_output=True, text=True, timeout=1200, check=False,
                         env={**os.environ, "TMPDIR": str(own)})
    status = {str(Path(r["path"]).relative_to(tmp_path)): r["status"]
              for r in map(json.loads, out.stdout.splitlines()) if "path" in r}
    assert status == {"proofs/generated/driving_contracts.py": "proved",
                      "proofs/program_core.py": "proved",
                      "mutant/generated/driving_contracts.py": "proved",
                      "mutant/program_core.py": "failed"}, out.stdout + out.stderr
    assert "Postcondition of junction_step might not hold" in out.stdout
    core = load_core(tree, SPEC)  # proved: it runs
    assert core.junction_step(core.WAIT, True, *_red_at_the_line(core)) == core.WAIT
    with pytest.raises(ProgramError, match="no passing proof"):
        load_core(bad, SPEC)
    (tree / CORE_FILE).write_text(source + "\n", encoding="utf-8")  # not the proved text
    with pytest.raises(ProgramError, match="changed since it was proved"):
        load_core(tree, SPEC)


def _red_at_the_line(core: ModuleType) -> tuple[object, object, object]:
    """(monitor state, observation at a red light, a moving control) in the core's
    contract types (the light enum's red is 0)."""
    observation = core.Observation(0, 0.0, 200.0, 200.0, False, False, False, 0, 0, 200.0)
    return core.State(0, 0, 0, 0, 0), observation, core.Control(0.5, 0.0, 0.0)
