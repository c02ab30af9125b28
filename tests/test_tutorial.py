"""docs/tutorial.md and docs/verify.md's quick start as a new user follows them: every file
a page shows is written, every command it shows is run in order, in a fresh folder, and
prints what the page says (`...` stands for any text: timings) with the exit status it says
(`# exit N`, else 0). The proof steps run real Nagini, cold (their own cache)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
FENCE = re.compile(r"^```(\w+)(?: file=(\S+))?\n(.*?)^```$", re.MULTILINE | re.DOTALL)


def steps(text: str) -> list[tuple[str, str, str]]:
    """("file", name, content) and ("run", command, expected output), in page order."""
    out = []
    for lang, name, body in FENCE.findall(text):
        if name:
            out.append(("file", name, body))
        elif lang == "console":
            for chunk in re.split(r"^\$ ", body, flags=re.MULTILINE)[1:]:
                command, _, expected = chunk.partition("\n")
                out.append(("run", command, expected))
    return out


def matches(expected: str, got: str) -> bool:
    pattern = ".*?".join(re.escape(part) for part in expected.split("..."))
    return re.fullmatch(pattern, got, re.DOTALL) is not None


@pytest.mark.parametrize(("page", "files", "commands"), [
    ("tutorial.md", ["thermostat.ltl", "trace.csv", "shield_demo.py"], 7),
    ("verify.md", ["brake.py"], 6),
])
def test_the_page_runs_as_written(page: str, files: list[str], commands: int,
                                  tmp_path: Path) -> None:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
           "HPRL_VERIFY_CACHE": str(tmp_path / "cache"), "TMPDIR": str(tmp_path / "tmp")}
    (tmp_path / "tmp").mkdir()
    work = tmp_path / "work"
    work.mkdir()
    done = steps((DOCS / page).read_text(encoding="utf-8"))
    assert [s[1] for s in done if s[0] == "file"] == files
    assert sum(s[0] == "run" for s in done) == commands
    for kind, what, content in done:
        if kind == "file":
            (work / what).write_text(content, encoding="utf-8")
            continue
        status = re.search(r"#\s*exit (\d+)\s*$", what)
        res = subprocess.run(["bash", "-c", what], cwd=work, env=env, capture_output=True,
                             text=True, timeout=900, check=False)
        got = res.stderr + res.stdout  # warnings come before what they concern
        assert res.returncode == (int(status[1]) if status else 0), (what, got)
        assert matches(content, got), f"$ {what}\n--- expected\n{content}--- got\n{got}"
