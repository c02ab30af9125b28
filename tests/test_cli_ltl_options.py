"""`hprl-ltl` as a user of ltlfilt or rtamt expects it: bare formulas (`-f`), stdin (`-`),
several specs, `check --json`, `monitor --property/--steps/--ignore-columns`, TSV traces,
`compile --shield` beside liveness properties, `--svg`; every bad input one line, exit 2."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hprl import compile_monitor
from hprl.cli import app, ltl_app, verify_app
from hprl.ltl import load_spec
from hprl.shield import Shield

ROOT = Path(__file__).resolve().parents[1]
DRIVING = str(ROOT / "specs" / "driving.ltl")
runner = CliRunner()

SPEC = """\
signal a : bool
control b : bool
control brake : bool
# b must answer a at the next step
property answer : G(a -> X(b))   # a comment after it
property once_a : F a
property brake_on_a : G(a ->  # over two lines
    brake)
"""
TRACE = "time,a,b,brake\n0.0,1,0,1\n0.1,0,1,0\n0.2,1,0,1\n0.3,0,0,0\n"


def ltl(*args: str, stdin: str | bytes | None = None) -> tuple[int, str, str]:
    res = runner.invoke(ltl_app, list(args), input=stdin)
    return res.exit_code, res.stdout, res.stderr


@pytest.fixture
def files(tmp_path: Path) -> dict[str, str]:
    (tmp_path / "s.ltl").write_text(SPEC)
    (tmp_path / "t.csv").write_text(TRACE)
    (tmp_path / "t.tsv").write_text(TRACE.replace(",", "\t"))
    return {"spec": str(tmp_path / "s.ltl"), "csv": str(tmp_path / "t.csv"),
            "tsv": str(tmp_path / "t.tsv"), "dir": str(tmp_path)}


def one_error(code: int, out: str, err: str) -> str:
    """The single error line of a refused call (exit 2, nothing on stdout)."""
    assert (code, out) == (2, ""), (code, out, err)
    assert len(err.strip().splitlines()) == 1, err
    return err.strip()


# -- check -----------------------------------------------------------------------------


def test_check_prints_formulas_as_written_with_counts_apart(files: dict[str, str]) -> None:
    code, out, _ = ltl("check", files["spec"])
    assert code == 0
    assert out.splitlines() == [
        f"{files['spec']}: ok, 1 signal, 2 controls, 0 propositions, 3 properties",
        "  answer      safety     G(a -> X(b))",
        "  once_a      co-safety  F a",
        "  brake_on_a  safety     G(a -> brake)",
    ]
    code, out, _ = ltl("check", files["spec"], "--nnf")
    assert code == 0 and "  answer      safety     G(!a | X b)" in out.splitlines()


def test_check_several_specs_stdin_and_formulas(files: dict[str, str]) -> None:
    one = "signal x : bool\nproperty p : G x\n"
    code, out, _ = ltl("check", files["spec"], "-", "-f", "G(c -> X d)", "-f", "F c",
                       stdin=one)
    assert code == 0
    lines = out.splitlines()
    assert "-: ok, 1 signal, 0 controls, 0 propositions, 1 property" in lines
    assert "-f: ok, 2 signals, 0 controls, 0 propositions, 2 properties" in lines
    assert lines[-2:] == ["  f1  safety     G(c -> X d)", "  f2  co-safety  F c"]
    # one bad spec among good ones: the good ones are still reported, exit 2
    code, out, err = ltl("check", files["spec"], "-f", "G(c => d)")
    assert code == 2 and out.startswith(f"{files['spec']}: ok")
    assert err.splitlines()[0] == "-f:1:5: error: unexpected '=>'; did you mean '->'?"


def test_check_json(files: dict[str, str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.ltl"
    bad.write_text("signal a : bool\nproperty p : G(a <=> a)\nproperty q : G spede\n")
    code, out, err = ltl("check", "--json", files["spec"], str(bad))
    assert code == 2 and err == ""
    good, wrong = (json.loads(line) for line in out.splitlines())
    assert good["ok"] and good["signals"] == ["a"] and good["controls"] == ["b", "brake"]
    assert good["properties"][2] == {"name": "brake_on_a", "line": 7, "text": "G(a -> brake)",
                                     "class": "safety", "atoms": ["a", "brake"]}
    assert wrong == {"spec": str(bad), "ok": False, "errors": [
        {"file": str(bad), "line": 2, "column": 18,
         "message": "unexpected '<=>'; did you mean '<->'?"},
        {"file": str(bad), "line": 3, "column": 16, "message": "unknown name 'spede'"}]}


@pytest.mark.parametrize(("args", "message"), [
    ((), "error: no spec: name a spec file, `-` for stdin, or give -f FORMULA"),
    (("-", "-"), "error: `-` (stdin) can be read once per call"),
    (("-f", "G(a & a > 3)"), "-f:1:3: error: 'a' cannot be an atom here: it is used both "
     "as a truth value and as a number"),
    (("-f", "G print"), "-f:1:3: error: 'print' cannot be an atom here: it is a Python builtin"),
    (("-f", "F a", "-f", "a && || b"), "-f:2:6: error: unexpected '||'"),
])
def test_check_bad_input_is_one_line(args: tuple[str, ...], message: str) -> None:
    code, out, err = ltl("check", *args, stdin="")
    assert code == 2 and out == "" and err.splitlines()[0].startswith(message), err


# -- monitor ---------------------------------------------------------------------------


def test_monitor_formula_reads_the_bool_columns_it_names(files: dict[str, str]) -> None:
    code, out, _ = ltl("monitor", "-f", "G(a -> X b)", files["csv"])  # time, brake unread
    assert code == 1
    assert out.splitlines()[:2] == [f"{files['csv']}: 4 steps, 1 property, 1 violated",
                                    "  f1  violated   decided at step 3"]


def test_monitor_steps_agree_with_stepping_a_monitor(files: dict[str, str]) -> None:
    code, out, _ = ltl("monitor", "-f", "G(a -> X b)", "-f", "F(a & b)", "--steps",
                       files["csv"])
    assert code == 1
    lines = out.splitlines()
    assert lines[0] == "step,property,verdict"
    got = [tuple(line.split(",")) for line in lines[1:]]
    rows = [dict(zip(["a", "b"], r.split(",")[1:3], strict=True)) for r in
            TRACE.splitlines()[1:]]
    monitors = {"f1": compile_monitor("G(a -> X b)"), "f2": compile_monitor("F(a & b)")}
    want = [(str(i), name, m.step({k: v == "1" for k, v in row.items()}).value)
            for i, row in enumerate(rows) for name, m in monitors.items()]
    assert got == want
    code, out, _ = ltl("monitor", "-f", "G(a -> X b)", "--steps", "--json", files["csv"])
    assert [json.loads(line) for line in out.splitlines()][-1] == {
        "step": 3, "property": "f1", "verdict": "violated"}


def test_monitor_property_ignore_columns_and_tsv(files: dict[str, str]) -> None:
    code, _, err = ltl("monitor", files["spec"], files["csv"])
    assert one_error(code, "", err) == (f"{files['csv']}: unknown column 'time' (not a signal "
                                        "of the spec)")
    for trace in (files["csv"], files["tsv"]):
        code, out, _ = ltl("monitor", files["spec"], trace, "--ignore-columns", "time",
                           "-p", "once_a", "--property", "brake_on_a")
        assert code == 0, out
        assert out.splitlines() == [f"{trace}: 4 steps, 2 properties, 0 violated",
                                    "  once_a      satisfied  decided at step 0",
                                    "  brake_on_a  pending    undecided after 4 steps"]
    code, out, _ = ltl("monitor", files["spec"], files["csv"], "--ignore-columns", "time")
    assert code == 1 and "  answer      violated   decided at step 3" in out


def test_monitor_spec_or_trace_from_stdin(files: dict[str, str]) -> None:
    rows = [json.dumps({"a": bool(i % 2), "b": True}) for i in range(3)]
    code, out, _ = ltl("monitor", "-f", "G(a -> X b)", "-", "--format", "jsonl",
                       stdin="\n".join(rows) + "\n")
    assert code == 0 and out.startswith("-: 3 steps, 1 property, 0 violated")
    code, out, _ = ltl("monitor", "-", files["csv"], "--ignore-columns", "time", stdin=SPEC)
    assert code == 1 and "  answer      violated   decided at step 3" in out  # the spec
    code, out, err = ltl("monitor", "-f", "G(a -> X b)", "-", stdin="a,b\n1,maybe\n")
    assert one_error(code, out, err) == ("-: line 2 (step 0), column 'b': expected bool "
                                         "(true/false/1/0), got 'maybe'")


@pytest.mark.parametrize(("args", "message"), [
    (["monitor", "SPEC"], "error: no trace: monitor takes a SPEC and a TRACE"),
    (["monitor", "-f", "G a"], "error: no trace: monitor takes a SPEC and a TRACE"),
    (["monitor", "SPEC", "CSV", "-p", "answr"], "<SPEC>: error: no property 'answr'; did you "
     "mean 'answer'?"),
    (["monitor", "SPEC", "CSV", "--ignore-columns", "time,a"], "<CSV>: column 'a' cannot be "
     "ignored: the spec's properties read it"),
    (["monitor", "SPEC", "CSV", "TSV", "--steps"], "error: --steps takes one trace"),
    (["monitor", "-", "-"], "error: `-` (stdin) can be read once per call"),
    (["monitor", "-f", "G a", "-", "--format", "xls"], "error: --format 'xls': expected csv, "
     "tsv, jsonl or parquet"),
    (["monitor", "SPEC", "-f", "G a", "CSV"], "error: give one spec: a spec file, `-`, or -f "
     "FORMULA"),
    (["compile", "SPEC", "SPEC"], "<SPEC>: error: another spec of this call also writes "
     "s_monitor.py"),
    (["compile", "SPEC", "--shield-properties", "once_a"], "<SPEC>: error: no shield: property "
     "'once_a' is not a safety property"),
    (["compile", "SPEC", "--shield-properties", "answer,nope"], "<SPEC>: error: no property "
     "'nope'; the spec has answer, once_a, brake_on_a"),
    (["compile", "-f", "F a", "--shield"], "-f: error: no safety property to shield"),
])
def test_bad_input_is_one_line(files: dict[str, str], args: list[str], message: str) -> None:
    names = {"SPEC": files["spec"], "CSV": files["csv"], "TSV": files["tsv"]}
    args = [names.get(a, a) for a in args] + ["-o", files["dir"] + "/out"] * (
        args[0] == "compile")
    for key, value in names.items():
        message = message.replace(f"<{key}>", value)
    code, out, err = ltl(*args, stdin="")
    assert one_error(code, out, err).startswith(message), err
    assert not Path(files["dir"], "out").exists()


# -- compile ---------------------------------------------------------------------------


def test_compile_shield_leaves_liveness_to_the_monitors(files: dict[str, str]) -> None:
    out_dir = Path(files["dir"]) / "gen"
    code, out, err = ltl("compile", files["spec"], "--shield", "--contracts", "-o", str(out_dir))
    assert code == 0, err
    assert err.splitlines() == [f"{files['spec']}: warning: property 'once_a' is not shielded "
                                "(a co-safety property, not safety): left to the monitors"]
    assert {Path(p).name for p in out.splitlines()} == {
        "s_monitor.py", "s_monitor.answer.dot", "s_monitor.once_a.dot",
        "s_monitor.brake_on_a.dot", "s_shield.py", "s_contracts.py"}
    spec = load_spec(files["spec"])
    shield = Shield.load(out_dir / "s_shield.py", spec, require_proof=False)
    assert shield.game.properties == ("answer", "brake_on_a")
    assert "once_a" in (out_dir / "s_monitor.py").read_text()
    code, _, err = ltl("compile", files["spec"], "--shield-properties", "brake_on_a",
                       "-o", str(out_dir))
    assert code == 0 and err == ""
    assert Shield.load(out_dir / "s_shield.py", spec, require_proof=False,
                       properties=["brake_on_a"]).game.properties == ("brake_on_a",)


def test_compile_formula_and_several_specs(files: dict[str, str], tmp_path: Path) -> None:
    code, out, _ = ltl("compile", "-f", "G(a -> X b)", files["spec"], DRIVING, "-o",
                       str(tmp_path))
    assert code == 0
    assert sorted(Path(p).name for p in out.splitlines() if p.endswith(".py")) == [
        "driving_monitor.py", "formula_monitor.py", "s_monitor.py"]
    assert "formula_monitor.f1.dot" in out
    bad = tmp_path / "bad.ltl"
    bad.write_text("signal a : bool\nproperty p : G(a => a)\n")
    code, out, err = ltl("compile", files["spec"], str(bad), "-o", str(tmp_path / "new"))
    assert (code, out) == (2, "") and err.startswith(f"{bad}:2:18: error: unexpected '=>'")
    assert not (tmp_path / "new").exists()  # one bad spec: nothing written


def test_shield_refusal_names_the_spec_once(tmp_path: Path) -> None:
    spec = tmp_path / "s.ltl"
    spec.write_text("signal a : bool\nsignal b : bool\nproperty p : G(a -> X b)\n")
    code, out, err = ltl("compile", str(spec), "--shield", "-o", str(tmp_path / "o"))
    line = one_error(code, out, err)
    assert line.startswith(f"{spec}: error: no shield: no shield can enforce p: ")
    assert line.count(str(spec)) == 1
    spec.write_text("signal a : bool\ncontrol brake : float [0, 1]\n"
                    "property p : G(a -> brake == 1.0)\nsafe p : brake = 0.5\n")
    code, out, err = ltl("compile", str(spec), "--shield", "-o", str(tmp_path / "o"))
    assert one_error(code, out, err) == (f"{spec}:4: error: no shield: safe p: brake = 0.5 "
                                         "can leave brake == 1.0 false, which p forbids in its "
                                         "monitor state 0 when a")


def test_compile_svg_needs_dot(files: dict[str, str], tmp_path: Path) -> None:
    res = runner.invoke(ltl_app, ["compile", files["spec"], "--svg", "-o", str(tmp_path / "o")],
                        env={"PATH": str(tmp_path)})
    assert one_error(res.exit_code, res.stdout, res.stderr) == (
        "error: --svg needs Graphviz's `dot` on PATH (install graphviz)")
    assert not (tmp_path / "o").exists()
    if shutil.which("dot") is None:
        pytest.skip("Graphviz is not installed")
    code, out, _ = ltl("compile", files["spec"], "--svg", "-o", str(tmp_path / "o"))
    svgs = [Path(p) for p in out.splitlines() if p.endswith(".svg")]
    assert code == 0 and len(svgs) == 3
    assert all(p.read_text().lstrip().startswith("<?xml") and "<svg" in p.read_text()
               for p in svgs)


# -- help ------------------------------------------------------------------------------


@pytest.mark.parametrize(("the_app", "args"), [
    (app, []), (app, ["ltl"]), (ltl_app, []), (ltl_app, ["check"]), (ltl_app, ["monitor"]),
    (ltl_app, ["compile"]), (app, ["demo"]), (app, ["train"]), (app, ["eval"]),
    (verify_app, []),
])
def test_help_keeps_phrases_whole(the_app: object, args: list[str]) -> None:
    res = runner.invoke(the_app, [*args, "-h"])  # type: ignore[arg-type]
    assert res.exit_code == 0
    usage, _, text = res.stdout.partition("\n\n")
    assert usage.startswith("Usage: ") and text.strip()
    for line in text.splitlines():  # no phrase cut short, none broken over a command list
        assert not line.endswith("..."), res.stdout
    for line in text.partition("Commands:\n")[2].splitlines():
        assert line.rstrip().endswith("."), res.stdout  # each command's help one sentence


def test_an_unproved_shield_says_run_hprl_verify_once(files: dict[str, str]) -> None:
    from hprl import ShieldError

    out_dir = Path(files["dir"]) / "gen"
    assert ltl("compile", files["spec"], "--shield", "-o", str(out_dir))[0] == 0
    with pytest.raises(ShieldError) as info:
        Shield.load(out_dir / "s_shield.py", load_spec(files["spec"]))
    message = str(info.value)
    assert message.startswith(f"{out_dir / 's_shield.py'}: no passing proof: ")
    assert message.count("hprl-verify") == 1, message


def test_the_drawings_in_the_docs_are_the_shipped_monitors(tmp_path: Path) -> None:
    """docs/img/driving_monitor.*.svg (docs/img/render_monitors.sh) show the monitors
    `compile` draws today: every label of each DOT file is text of its picture."""
    import html
    import re

    assert ltl("compile", DRIVING, "-o", str(tmp_path))[0] == 0
    dots = sorted(tmp_path.glob("driving_monitor.*.dot"))
    assert len(dots) == len(load_spec(DRIVING).properties)
    text = (ROOT / "docs" / "monitors.md").read_text(encoding="utf-8")
    for dot in dots:
        svg = ROOT / "docs" / "img" / dot.with_suffix(".svg").name
        assert f"(img/{svg.name})" in text, svg.name
        shown = {html.unescape(t) for t in re.findall(r">([^<>]+)</text>", svg.read_text())}
        labels = set(re.findall(r'label="([^"]*)"', dot.read_text()))
        assert labels <= shown, (svg.name, labels - shown)
