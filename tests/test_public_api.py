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


def test_import_from_the_folder_holding_a_checkout(tmp_path: Path) -> None:
    """Not the namespace-package trap: the checkout's root __init__.py is the package."""
    (tmp_path / "hprl").symlink_to(Path(__file__).resolve().parents[1])
    out = _python("import hprl, hprl.cli; print(hprl.parse_formula('a U b'), hprl.__version__)",
                  tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["a", "U", "b", "0.1.0"]


# library misuse: the wrong type is a TypeError, a bad value the tool's own error
def test_wrong_types_and_values() -> None:
    import pytest

    import hprl

    for bad in (123, None, b"a", ["a"]):
        with pytest.raises(TypeError, match="takes the formula's text"):
            hprl.parse_formula(bad)  # type: ignore[arg-type]
        with pytest.raises(TypeError, match="takes the spec's text"):
            hprl.parse_spec(bad)  # type: ignore[arg-type]
    with pytest.raises(hprl.SpecError, match="nested too deeply"):
        hprl.compile_monitor("X " * 450 + "a")


def test_spec_repr_is_short() -> None:
    import hprl

    spec = hprl.load_spec(Path(__file__).resolve().parents[1] / "specs" / "driving.ltl")
    text = repr(spec)
    assert len(text) < 200 and "5 properties" in text and "driving.ltl" in text, text


def test_layers_point_one_way() -> None:
    """ltl <- monitors <- codegen <- shield <- agents <- CLI: no module imports a layer
    above its own (read from the sources, so a lazy import inside a function counts too),
    with no exception: the control the shield returns is its own."""
    import ast

    root = Path(__file__).resolve().parent.parent
    above = {"ltl": {"monitors", "shield", "codegen", "agents"},
             "monitors": {"shield", "codegen", "agents"},
             "codegen": {"shield", "agents"}, "shield": {"agents"}}
    for layer, banned in above.items():
        for path in (root / layer).glob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
                for name in names:
                    parts = name.split(".")
                    assert not (parts[0] == "hprl" and len(parts) > 1 and parts[1] in banned), (
                        f"{path.name} imports {name}")


def test_every_input_error_is_an_hprl_error() -> None:
    from hprl import HprlError, SpecError
    from hprl.agents.models import ModelError
    from hprl.codegen import CodegenError
    from hprl.monitors import AtomLimitError, AutomatonError, SignalError, StateLimitError
    from hprl.monitors.trace import TraceError

    for cls in (SpecError, SignalError, TraceError, CodegenError, ModelError,
                StateLimitError, AtomLimitError, AutomatonError):
        assert issubclass(cls, HprlError), cls


def test_spec_splits_observations_and_controls() -> None:
    from hprl import load_spec

    spec = load_spec(Path(__file__).resolve().parent.parent / "specs" / "driving.ltl")
    assert list(spec.controls) == ["throttle", "brake", "steer"]
    assert set(spec.observations) | set(spec.controls) == set(spec.signals)
    assert not set(spec.observations) & set(spec.controls)


def test_the_errors_the_readme_names_are_top_level(tmp_path: Path) -> None:
    """`hprl.SignalError`, `hprl.TraceError`, `hprl.ShieldError` (and `check_trace`,
    `Shield`), the last ones loaded only when asked for; `dir()` lists the lazy names."""
    out = _python(
        "import sys, hprl, hprl.agents\n"
        "print('pyarrow' in sys.modules, 'z3' in sys.modules)\n"
        "from hprl.monitors.trace import TraceError, check_trace\n"
        "from hprl.shield import Shield, ShieldError\n"
        "from hprl.monitors import SignalError\n"
        "assert (hprl.TraceError, hprl.check_trace, hprl.Shield, hprl.ShieldError, "
        "hprl.SignalError) == (TraceError, check_trace, Shield, ShieldError, SignalError)\n"
        "assert all(issubclass(e, hprl.HprlError) for e in (TraceError, ShieldError))\n"
        "assert set(hprl.__all__) <= set(dir(hprl)), set(hprl.__all__) - set(dir(hprl))\n"
        "assert set(hprl.agents.__all__) <= set(dir(hprl.agents))\n"
        "print('torch' in sys.modules)",
        tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "False", "False"]
