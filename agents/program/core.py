"""The program's proved parts, loaded as proved: the decision core `proofs/program_core.py`
and the generated shield `proofs/generated/<spec>_shield.py`.

What runs is what was proved: each file's bytes are read once, checked against its
`hprl-verify` certificate (the certificate names those bytes' sha256 and those of the
contracts the core imports), and those bytes are what runs. The contracts the core was
proved against must be the ones the spec generates, so a core proved against another
spec does not run for this one. With `require_proof=False` the same text runs without
the certificate check (and the shield with `Shield.from_spec`'s warning); the campaign
labels such runs "unproved".
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from hprl.codegen.monitor_module import module_name
from hprl.ltl.errors import HprlError
from hprl.ltl.spec import Spec
from hprl.shield import Shield
from hprl.shield.module import shield_files
from hprl.shield.runtime import load_source

CORE_FILE = "program_core.py"
GENERATED = "generated"


class ProgramError(HprlError, ValueError):
    """The program's proved parts are missing, unproved or not this spec's."""


def spec_stem(spec: Spec) -> str:
    """`driving` for specs/driving.ltl: the stem of its generated modules."""
    return module_name(spec).removesuffix("_monitor")


def _certified_bytes(path: Path, require_proof: bool) -> tuple[bytes, dict[str, Any]]:
    """The file's bytes, read once, and (with `require_proof`) its passing certificate,
    which names those bytes ({} without)."""
    try:
        data = path.read_bytes()
    except OSError as err:
        raise ProgramError(f"{path}: cannot read: {err.strerror or err}") from None
    if not require_proof:
        return data, {}
    from hprl.verify import certificate_path, certificate_problem

    if problem := certificate_problem(path):
        raise ProgramError(f"{path}: no passing proof: {problem}")
    cert: dict[str, Any] = json.loads(certificate_path(path).read_text())
    if cert.get("sha256") != hashlib.sha256(data).hexdigest():
        raise ProgramError(f"{path}: changed while it was checked; run again")
    return data, cert


def load_core(proofs: Path, spec: Spec, require_proof: bool = True) -> ModuleType:
    """Run `proofs/program_core.py` with the contracts it was proved against, which must
    be the spec's generated contracts (`hprl-ltl compile --contracts`)."""
    core_path = proofs / CORE_FILE
    core, certificate = _certified_bytes(core_path, require_proof)
    name = f"{spec_stem(spec)}_contracts"
    contracts_path = proofs / GENERATED / f"{name}.py"
    contracts, _ = _certified_bytes(contracts_path, require_proof)
    expected = shield_files(spec, shield=False, contracts=True)[f"{name}.py"]
    if contracts.decode("utf-8") != expected:
        raise ProgramError(f"{contracts_path}: not the contracts {spec.file} generates "
                           f"(regenerate with `hprl-ltl compile {spec.file} --shield "
                           f"--contracts -o {proofs / GENERATED}`)")
    if require_proof:
        imports = certificate.get("imports") or {}
        if imports.get(f"{GENERATED}/{name}.py") != hashlib.sha256(contracts).hexdigest():
            raise ProgramError(f"{core_path}: its proof is not over {contracts_path}")
    package = ModuleType(GENERATED)
    package.__path__ = []
    modules = {GENERATED: package, f"{GENERATED}.{name}": load_source(
        contracts.decode("utf-8"), name)}
    saved = {key: sys.modules.get(key) for key in modules}
    sys.modules.update(modules)  # the core's `from generated.<name> import ...`
    try:
        return load_source(core.decode("utf-8"), "program_core")
    finally:
        for key, module in saved.items():
            if module is None:
                sys.modules.pop(key, None)
            else:
                sys.modules[key] = module


def load_shield(proofs: Path, spec: Spec, require_proof: bool = True) -> Shield:
    """The spec's shield from `proofs/generated/`, proved (`Shield.load`), or the same
    text synthesised and run unproved."""
    if not require_proof:
        return Shield.from_spec(spec)
    path = proofs / GENERATED / f"{spec_stem(spec)}_shield.py"
    return Shield.load(path, spec, require_proof=True)
