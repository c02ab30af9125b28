"""`hprl-ltl check` as a user runs it: the installed console script, exit codes, output."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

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
    assert "G((T_red | X !T_red) | X(!T_red Rbar e_stop))" in out.stdout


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
