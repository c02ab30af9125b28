"""Nagini's own environment: found or provisioned on first use, behind a process boundary.

Nagini 1.3.1 needs Python 3.12+ and pins z3-solver 4.8.7 and mypy 1.5 (they clash with
hprl's), so it lives in a venv of its own, created from `hprl/nagini-requirements.txt`.
Its default place is `.venv-nagini/` at the checkout's root (git-ignored), or
`~/.cache/hprl/venv-nagini` for an installed hprl; `HPRL_NAGINI_VENV` overrides both.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hprl.ltl.errors import HprlError

REQUIREMENTS = Path(__file__).with_name("nagini-requirements.txt")
SERVER = Path(__file__).with_name("nagini_server.py")
NAGINI_VERSION = "1.3.1"  # as pinned in nagini-requirements.txt
MIN_PYTHON = (3, 12)  # nagini 1.3.1's requires-python
_STAMP = ".hprl-provisioned"  # written last: a venv without it is half-built, rebuilt
_PYTHON_NAMES = ("python3.12", "python3.13", "python3.14", "python3")  # 3.12: as measured


class VerifySetupError(HprlError):
    """Nagini cannot run here (no Python 3.12+, no Java, a broken install): exit 2."""


@dataclass(frozen=True)
class NaginiInstall:
    """A Python interpreter with Nagini importable, and Nagini's version."""

    python: Path
    version: str


def home() -> Path:
    """Where hprl keeps what it builds for verification: the checkout's root when hprl runs
    from one (editable install), else a per-user cache."""
    root = Path(__file__).resolve().parent.parent
    if (root / "pyproject.toml").is_file() and (root / "hprl").is_dir():
        return root
    return Path.home() / ".cache" / "hprl"


def default_venv() -> Path:
    """The venv `hprl-verify` provisions, unless `--nagini` names an install."""
    given = os.environ.get("HPRL_NAGINI_VENV")
    if given:
        return Path(given)
    return home() / ".venv-nagini"


def _python_version(python: str) -> tuple[int, int] | None:
    """(major, minor) of an interpreter, None when it does not run (a pyenv shim for a
    version that is not selected fails this way)."""
    try:
        done = subprocess.run([python, "-c", "import sys; print(*sys.version_info[:2])"],
                              capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    parts = done.stdout.split()
    if done.returncode != 0 or len(parts) != 2:
        return None
    return int(parts[0]), int(parts[1])


def find_python(given: str | None) -> Path:
    """`given`, or the first Python 3.12+ on PATH, then under pyenv's versions."""
    need = ".".join(map(str, MIN_PYTHON))
    if given is not None:
        found = _python_version(given)
        if found is None:
            raise VerifySetupError(f"--python {given}: error: not a Python interpreter that runs")
        if found < MIN_PYTHON:
            raise VerifySetupError(f"--python {given}: error: is Python {found[0]}.{found[1]}; "
                                   f"Nagini 1.3.1 needs Python {need}+")
        return Path(given)
    candidates = [p for name in _PYTHON_NAMES if (p := shutil.which(name))]
    pyenv = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    candidates += [str(p) for p in sorted(pyenv.glob("3.*/bin/python3"))]
    for python in candidates:
        found = _python_version(python)
        if found is not None and found >= MIN_PYTHON:
            return Path(python)
    raise VerifySetupError(
        f"error: Nagini 1.3.1 needs Python {need}+, found none on PATH or under {pyenv}: "
        f"install one (e.g. `pyenv install 3.12`) or pass --python PY")


def _java() -> Path | None:
    """The `java` whose JVM JPype starts: $JAVA_HOME's, else the one on PATH."""
    java_home = os.environ.get("JAVA_HOME")
    if java_home and (Path(java_home) / "bin" / "java").is_file():
        return Path(java_home) / "bin" / "java"
    found = shutil.which("java")
    return Path(found) if found else None


def z3_path(install: NaginiInstall) -> Path:
    """The z3 Nagini's Silicon runs: $Z3_EXE, else the one installed beside Nagini's
    python (Nagini's own lookup, `config._get_z3_path`, as the server runs it)."""
    given = os.environ.get("Z3_EXE")
    return Path(given) if given else install.python.parent / "z3"


def provers(install: NaginiInstall) -> dict[str, str]:
    """What the proofs trust besides Nagini: the z3 binary (resolved path, sha256 and
    `--version`) and the JVM (`java -version`). Part of the cache key, the certificate
    and the warm verifier's key: a result is never reused under another prover."""
    check_java()
    check_z3(install)
    z3 = z3_path(install).resolve()
    java = _java()
    assert java is not None  # check_java
    try:
        z3_version = subprocess.run([str(z3), "--version"], capture_output=True, text=True,
                                    timeout=30, check=False).stdout.strip()
        java_version = subprocess.run([str(java), "-version"], capture_output=True, text=True,
                                      timeout=30, check=False).stderr.strip()
    except (OSError, subprocess.TimeoutExpired) as err:
        raise VerifySetupError(f"error: cannot run the prover: {err}") from None
    return {"z3": str(z3), "z3_sha256": hashlib.sha256(z3.read_bytes()).hexdigest(),
            "z3_version": z3_version, "java": str(java.resolve()),
            "java_version": "; ".join(java_version.splitlines())}


def check_java() -> None:
    """Nagini's Viper backends run on a JVM, which JPype finds through $JAVA_HOME or the
    `java` on PATH: say how to get one before starting it."""
    if _java() is None:
        raise VerifySetupError(
            "error: Java not found on PATH or in $JAVA_HOME (Nagini's Viper backends need "
            "Java 11+): install a JDK, e.g. `apt-get install openjdk-17-jre-headless`")


def check_z3(install: NaginiInstall) -> None:
    """Nagini's Silicon runs the z3 named by $Z3_EXE when it is set, else its own; a wrong
    one would only show as a verifier error per module, with the reason in ViperServer's
    journal."""
    z3 = z3_path(install)
    if not (z3.is_file() and os.access(z3, os.X_OK)):
        where = f"Z3_EXE={z3}" if os.environ.get("Z3_EXE") else f"{z3}"
        raise VerifySetupError(
            f"error: {where} is not an executable file (the prover Nagini's Silicon "
            f"runs): fix it, or unset Z3_EXE to use the z3 installed with Nagini")


def _requirements_digest() -> str:
    return hashlib.sha256(REQUIREMENTS.read_bytes()).hexdigest()


def _installed_version(prefix: Path) -> str | None:
    """Nagini's version from its dist-info (no interpreter start: a cached run stays fast)."""
    for meta in prefix.glob("lib/python3.*/site-packages/nagini-*.dist-info/METADATA"):
        match = re.search(r"^Version: (\S+)$", meta.read_text(errors="replace"), re.M)
        if match:
            return match.group(1)
    return None


def existing(nagini: Path) -> NaginiInstall:
    """An install given with `--nagini`: a venv (or prefix) folder, or its python."""
    prefix = nagini.parent.parent if nagini.is_file() else nagini
    python = nagini if nagini.is_file() else prefix / "bin" / "python"
    version = _installed_version(prefix) if python.is_file() else None
    if version is None:
        raise VerifySetupError(f"--nagini {nagini}: error: no Nagini install there (expected a "
                               f"venv with nagini installed, or its bin/python)")
    if version != NAGINI_VERSION:  # the server drives 1.3.1's service API
        raise VerifySetupError(f"--nagini {nagini}: error: has Nagini {version}; hprl-verify "
                               f"needs {NAGINI_VERSION}")
    return NaginiInstall(python, version)


def provisioned(venv: Path, python: str | None, echo: Callable[[str], None]) -> NaginiInstall:
    """The venv at `venv`, created first when it is missing, half-built or made from other
    requirements (the message says it is happening: it takes a minute or two)."""
    stamp = venv / _STAMP
    digest = _requirements_digest()
    if stamp.is_file() and stamp.read_text().strip() == digest:
        version = _installed_version(venv)
        if version is not None:
            return NaginiInstall(venv / "bin" / "python", version)
    interpreter = find_python(python)
    if venv.exists():
        if not (venv / "pyvenv.cfg").is_file():
            raise VerifySetupError(f"{venv}: error: exists and is not a venv: remove it or "
                                   f"set HPRL_NAGINI_VENV")
        shutil.rmtree(venv)
    echo(f"hprl-verify: provisioning Nagini into {venv} with {interpreter} "
         f"(first use only, a minute or two)...")
    steps = [[str(interpreter), "-m", "venv", str(venv)],
             [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet",
              "--disable-pip-version-check", "-r", str(REQUIREMENTS)]]
    for step in steps:
        done = subprocess.run(step, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            shutil.rmtree(venv, ignore_errors=True)
            lines = [ln for ln in done.stderr.splitlines() if ln.strip()
                     and not ln.startswith("WARNING")]
            why = lines[-1].strip() if lines else f"exit code {done.returncode}"
            raise VerifySetupError(f"error: provisioning Nagini failed: {' '.join(step[:3])}: "
                                   f"{why}")
    version = _installed_version(venv)
    if version is None:
        shutil.rmtree(venv, ignore_errors=True)
        raise VerifySetupError(f"error: provisioning Nagini failed: no nagini in {venv}")
    stamp.write_text(digest + "\n")
    echo(f"hprl-verify: Nagini {version} ready in {venv}")
    return NaginiInstall(venv / "bin" / "python", version)
