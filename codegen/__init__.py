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


def generate_all(spec: Spec, max_states: int = DEFAULT_MAX_STATES, shield: bool = False,
                 contracts: bool = False, shielded: list[str] | None = None) -> dict[str, str]:
    """File name -> content: the monitor module, a DOT file per property and, with
    `shield`, the shield module `<spec stem>_shield.py`, with `contracts` the contract
    stubs `<spec stem>_contracts.py` (both synthesise first, over the properties
    `shielded`, default all: a spec that cannot be shielded is a `CodegenError` with the
    reason)."""
    files = generate(spec, max_states)
    if shield or contracts:
        from hprl.shield import ShieldError, solve

        from .shield_module import generate_contracts, generate_shield

        try:
            game = solve(spec, shielded, max_states=max_states)
        except ShieldError as err:
            raise CodegenError(f"no shield: {err}") from None
        stem = module_name(spec).removesuffix("_monitor")
        if shield:
            files[f"{stem}_shield.py"] = generate_shield(spec, game)
        if contracts:
            files[f"{stem}_contracts.py"] = generate_contracts(spec, game)
    return files


def write(spec: Spec, out_dir: str | Path, max_states: int = DEFAULT_MAX_STATES,
          shield: bool = False, contracts: bool = False,
          shielded: list[str] | None = None) -> list[Path]:
    """Generate (every error happens before anything touches the disk), then write
    atomically. Returns the written paths."""
    return write_files(generate_all(spec, max_states, shield, contracts, shielded), out_dir)


__all__ = ["CodegenError", "generate", "generate_all", "write"]
