"""`hprl-ltl check` as a user runs it: the installed console script, exit codes, output."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(BIN / "hprl-ltl"), *args], capture_output=True, text=True, timeout=120, check=False
    )


def test_check_shipped_spec() -> None:
    out = run("check", str(ROOT / "specs" / "driving.ltl"))
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert "5 properties" in lines[0]
    rows = {ln.split()[0]: ln.split()[1] for ln in lines[1:]}
    assert rows == {
        "red_light": "safety",
        "lon_distance": "safety",
        "lat_distance": "safety",
        "junction_priority": "safety",
        "lane_clearance": "safety",
    }
    assert "  red_light          safety     G((!T_red & X T_red) -> X(!T_red Rbar e_stop))" in (
        lines)  # as written; the normal form on request
    nnf = run("check", "--nnf", str(ROOT / "specs" / "driving.ltl"))
    assert "G((T_red | X !T_red) | X(!T_red Rbar e_stop))" in nnf.stdout


def test_check_reports_every_error_and_exits_2(tmp_path: Path) -> None:
    spec = tmp_path / "bad.ltl"
    spec.write_text("signal speed : float\nprop p := spede > 3\nproperty q : G(speed)\n")
    out = run("check", str(spec))
    assert out.returncode == 2
    assert out.stdout == ""
    headlines = [ln for ln in out.stderr.splitlines() if ": error: " in ln]
    assert headlines == [
        f"{spec}:2:11: error: unknown name 'spede'; did you mean 'speed'?",
        f"{spec}:3:16: error: a number used as operand of 'G'; compare it to get a truth value",
    ]


def test_check_missing_file() -> None:
    out = run("check", "/nonexistent/x.ltl")
    assert out.returncode == 2
    assert out.stderr.strip() == (
        "/nonexistent/x.ltl: error: cannot read spec: No such file or directory"
    )


def run_bin(name: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BIN / name), *args], capture_output=True, text=True,
                          timeout=120, check=False)


@pytest.mark.parametrize("name", ["hprl-ltl", "hprl", "hprl-verify"])
def test_help_and_version(name: str) -> None:
    for flag in ("-h", "--help"):
        out = run_bin(name, flag)
        assert out.returncode == 0 and "Usage: " in out.stdout, out.stderr
    out = run_bin(name, "--version")
    assert (out.returncode, out.stdout) == (0, "hprl 0.1.0\n"), out.stderr


# specs without a property: `check` says so (exit 0), `monitor` and `compile` refuse (exit 2)
EMPTY = ["", "  \n\n", "# only a comment\n", "signal a : bool\nprop p := a\n"]


@pytest.mark.parametrize("text", EMPTY)
def test_spec_without_property(tmp_path: Path, text: str) -> None:
    spec = tmp_path / "empty.ltl"
    spec.write_text(text)
    out = run("check", str(spec))
    assert out.returncode == 0 and out.stdout.endswith("0 properties\n")
    assert out.stderr == f"{spec}: warning: no property: nothing to monitor or compile\n"
    trace = ROOT / "specs" / "example_trace.csv"
    for args, doing in ((["monitor", str(spec), str(trace)], "monitor"),
                        (["compile", str(spec), "-o", str(tmp_path / "out")], "compile")):
        out = run(*args)
        assert out.returncode == 2 and out.stdout == ""
        assert out.stderr == f"{spec}: error: no property to {doing} (the spec declares none)\n"
    assert not (tmp_path / "out").exists()


def test_compile_replaces_its_own_stale_dot_files(tmp_path: Path) -> None:
    spec = tmp_path / "s.ltl"
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.dot").write_text("mine\n")
    spec.write_text("signal a : bool\nproperty one : G a\nproperty two : F a\n")
    assert run("compile", str(spec), "-o", str(out)).returncode == 0
    spec.write_text("signal a : bool\nproperty two : F a\n")
    res = run("compile", str(spec), "-o", str(out))
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in out.iterdir()) == ["notes.dot", "s_monitor.py",
                                                     "s_monitor.two.dot"]


def test_compile_into_an_existing_file(tmp_path: Path) -> None:
    target = tmp_path / "taken"
    target.write_text("x")
    out = run("compile", str(ROOT / "specs" / "driving.ltl"), "-o", str(target))
    assert out.returncode == 2
    assert out.stderr == f"{target}: error: output directory is an existing file\n"
    assert target.read_text() == "x" and sorted(tmp_path.iterdir()) == [target]


def test_long_names_and_long_normal_forms_are_cut(tmp_path: Path) -> None:
    name = "p" * 1_000_000
    spec = tmp_path / "long.ltl"
    chain = " <-> ".join(["a", "b"] * 12)  # its NNF prints 2**24 characters and more
    spec.write_text(f"signal a : bool\nsignal b : bool\nproperty {name} : G a\n"
                    f"property q : G({chain})\n")
    out = run("check", "--nnf", str(spec))
    assert out.returncode == 0, out.stderr
    assert len(out.stdout) < 1000 and "pppp...pppp" in out.stdout
    assert "(normal form longer than 2000 characters)" in out.stdout
    spec.write_text(f"signal {name} : bool\nproperty q : G {name}\n")
    out = run("check", str(spec))  # as written: cut in the middle
    assert out.returncode == 0 and len(out.stdout) < 2300 and "  G ppp" in out.stdout
    assert out.stdout.count("...") == 1 and out.stdout.endswith("ppp\n")
    spec.write_text(f"signal a : bool\nproperty q : G {name}\n")
    out = run("check", str(spec))
    assert out.returncode == 2 and len(out.stderr) < 1000, len(out.stderr)
    assert "unknown name 'pppp" in out.stderr


BIG = ("signal a : bool\nsignal b : bool\n"
       "property big : G(a -> " + "X " * 30 + "b)\n")  # about 2^30 states in all


def test_monitor_builds_states_on_the_fly_and_compile_stops_at_the_limit(
        tmp_path: Path) -> None:
    spec = tmp_path / "big.ltl"
    spec.write_text(BIG)
    trace = tmp_path / "t.csv"
    rows = ["a,b"] + [f"{int(i % 97 == 0 or i == 4990)},1" for i in range(5000)] + ["0,0"] * 40
    trace.write_text("\n".join(rows) + "\n")
    out = run("monitor", str(spec), str(trace))
    # b is 0 from step 5000 on: the a at step 4990 owes b at step 5020
    assert out.returncode == 1, out.stderr
    assert "big  violated   decided at step 5020" in out.stdout
    res = run("compile", str(spec), "-o", str(tmp_path / "gen"), "--max-states", "500")
    assert res.returncode == 2 and not (tmp_path / "gen").exists()
    assert res.stderr.strip() == (f"{spec}: error: property 'big': the tableau product needs "
                                  "more than 500 nodes; a generated module needs the whole "
                                  "automaton (raise --max-states)")
