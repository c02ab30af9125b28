"""Code generation: standalone monitor modules and the Nagini-proved shield module.

Every generated module goes through `emit` (safe names, Python source for atoms, atomic
writes); `monitor_module` writes the monitors, `shield_module` the shield.
"""

from __future__ import annotations

from pathlib import Path

from hprl.ltl.spec import Spec
from hprl.monitors.construction import DEFAULT_MAX_STATES

from .emit import CodegenError, write_files
from .monitor_module import generate, module_name


def generate_all(spec: Spec, max_states: int = DEFAULT_MAX_STATES,
                 shield: bool = False) -> dict[str, str]:
    """File name -> content: the monitor module, a DOT file per property and, with
    `shield`, the shield module `<spec stem>_shield.py` (synthesised first: a spec that
    cannot be shielded is a `CodegenError` with the reason)."""
    files = generate(spec, max_states)
    if shield:
        from hprl.shield import ShieldError, solve

        from .shield_module import generate_shield

        try:
            game = solve(spec, max_states=max_states)
        except ShieldError as err:
            raise CodegenError(f"no shield: {err}") from None
        files[f"{shield_module_name(spec)}.py"] = generate_shield(spec, game)
    return files


def shield_module_name(spec: Spec) -> str:
    return module_name(spec).removesuffix("_monitor") + "_shield"


def write(spec: Spec, out_dir: str | Path, max_states: int = DEFAULT_MAX_STATES,
          shield: bool = False) -> list[Path]:
    """Generate (every error happens before anything touches the disk), then write
    atomically. Returns the written paths."""
    return write_files(generate_all(spec, max_states, shield), out_dir)


__all__ = ["CodegenError", "generate", "generate_all", "shield_module_name", "write"]
