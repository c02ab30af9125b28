"""The package as users import it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def _python(code: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=120
    )


def test_import_hprl_is_light(tmp_path: Path) -> None:
    out = _python(
        "import sys, hprl\n"
        "m = hprl.compile_monitor('G(a -> X b)')\n"
        "print(m.step({'a': True, 'b': False}).value)\n"
        "heavy = ('torch', 'highway_env', 'stable_baselines3')\n"
        "print(sorted(k for k in heavy if k in sys.modules))",
        tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["pending", "[]"]


def test_no_generic_top_level_names(tmp_path: Path) -> None:
    for name in ("ltl", "monitors", "shield", "codegen", "agents", "specs"):
        out = _python(f"import {name}", tmp_path)
        assert "ModuleNotFoundError" in out.stderr, name


def test_typed_marker_is_shipped() -> None:
    import hprl

    assert (Path(hprl.__file__).parent / "py.typed").is_file()
