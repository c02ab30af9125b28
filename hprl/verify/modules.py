"""The modules a run verifies: discovery, the tree's modules each one imports, the options
it is proved with and its cache key (what was hashed is what is verified)."""

from __future__ import annotations

import ast
import hashlib
import json
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hprl.codegen.emit import CONTRACTS_COMMAND, SHIELD_COMMAND, generated_by
from hprl.nagini_env import SERVER, VerifySetupError

OPTIONS: dict[str, Any] = {"float_encoding": "real", "number_of_errors_to_report": 0,
                           "backend": "silicon", "short_circuit": True}  # nagini_server.py's
# The first line of a module hprl-ltl wrote, which is proved without short-circuit
# evaluation (`module_options`).
GENERATED = (generated_by(SHIELD_COMMAND), generated_by(CONTRACTS_COMMAND))
CERTIFICATE_DIR = "__proofs__"
_SKIP_DIRS = {CERTIFICATE_DIR, "__pycache__"}


@dataclass(frozen=True)
class Module:
    """An annotated module, its parse (None when it does not parse) and where to look for
    the modules it imports."""

    path: Path
    source: bytes
    tree: ast.Module | None
    syntax_error: SyntaxError | None
    roots: tuple[Path, ...]


def _python_files(path: Path) -> Iterator[Path]:
    if path.is_file():
        yield path
        return
    for dirpath, dirnames, filenames in os.walk(path):
        dirnames[:] = sorted(d for d in dirnames if d not in _SKIP_DIRS and not d.startswith("."))
        for name in sorted(filenames):
            if name.endswith(".py"):
                yield Path(dirpath) / name


def _imports_nagini(tree: ast.Module) -> bool:
    for node in ast.walk(tree):
        names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                 else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level
                 else [])
        if any(n == "nagini_contracts" or n.startswith("nagini_contracts.") for n in names):
            return True
    return False


def discover(paths: Sequence[Path]) -> list[Module]:
    """Every annotated module under `paths`, in order; a missing path or none annotated
    is a set-up error (exit 2), so a typo never passes as 'all proved'."""
    for path in paths:
        if not path.exists():
            raise VerifySetupError(f"{path}: error: no such file or directory")
    roots = tuple(p.resolve() if p.is_dir() else p.resolve().parent for p in paths)
    found: dict[Path, Module] = {}
    for path in paths:
        for file in _python_files(path):
            key = file.resolve()
            if key in found:
                continue
            source = file.read_bytes()
            try:
                tree: ast.Module | None = ast.parse(source, str(file))
                error = None
            except SyntaxError as err:
                tree, error = None, err
            annotated = (_imports_nagini(tree) if tree is not None
                         else b"nagini_contracts" in source)
            if annotated:
                found[key] = Module(file, source, tree, error, roots)
    if not found:
        where = ", ".join(map(str, paths))
        raise VerifySetupError(f"{where}: error: no Nagini-annotated module (a .py file that "
                               f"imports nagini_contracts) found")
    return list(found.values())


def _imported_files(module: Module) -> set[Path]:
    """Files of the verified tree that `module` imports directly (looked up beside it and
    under each given root, as Nagini's mypy finds them)."""
    if module.tree is None:
        return set()
    here = module.path.resolve().parent
    wanted: list[tuple[tuple[Path, ...], list[str]]] = []  # where to look, dotted name
    for node in ast.walk(module.tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                wanted.append(((here, *module.roots), alias.name.split(".")))
        elif isinstance(node, ast.ImportFrom):
            base: tuple[Path, ...] = (here, *module.roots)
            if node.level:  # `from .. import x`: the folder above, if there is one
                above = (here, *here.parents)
                base = (above[node.level - 1],) if node.level <= len(above) else ()
            parts = node.module.split(".") if node.module else []
            wanted.append((base, parts))
            wanted.extend((base, [*parts, a.name]) for a in node.names)
    files: set[Path] = set()
    for bases, parts in wanted:
        for folder in bases:
            for depth in range(1, len(parts) + 1):  # `import a.b` imports a and a.b
                stem = folder.joinpath(*parts[:depth])
                for candidate in (stem.with_suffix(".py"), stem / "__init__.py"):
                    if candidate.is_file():
                        files.add(candidate.resolve())
    files.discard(module.path.resolve())
    return files


def imported_sources(module: Module) -> dict[Path, bytes]:
    """The content of each module `module` imports from the tree, transitively, by
    resolved path, each file read once: what is hashed is what the verifier is given."""
    seen: dict[Path, bytes] = {}
    todo = list(_imported_files(module))
    while todo:
        file = todo.pop()
        if file in seen or file == module.path.resolve():
            continue
        seen[file] = file.read_bytes()
        try:
            tree = ast.parse(seen[file])
        except SyntaxError:
            continue  # Nagini reports it when it translates the importer
        todo.extend(_imported_files(Module(file, seen[file], tree, None, module.roots)))
    return seen


def dependencies(module: Module, sources: dict[Path, bytes] | None = None) -> dict[str, str]:
    """sha256 of each module `module` imports from the tree (`imported_sources`, unless
    given), by path relative to the module's folder: a changed contract re-verifies its
    importers."""
    here = module.path.resolve().parent
    found = imported_sources(module) if sources is None else sources
    return {os.path.relpath(f, here): sha256(src) for f, src in sorted(found.items())}


def annotated(source: bytes) -> bool:
    try:
        return _imports_nagini(ast.parse(source))
    except SyntaxError:
        return b"nagini_contracts" in source


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def module_options(source: bytes) -> dict[str, Any]:
    """The options `source` is proved with. A module hprl-ltl generated is proved without
    short-circuit evaluation (Silicon's `--disableShortCircuitingEvaluations`: each operand
    of `and`/`or` must be well-defined on its own, a stricter check, never a weaker one):
    its contracts are disjunctions, which Silicon then checks as one term instead of
    branching (the shield's proof ~15% faster, docs/verify.md). Hand-written code keeps
    Python's short-circuit `and`/`or`, on which `i < len(xs) and xs[i] > 0` relies."""
    first = source.lstrip().split(b"\n", 1)[0].decode(errors="replace")
    return {**OPTIONS, "short_circuit": not any(g in first for g in GENERATED)}


def viper_args(options: dict[str, Any]) -> list[str]:
    """The per-module Silicon arguments that `options` ask of the verifier."""
    return [] if options["short_circuit"] else ["--disableShortCircuitingEvaluations"]


def cache_key(module: Module, deps: dict[str, str], nagini: str,
              options: dict[str, Any], prover: dict[str, str]) -> str:
    material = {"module": sha256(module.source), "imports": deps, "options": options,
                "nagini": nagini, "server": sha256(SERVER.read_bytes()), "provers": prover}
    return sha256(json.dumps(material, sort_keys=True).encode())


@dataclass(frozen=True)
class Job:
    """A module to verify: the bytes hashed for it (its own and its imports'), its cache
    key and its options."""

    module: Module
    imports: dict[Path, bytes]
    key: str
    options: dict[str, Any]

    def requires(self) -> dict[Path, str]:
        """sha256 of each annotated module it imports: each must be proved too."""
        return {p: sha256(src) for p, src in self.imports.items() if annotated(src)}
