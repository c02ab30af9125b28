"""Generated monitor modules: standalone, deterministic, safe, and equal to `Monitor`."""

from __future__ import annotations

import dataclasses
import importlib.util
import random
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest
from typer.testing import CliRunner

from hprl.cli import ltl_app
from hprl.codegen import CodegenError, generate, write
from hprl.codegen.emit import identifier
from hprl.ltl import load_spec, parse_spec
from hprl.ltl.parser import MAX_NESTING
from hprl.monitors import SpecMonitor

SPEC = str(Path(__file__).resolve().parent.parent / "specs" / "driving.ltl")


def load(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_cli_compile_is_deterministic(tmp_path: Path) -> None:
    runner = CliRunner()
    for out in ("a", "b"):
        res = runner.invoke(ltl_app, ["compile", SPEC, "-o", str(tmp_path / out)])
        assert res.exit_code == 0, res.output
    files = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert "driving_monitor.py" in files and "driving_monitor.red_light.dot" in files
    assert len(files) == 6
    for name in files:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    text = (tmp_path / "a" / "driving_monitor.py").read_text()
    assert load_spec(SPEC).sha256 in text.splitlines()[1]
    assert "import hprl" not in text and "from hprl" not in text


def test_module_runs_without_hprl_and_agrees(tmp_path: Path) -> None:
    spec = load_spec(SPEC)
    write(spec, tmp_path)
    # standalone: a bare interpreter with hprl made unimportable
    code = ("import sys; sys.modules['hprl'] = None; import driving_monitor as d; "
            "m = d.red_light(); "
            "print(m.step('green', 0.5, 0.0, 0.0), m.step('red', 0.5, 0.0, 0.0))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, check=True)
    assert out.stdout.split() == ["pending", "violated"]
    mod = load(tmp_path / "driving_monitor.py")
    rng = random.Random(1)
    gen, ref = mod.monitors(), SpecMonitor(spec)
    for _ in range(3000):
        row = dict(light=rng.choice(["red", "yellow", "green"]), speed=1.0,
                   dist_lead=rng.choice([5.0, 20.0]), lat_gap=rng.choice([0.5, 2.0]),
                   lane_change=rng.random() < 0.2, lane_change_away=rng.random() < 0.2,
                   in_junction=rng.random() < 0.2, priority_ego=1,
                   priority_other=rng.randint(0, 2), target_gap=rng.choice([5.0, 12.0]),
                   throttle=rng.choice([0.0, 0.5]), brake=rng.choice([0.0, 1.0]),
                   steer=rng.choice([0.0, 0.0, 0.1]))
        expected = ref.step(row)
        assert {n: m.step_row(row) for n, m in gen.items()} == {
            n: v.value for n, v in expected.items()}


BASE = "signal a : bool\nsignal x : float\nprop p := x > 1.0\n"


@pytest.mark.parametrize("name", ["self", "PROPERTIES", "monitors", "tuple", "print", "_x",
                                  "match", "None"])
def test_unsafe_names_are_refused(tmp_path: Path, name: str) -> None:
    with pytest.raises(CodegenError, match="cannot be used as a name"):
        identifier(name)
    # the checker refuses them first (tests/test_ltl_spec.py); a Spec built around it
    # still gets no module, and no partial output
    spec = parse_spec(BASE + "property ok : G(a -> p)\n", file=str(tmp_path / "s.ltl"))
    bad = dataclasses.replace(spec, properties={name: spec.properties["ok"]})
    with pytest.raises(CodegenError, match="cannot be used as a name"):
        generate(bad)
    with pytest.raises(CodegenError):
        write(bad, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    assert not list(tmp_path.glob(".out.tmp-*"))


def test_no_spec_text_is_pasted(tmp_path: Path) -> None:
    doc = '# """; import os; os.system("echo pwned") #\n'
    spec = parse_spec(BASE + doc + "property ok : G(a -> p)\n", file="we'ird name!.ltl")
    files = generate(spec)
    src = files["we_ird_name__monitor.py"]
    assert "pwned" not in src and "os.system" not in src
    compile(src, "gen.py", "exec")


def test_deepest_accepted_spec_compiles_and_imports(tmp_path: Path) -> None:
    """At the parser's nesting limit, propositions written out, the generated module stays
    within what Python's own parser takes (200 nested parentheses)."""
    half = MAX_NESTING // 2  # p: 30 '&', the comparison, 19 '+'; q: 50 '!' over p
    text = ("signal a : bool\nsignal x : float\n"
            f"prop p := {' & '.join(['a'] * 30)} & {' + '.join(['x'] * 20)} > 1\n"
            f"prop q := {'!(' * half}p{')' * half}\n"
            "property deep : q\n")
    spec = parse_spec(text, file=str(tmp_path / "deep.ltl"))
    write(spec, tmp_path)
    mod = load(tmp_path / "deep_monitor.py")
    expected = SpecMonitor(spec).step({"a": True, "x": 3.0})["deep"].value
    assert mod.deep().step(True, 3.0) == expected
