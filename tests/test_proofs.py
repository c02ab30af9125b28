"""The shipped proofs hold under real Nagini, a weakened shield is refused, and a shield
is loaded only with a passing certificate for exactly its text."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hprl.ltl import load_spec
from hprl.shield import Shield, ShieldError
from hprl.verify import certified

ROOT = Path(__file__).resolve().parent.parent
PROVED = ROOT / "proofs" / "generated"
SPEC = load_spec(ROOT / "specs" / "driving.ltl")


def test_shipped_proofs_hold_and_a_weakened_shield_is_refused(tmp_path: Path) -> None:
    tree, bad = tmp_path / "proofs", tmp_path / "mutant"
    shutil.copytree(PROVED, tree)
    bad.mkdir()
    source = (PROVED / "driving_shield.py").read_text(encoding="utf-8")
    weak = source.replace("r2 = Control(0.0, 1.0, 0.0)", "r2 = Control(0.0, 0.9, 0.0)")
    assert weak != source
    (bad / "driving_shield.py").write_text(weak, encoding="utf-8")
    out = subprocess.run([str(Path(sys.executable).parent / "hprl-verify"), str(tree), str(bad),
                          "--json"], capture_output=True, text=True, timeout=1200, check=False)
    records = [json.loads(line) for line in out.stdout.splitlines()]
    status = {str(Path(r["path"]).relative_to(tmp_path)): r["status"]
              for r in records if "path" in r}
    assert status == {"proofs/driving_contracts.py": "proved",
                      "proofs/driving_shield.py": "proved",
                      "mutant/driving_shield.py": "failed"}, out.stderr
    assert out.returncode == 1
    assert "Postcondition of check_functional_safety might not hold" in out.stdout + out.stderr
    assert certified(tree / "driving_shield.py") and not certified(bad / "driving_shield.py")

    shield = Shield.load(tree / "driving_shield.py", SPEC)
    assert shield.source == source
    with pytest.raises(ShieldError, match="not the shield"):
        Shield.load(bad / "driving_shield.py", SPEC)
    unproved = tmp_path / "unproved"
    unproved.mkdir()
    shutil.copy(PROVED / "driving_shield.py", unproved / "driving_shield.py")
    with pytest.raises(ShieldError, match="no passing proof"):
        Shield.load(unproved / "driving_shield.py", SPEC)
