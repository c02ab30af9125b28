"""The shipped proofs hold under real Nagini, a weakened shield is refused, and a shield
is loaded only with a passing certificate for exactly its text."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from hprl.ltl import load_spec, parse_spec
from hprl.shield import Shield, ShieldError
from hprl.verify import certified

ROOT = Path(__file__).resolve().parent.parent
PROVED = ROOT / "proofs" / "generated"
SPEC = load_spec(ROOT / "specs" / "driving.ltl")


INTERACTING = ROOT / "tests" / "data" / "interacting.ltl"  # a region that is not a product


def test_shipped_proofs_hold_and_a_weakened_shield_is_refused(tmp_path: Path) -> None:
    tree, bad, other = tmp_path / "proofs", tmp_path / "mutant", tmp_path / "interacting"
    shutil.copytree(PROVED, tree)
    bad.mkdir()
    other.mkdir()
    # with a control no atom reads, which the non-product shield must send as proposed
    interacting = Shield.from_spec(parse_spec(INTERACTING.read_text() + "control k : bool\n",
                                              file=str(INTERACTING)))
    assert not interacting.game.is_product() and "met(" not in interacting.source
    assert "    Ensures(Result().control.k == proposed.k)\n" in interacting.source
    (other / "interacting_shield.py").write_text(interacting.source, encoding="utf-8")
    source = (PROVED / "driving_shield.py").read_text(encoding="utf-8")
    weak = source.replace("= Control(0.0, 1.0, 0.0)\n", "= Control(0.0, 0.9, 0.0)\n")
    assert weak != source
    (bad / "driving_shield.py").write_text(weak, encoding="utf-8")
    own = tmp_path / "tmp"  # this run's TMPDIR: another verifier on the machine has its own
    own.mkdir()
    out = subprocess.run([str(Path(sys.executable).parent / "hprl-verify"), str(tree), str(bad),
                          str(other), "--json", "--cache-dir", str(tmp_path / "cache")],
                         capture_output=True, text=True, timeout=1200, check=False,
                         env={**os.environ, "TMPDIR": str(own)})
    # (a fresh cache: the verifier runs.) The JVM's temporary files (ViperServer's
    # journal) went to a folder of its own, removed; so is the private copy of the modules
    assert [*own.glob("viperserver_journal_*.log"), *own.glob("hprl-viper-*")] == []
    assert [*(tmp_path / "cache").glob("stage-*")] == []
    records = [json.loads(line) for line in out.stdout.splitlines()]
    status = {str(Path(r["path"]).relative_to(tmp_path)): r["status"]
              for r in records if "path" in r}
    assert status == {"proofs/driving_contracts.py": "proved",
                      "proofs/driving_shield.py": "proved",
                      "interacting/interacting_shield.py": "proved",
                      "mutant/driving_shield.py": "failed"}, out.stderr
    assert out.returncode == 1
    assert "Postcondition of repair might not hold" in out.stdout + out.stderr
    assert certified(tree / "driving_shield.py") and not certified(bad / "driving_shield.py")

    shield = Shield.load(str(tree / "driving_shield.py"), SPEC)  # a str path too
    assert shield.source == source
    with pytest.raises(ShieldError, match="not the shield"):
        Shield.load(bad / "driving_shield.py", SPEC)
    unproved = tmp_path / "unproved"
    unproved.mkdir()
    shutil.copy(PROVED / "driving_shield.py", unproved / "driving_shield.py")
    with pytest.raises(ShieldError, match="no passing proof"):
        Shield.load(unproved / "driving_shield.py", SPEC)


def test_bmc_passes_the_shipped_shield_and_finds_the_weakened_one(tmp_path: Path) -> None:
    tree, bad = tmp_path / "proofs", tmp_path / "mutant"
    shutil.copytree(PROVED, tree)
    bad.mkdir()
    source = (PROVED / "driving_shield.py").read_text(encoding="utf-8")
    (bad / "driving_shield.py").write_text(
        source.replace("= Control(0.0, 1.0, 0.0)\n", "= Control(0.0, 0.9, 0.0)\n"),
        encoding="utf-8")
    unenforceable = tmp_path / "never_red.ltl"
    unenforceable.write_text("signal light : enum {red, green}\ncontrol brake : float\n"
                             "property never_red : G !(light == red)\n")
    hprl_verify = str(Path(sys.executable).parent / "hprl-verify")
    out = subprocess.run([hprl_verify, str(tree), "--bmc", "3", "--spec", str(tmp_path / "no.ltl")],
                         capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode == 2 and out.stdout == ""  # before any proof starts
    assert out.stderr.strip() == f"{tmp_path / 'no.ltl'}: error: cannot read spec: No such file " \
                                 "or directory"
    out = subprocess.run([hprl_verify, str(tree), "--bmc", "201"],
                         capture_output=True, text=True, timeout=60, check=False)
    assert (out.returncode, out.stdout, out.stderr) == (
        2, "", "--bmc 201: error: expected 1 to 200 steps\n")  # before any proof starts
    out = subprocess.run([hprl_verify, str(tree), "--bmc", "12"], cwd=ROOT,
                         capture_output=True, text=True, timeout=1200, check=False)
    assert out.returncode == 0, out.stdout + out.stderr  # specs/*.ltl by default
    assert f"{tree / 'driving_shield.py'}: bmc: no violation of red_light" in out.stdout
    junit = tmp_path / "bmc.xml"
    out = subprocess.run([hprl_verify, str(tree), str(bad), "--bmc", "12", "--spec",
                          str(ROOT / "specs" / "driving.ltl"), "--spec", str(unenforceable),
                          "--junit", str(junit)],
                         capture_output=True, text=True, timeout=1200, check=False)
    assert out.returncode == 1, out.stderr
    assert f"{tree / 'driving_shield.py'}: bmc: no violation of red_light" in out.stdout
    assert f"{bad / 'driving_shield.py'}: bmc: COUNTEREXAMPLE:" in out.stdout
    assert "  step 1: observe light=" in out.stdout and "; sent throttle=" in out.stdout
    bmc_cases = {(c.get("classname"), c.get("name")): c.find("failure") is not None
                 for c in ET.parse(junit).getroot().iter("testcase")
                 if (c.get("name") or "").startswith("bmc")}
    assert bmc_cases == {(str(tree / "driving_shield.py"), "bmc 12 steps"): False,
                         (str(bad / "driving_shield.py"), "bmc 12 steps"): True,
                         (str(unenforceable), "bmc: enforceable"): True}
    assert (f"{unenforceable}: bmc: COUNTEREXAMPLE: no shield can enforce "
            "never_red: the environment forces a violation whatever the controls: observe "
            "light == red") in out.stdout
    # a shield in an earlier generator's shape (no `repair`): one line, exit 2, no traceback
    earlier = tmp_path / "earlier"
    earlier.mkdir()
    (earlier / "driving_shield.py").write_text(source.replace("repair(", "choose("),
                                               encoding="utf-8")
    out = subprocess.run([hprl_verify, str(earlier), "--bmc", "3"], cwd=ROOT,
                         capture_output=True, text=True, timeout=1200, check=False)
    assert out.returncode == 2, out.stdout + out.stderr
    assert out.stderr.splitlines()[-1] == (
        f"{earlier / 'driving_shield.py'}: error: a shield of an earlier hprl-ltl (no "
        "repair()): regenerate it with `hprl-ltl compile --shield`")


def test_every_mutant_operator_is_killed_and_a_missing_contract_lets_one_survive(
        tmp_path: Path) -> None:
    """One mutant per operator through `hprl-verify --mutants` (the full run is in the
    docs); then the same flipped comparison against a shield without the contracts that
    restate the spec inline: Nagini proves it, so the run reports a survivor."""
    from hprl.mutants import OPERATORS

    tree = tmp_path / "proofs"
    shutil.copytree(PROVED, tree)
    junit = tmp_path / "mutants.xml"
    out = subprocess.run([str(Path(sys.executable).parent / "hprl-verify"), str(tree),
                          "--mutants", "--mutant-limit", "1", "--json", "--junit", str(junit)],
                         capture_output=True, text=True, timeout=1800, check=False)
    records = [json.loads(line) for line in out.stdout.splitlines()]
    mutants = [r for r in records if "mutant" in r]
    assert sorted(r["mutant"]["operator"] for r in mutants) == sorted(OPERATORS), out.stderr
    assert all(r["killed"] for r in mutants), [r for r in mutants if not r["killed"]]
    assert out.returncode == 0, out.stderr
    assert "mutants: 11 of 11 killed (100%)" in out.stderr
    cases = [c for c in ET.parse(junit).getroot().iter("testcase")
             if (c.get("name") or "").startswith("mutant ")]
    assert len(cases) == 11 and not any(c.find("failure") is not None for c in cases)
    assert "mutant flip-comparison in atom_0 line " in out.stderr  # names the method

    from hprl.mutants import run_mutants
    from hprl.nagini_env import default_venv, provisioned

    source = (PROVED / "driving_shield.py").read_text(encoding="utf-8")
    lines = source.splitlines(keepends=True)
    # the contracts that restate the spec are those over the obligations `active_<i>` and
    # `allowed` (which is written with them), the lemma `allowed_is_met` among them
    weak = "".join(x for x in lines if not (x.startswith("    Ensures(")
                                            and ("active_" in x or "allowed(" in x))
                   and not x.startswith("def allowed_is_met("))
    assert weak != source
    (tree / "driving_shield.py").write_text(weak, encoding="utf-8")
    outcomes = run_mutants([tree / "driving_shield.py"],
                           lambda: provisioned(default_venv(), None, lambda _: None),
                           operators=("flip-comparison",), limit=1)
    assert [(o.mutant.operator, o.killed, o.status.value) for o in outcomes] == \
        [("flip-comparison", False, "proved")]
