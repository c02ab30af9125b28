"""Proof certificates: `__proofs__/<module>.json` beside each proved module, a record of
what was verified, with what and under what; `certified(path)` checks one."""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

from hprl.nagini_env import NAGINI_VERSION
from hprl.verify.modules import (
    CERTIFICATE_DIR,
    Job,
    annotated,
    dependencies,
    module_options,
    sha256,
)
from hprl.verify.results import ModuleResult, Status

CERTIFICATE_FORMAT = "hprl-proof-certificate/2"


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write JSON so a reader never sees half a file (a killed run leaves none)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    part = path.with_name(f".{path.name}.{os.getpid()}.part")
    part.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    part.replace(path)


def certificate_path(module: Path) -> Path:
    """Where the certificate of `module` lives: `__proofs__/<stem>.json` beside it."""
    return module.parent / CERTIFICATE_DIR / f"{module.stem}.json"


def record_certificate(job: Job | None, result: ModuleResult, nagini: str,
                        prover: dict[str, str]) -> None:
    """A proved (or trusted) module gets a certificate of what was verified, with what,
    and what it assumes; any other outcome removes a stale one."""
    path = certificate_path(Path(result.path))
    if job is None or result.status not in (Status.PROVED, Status.TRUSTED):
        path.unlink(missing_ok=True)
        return
    here = job.module.path.resolve().parent
    write_json(path, {
        "format": CERTIFICATE_FORMAT, "module": job.module.path.name,
        "sha256": result.sha256, "imports": dependencies(job.module, job.imports),
        "requires": {os.path.relpath(p, here): sha for p, sha in job.requires().items()},
        "nagini": nagini, "provers": prover, "options": module_options(job.module.source),
        "status": result.status.value, "seconds": result.seconds,
        "trusted": [t.render(job.module.path.name) for t in result.trusted],
        "obligations": [asdict(o) for o in result.obligations]})


def certificate_problem(module: str | os.PathLike[str], allow_trusted: bool = False,
                        _seen: frozenset[Path] = frozenset()) -> str | None:
    """Why `module` has no passing certificate (None when it has one): the certificate must
    name this content's sha256, Nagini 1.3.1, hprl's options, every obligation proved, no
    trusted construct (unless `allow_trusted`), the current sha256 of each module it
    imported, and each annotated module it imports must have a passing certificate."""
    module = Path(module)
    path = certificate_path(module)
    try:
        cert = json.loads(path.read_text())
        source = module.read_bytes()
    except FileNotFoundError:
        if not module.is_file():
            return f"{module}: no such file"
        if not annotated(module.read_bytes()):  # hprl-verify would refuse it: say why
            return (f"{module}: not a Nagini-annotated module (it does not import "
                    "nagini_contracts), so there is no proof to certify")
        return (f"{path}: no such file: `hprl-verify {module}` has not proved this module "
                "(it writes the certificate only when every obligation is proved, and a "
                "failed proof removes it)")
    except (OSError, ValueError) as err:
        return f"{path}: unreadable certificate: {err}"
    if not isinstance(cert, dict) or cert.get("format") != CERTIFICATE_FORMAT:
        return f"{path}: not a {CERTIFICATE_FORMAT} certificate"
    trusted = list(cert.get("trusted") or [])
    checks = [
        (cert.get("sha256") == sha256(source), "the module changed since it was proved"),
        (cert.get("nagini") == NAGINI_VERSION, f"not proved with Nagini {NAGINI_VERSION}"),
        (cert.get("options") == module_options(source), "proved with other options"),
        (cert.get("status") in (Status.PROVED.value, Status.TRUSTED.value)
         and all(o.get("status") == "proved" for o in cert.get("obligations", [])),
         "not every obligation proved"),
        (allow_trusted or not trusted, f"proved under {len(trusted)} trusted construct(s): "
                                       f"{'; '.join(map(str, trusted))}"),
    ]
    for name, sha in dict(cert.get("imports") or {}).items():
        dep = module.parent / name
        checks.append((dep.is_file() and sha256(dep.read_bytes()) == sha,
                       f"imported module {name} changed since the proof"))
    for ok, why in checks:
        if not ok:
            return f"{path}: {why}"
    seen = _seen | {module.resolve()}
    for name in dict(cert.get("requires") or {}):
        dep = module.parent / name
        problem = None if dep.resolve() in seen else certificate_problem(dep, allow_trusted,
                                                                         seen)
        if problem is not None:
            return f"{path}: imported module {name} is not proved: {problem}"
    return None


def certified(module: str | os.PathLike[str], allow_trusted: bool = False) -> bool:
    """True when `module` (its current content) has a passing proof certificate, as do
    the annotated modules it imports; a proof under trusted constructs passes only with
    `allow_trusted`."""
    return certificate_problem(module, allow_trusted) is None
