"""Code generation: standalone monitor modules, and the emitter every generated module uses.

Every generated module goes through `emit` (safe names, Python source for atoms, atomic
writes); `monitor_module` writes the monitors. The shield's module is written by
`hprl.shield.module` with this emitter (the shield sits above codegen).
"""

from __future__ import annotations

from pathlib import Path

from hprl.ltl.spec import Spec
from hprl.monitors.construction import DEFAULT_MAX_STATES

from .emit import CodegenError, write_files
from .monitor_module import generate


def write(spec: Spec, out_dir: str | Path, max_states: int = DEFAULT_MAX_STATES) -> list[Path]:
    """Generate the monitor module and its drawings (every error happens before anything
    touches the disk), then write atomically. Returns the written paths."""
    return write_files(generate(spec, max_states), out_dir)


__all__ = ["CodegenError", "generate", "write"]
