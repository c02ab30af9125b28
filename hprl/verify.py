"""The proof runner behind `hprl-verify`: Nagini over every annotated module, cached, with
a proof certificate per proved module that the shield loader checks.

- A module is annotated when it imports `nagini_contracts`. Each is verified itself: a
  module that imports another only trusts the other's contracts (NAGINI.md).
- All modules of a run go to one long-lived verifier process (`nagini_server.py` in
  Nagini's venv): the JVM start (~25 s cold) is paid once per run, not per file. With
  `keep_warm` that process outlives the run, on a Unix socket, and the next runs use it.
- A result is cached under the sha256 of the module, of the modules it imports from the
  verified tree (transitively), of the options and of Nagini's version: an unchanged tree
  answers from the cache without starting a JVM.
- A proved module gets a certificate `__proofs__/<module>.json` beside it; `certified(path)`
  checks one (docs/verify.md).
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import queue
import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import IO, Any

from hprl.codegen.shield_module import CONTRACTS_COMMAND, SHIELD_COMMAND, generated_by
from hprl.nagini_env import (
    NAGINI_VERSION,
    SERVER,
    NaginiInstall,
    VerifySetupError,
    check_java,
    check_z3,
)

OPTIONS: dict[str, Any] = {"float_encoding": "real", "number_of_errors_to_report": 0,
                           "backend": "silicon", "short_circuit": True}  # nagini_server.py's
# The first line of a module hprl-ltl wrote, which is proved without short-circuit
# evaluation (`module_options`).
GENERATED = (generated_by(SHIELD_COMMAND), generated_by(CONTRACTS_COMMAND))
CERTIFICATE_DIR = "__proofs__"
CLOSE_GRACE = 2.0  # s a verifier has to end after its last request, before it is killed
CERTIFICATE_FORMAT = "hprl-proof-certificate/1"
_SKIP_DIRS = {CERTIFICATE_DIR, "__pycache__"}
# Calls whose failure Nagini reports at their own position: kind of obligation by name.
_OBLIGATIONS = {"Assert": "assert", "Ensures": "postcondition",
                "Exsures": "exceptional postcondition", "Invariant": "invariant"}


class Status(StrEnum):
    """A module's outcome; every status but PROVED makes the run exit 1."""

    PROVED = "proved"
    FAILED = "failed"  # Nagini reported an assertion or contract that may not hold
    TRANSLATION_ERROR = "translation_error"  # syntax, type or unsupported-feature error
    VERIFIER_ERROR = "verifier_error"  # the verifier crashed or ran out of time


@dataclass(frozen=True)
class Diagnostic:
    """One error Nagini reported: `file:line:col: message reason (code)`."""

    file: str
    line: int
    col: int  # 1-based, as in Nagini's --ide-mode
    code: str
    message: str
    reason: str | None = None

    def render(self) -> str:
        reason = f" {self.reason}" if self.reason else ""
        return f"{self.file}:{self.line}:{self.col}: error: {self.message}{reason} ({self.code})"


@dataclass(frozen=True)
class Obligation:
    """An `Assert`/`Ensures`/`Exsures`/`Invariant` of the module, or a failure Nagini
    reported elsewhere (a call's precondition, a permission). Nagini names only failures,
    and Viper stops a path at its first failure: in a module that failed, an obligation it
    did not name is `unreported`, not proved."""

    kind: str
    line: int
    status: str  # "proved", "failed" or "unreported"
    reason: str | None = None


@dataclass(frozen=True)
class ModuleResult:
    path: str
    sha256: str
    status: Status
    seconds: float  # Nagini's own time for this module (from the original run if cached)
    cached: bool
    obligations: tuple[Obligation, ...]
    errors: tuple[Diagnostic, ...]

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["status"] = self.status.value
        return data

    @staticmethod
    def from_json(data: dict[str, Any]) -> ModuleResult:
        return ModuleResult(
            data["path"], data["sha256"], Status(data["status"]), data["seconds"],
            data["cached"], tuple(Obligation(**o) for o in data["obligations"]),
            tuple(Diagnostic(**d) for d in data["errors"]))


@dataclass
class Report:
    results: list[ModuleResult] = field(default_factory=list)
    nagini: str = ""
    verifier_started: bool = False
    startup_seconds: float = 0.0  # JVM start and Viper prelude, when started
    verifier_warm: bool = False  # a kept-warm verifier from an earlier run served this one
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return all(r.status is Status.PROVED for r in self.results)

    def summary(self) -> dict[str, Any]:
        counts = {s.value: sum(r.status is s for r in self.results) for s in Status}
        return {"modules": len(self.results), **counts,
                "cached": sum(r.cached for r in self.results), "nagini": self.nagini,
                "verifier_started": self.verifier_started,
                "verifier_warm": self.verifier_warm,
                "startup_seconds": round(self.startup_seconds, 3),
                "seconds": round(self.seconds, 3)}


# --- discovery -----------------------------------------------------------------------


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


def dependencies(module: Module) -> dict[str, str]:
    """sha256 of each module `module` imports from the tree, transitively, by path
    relative to the module's folder: a changed contract re-verifies its importers."""
    here = module.path.resolve().parent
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
    return {os.path.relpath(f, here): _sha256(src) for f, src in sorted(seen.items())}


def _sha256(data: bytes) -> str:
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
              options: dict[str, Any]) -> str:
    material = {"module": _sha256(module.source), "imports": deps, "options": options,
                "nagini": nagini, "server": _sha256(SERVER.read_bytes())}
    return _sha256(json.dumps(material, sort_keys=True).encode())


# --- obligations ---------------------------------------------------------------------


def _obligation_spans(tree: ast.Module) -> list[tuple[str, int, int]]:
    """(kind, first line, last line) of each contract call whose failure Nagini reports
    at the call."""
    spans = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            kind = _OBLIGATIONS.get(node.func.id)
            if kind is not None:
                spans.append((kind, node.lineno, node.end_lineno or node.lineno))
    return sorted(spans, key=lambda s: (s[1], s[0]))


def _obligations(module: Module, status: Status,
                 errors: Sequence[Diagnostic]) -> tuple[Obligation, ...]:
    spans = _obligation_spans(module.tree) if module.tree is not None else []
    own = os.path.realpath(module.path)
    mine = [e for e in errors if os.path.realpath(e.file) == own]
    unnamed = "proved" if status is Status.PROVED else "unreported"
    result: list[Obligation] = []
    matched: set[int] = set()
    for kind, first, last in spans:
        hit = [e for e in mine if first <= e.line <= last]
        matched.update(id(e) for e in hit)
        result.append(Obligation(kind, first, "failed" if hit else unnamed,
                                 "; ".join(e.reason or e.message for e in hit) or None))
    if status is Status.FAILED:
        result += [Obligation(e.code.split(":")[0], e.line, "failed", e.reason or e.message)
                   for e in errors if id(e) not in matched]
    return tuple(sorted(result, key=lambda o: o.line))


def _result(module: Module, reply: dict[str, Any]) -> ModuleResult:
    """A module's result from the verifier's reply (`VerifyResult.to_dict()` or an error)."""
    sha = _sha256(module.source)
    if "error" in reply:
        error = Diagnostic(str(module.path), 1, 1, "verifier.error", reply["error"])
        return ModuleResult(str(module.path), sha, Status.VERIFIER_ERROR, 0.0, False,
                            _obligations(module, Status.VERIFIER_ERROR, []), (error,))
    data = reply["result"]
    errors = tuple(Diagnostic(_shown(d["file"], module), d["startLine"], d["startCol"] + 1,
                              d["code"], d["message"], d.get("reason"))
                   for d in data["diagnostics"])
    if data["success"]:
        status = Status.PROVED
    elif data["translationFailed"]:
        status = Status.TRANSLATION_ERROR
    elif any(e.code == "verifier.error" for e in errors) or data.get("cancelled"):
        status = Status.VERIFIER_ERROR
    else:
        status = Status.FAILED
    return ModuleResult(str(module.path), sha, status, round(data["duration"], 3), False,
                        _obligations(module, status, errors), errors)


def _shown(file: str, module: Module) -> str:
    """A diagnostic's file as the user named it. Viper gives the module's name without its
    folder, so a relative name is the module's own folder's."""
    path = Path(file) if os.path.isabs(file) else module.path.parent / file
    return str(module.path) if os.path.realpath(path) == os.path.realpath(module.path) \
        else str(path)


def _syntax_result(module: Module) -> ModuleResult:
    err = module.syntax_error
    assert err is not None
    error = Diagnostic(str(module.path), err.lineno or 1, err.offset or 1, "syntax.error",
                       f"Syntax error: {err.msg}")
    return ModuleResult(str(module.path), _sha256(module.source), Status.TRANSLATION_ERROR,
                        0.0, False, (), (error,))


# --- the verifier process ------------------------------------------------------------


def warm_socket(install: NaginiInstall, jobs: int, errors: int) -> Path:
    """Where a kept-warm verifier for this install, these options and this server code
    listens (short: a Unix socket path must fit in 108 bytes)."""
    key = f"{install.python.resolve()}|{jobs}|{errors}|{_sha256(SERVER.read_bytes())}".encode()
    return Path(tempfile.gettempdir()) / (f"hprl-verify-{os.getuid()}-"
                                          f"{hashlib.sha256(key).hexdigest()[:16]}.sock")


class _Verifier:
    """The long-lived `nagini_server.py` process: requests in, results out as they finish.

    With `keep_warm` > 0 the process serves a Unix socket (`warm_socket`) and exits after
    `keep_warm` idle seconds; a running one is reused, else one is started detached."""

    def __init__(self, install: NaginiInstall, jobs: int, log: Path, timeout: float,
                 errors: int, keep_warm: float = 0.0) -> None:
        log.parent.mkdir(parents=True, exist_ok=True)
        self.log = log
        self.cwd = log.parent  # mypy (inside Nagini) writes its caches into the cwd
        self.process: subprocess.Popen[str] | None = None
        self._socket: socket.socket | None = None
        self._out: IO[str]
        self._in: IO[str]
        self._log_file = log.open("a" if keep_warm > 0 else "w")
        command = [str(install.python), "-I", str(SERVER), "--jobs", str(jobs),
                   "--errors", str(errors)]
        if keep_warm > 0:
            path = warm_socket(install, jobs, errors)
            self._socket = self._connect(path, [*command, "--listen", str(path), "--idle",
                                                str(keep_warm)], timeout)
            self._out = self._socket.makefile("r")
            self._in = self._socket.makefile("w")
        else:
            self.process = self._spawn(command, detached=False)
            assert self.process.stdout is not None and self.process.stdin is not None
            self._out, self._in = self.process.stdout, self.process.stdin
        self._lines: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()
        ready = self.next(timeout)
        if not ready.get("ready"):
            self.close()
            raise VerifySetupError(f"error: the Nagini verifier did not start "
                                   f"(log: {self.log})")
        self.version: str = ready["nagini"]
        self.startup_seconds: float = ready["seconds"]
        self.warm: bool = bool(ready.get("warm"))

    def _spawn(self, command: list[str], detached: bool) -> subprocess.Popen[str]:
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
        pipe = subprocess.DEVNULL if detached else subprocess.PIPE
        return subprocess.Popen(command, stdin=pipe, stdout=pipe, stderr=self._log_file,
                                text=True, env=env, cwd=self.cwd, start_new_session=detached)

    def _connect(self, path: Path, command: list[str], timeout: float) -> socket.socket:
        """A connection to the verifier on `path`, starting one when none answers."""
        deadline = time.monotonic() + timeout
        server: subprocess.Popen[str] | None = None
        while True:
            sock = _dial(path)
            if sock is not None:
                return sock
            if server is None:
                path.unlink(missing_ok=True)  # a stale socket of a server that died
                server = self._spawn(command, detached=True)
            elif server.poll() is not None or time.monotonic() > deadline:
                # ours died and none answers (had another won the race to bind, it would)
                raise VerifySetupError(f"error: the Nagini verifier did not start on {path} "
                                       f"(log: {self.log})")
            time.sleep(0.1)

    def _read(self) -> None:
        try:
            for line in self._out:
                self._lines.put(line)
        except (OSError, ValueError):  # the connection closed under us: end of messages
            pass
        self._lines.put(None)

    def send(self, requests: Sequence[dict[str, Any]]) -> None:
        for request in requests:
            self._in.write(json.dumps(request) + "\n")
        self._in.flush()
        if self._socket is not None:
            self._socket.shutdown(socket.SHUT_WR)  # EOF: the server finishes these
        else:
            self._in.close()  # EOF: the server finishes these, then exits

    def next(self, timeout: float) -> dict[str, Any]:
        """The next message; `{}` when the process ended or went silent past `timeout`."""
        try:
            line = self._lines.get(timeout=timeout)
        except queue.Empty:
            return {}
        if line is None:
            return {}
        message: dict[str, Any] = json.loads(line)
        return message

    def close(self) -> None:
        if self._socket is not None:
            self._socket.close()
        if self.process is not None:
            try:  # it ends on the end of its input, its JVM folder dropped first
                if not self._in.closed:  # closed by `send` unless the start failed
                    self._in.close()
                self.process.wait(timeout=CLOSE_GRACE)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._log_file.close()


def _dial(path: Path) -> socket.socket | None:
    """A connection to the verifier's socket `path`; None when none listens there (no
    file, or a stale one left by a verifier that died). Any other failure (the path
    unusable, permission denied) is a set-up error, not "no verifier": starting one
    would fail on the same path."""
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        sock.connect(str(path))
    except (FileNotFoundError, ConnectionRefusedError):
        sock.close()
        return None
    except OSError as err:
        sock.close()
        raise VerifySetupError(f"error: cannot reach the Nagini verifier's socket {path}: "
                               f"{err.strerror or err}") from None
    return sock


def answers(path: Path) -> bool:
    """Whether a verifier listens on the socket `path`."""
    sock = _dial(path)
    if sock is None:
        return False
    sock.close()
    return True


def stop_warm(install: NaginiInstall, jobs: int = 2, errors: int = 0) -> bool:
    """Stops the kept-warm verifier for these options; whether one was running."""
    path = warm_socket(install, jobs, errors)
    dialled = _dial(path)
    if dialled is None:
        path.unlink(missing_ok=True)
        return False
    with dialled as sock:
        sock.sendall(b'{"stop": true}\n')
        sock.shutdown(socket.SHUT_WR)
        while sock.recv(4096):  # the hello, then EOF once it has stopped
            pass
    return True


# --- the run -------------------------------------------------------------------------


def default_cache_dir() -> Path:
    from hprl.nagini_env import home

    return Path(os.environ.get("HPRL_VERIFY_CACHE") or home() / ".hprl-verify")


def run(paths: Sequence[Path], install: Callable[[], NaginiInstall], *,
        cache_dir: Path | None = None, jobs: int = 2, timeout: float = 600.0,
        progress: Callable[[ModuleResult, int, int], None] | None = None,
        echo: Callable[[str], None] = lambda _: None, first_error: bool = False,
        keep_warm: float = 0.0) -> Report:
    """Verify every annotated module under `paths`; `install()` gives Nagini (provisioning
    it if needed). `timeout` bounds the verifier's start and each module's wait. With
    `first_error` Viper stops each method at its first failure (a verdict, not a report:
    mutants) and no certificate is written. With `keep_warm` > 0 the verifier stays up that
    many idle seconds for the next run, and a warm one is used if running."""
    reported = 1 if first_error else OPTIONS["number_of_errors_to_report"]  # per method
    start = time.monotonic()
    modules = discover(paths)
    nagini = install()
    cache = (cache_dir or default_cache_dir()) / "results"
    report = Report(nagini=nagini.version)
    done: dict[int, ModuleResult] = {}
    todo: dict[int, tuple[Module, str, dict[str, Any]]] = {}  # module, cache key, options
    total = len(modules)

    def finish(index: int, result: ModuleResult) -> None:
        done[index] = result
        if progress is not None:
            progress(result, len(done), total)

    for index, module in enumerate(modules):
        if module.tree is None:
            finish(index, _syntax_result(module))
            continue
        options = {**module_options(module.source), "number_of_errors_to_report": reported}
        key = cache_key(module, dependencies(module), nagini.version, options)
        hit = cache / f"{key}.json"
        if hit.is_file():
            cached = ModuleResult.from_json(json.loads(hit.read_text()))
            errors = tuple(replace(e, file=str(module.path)) if e.file == cached.path else e
                           for e in cached.errors)  # named as in this run
            finish(index, replace(cached, path=str(module.path), cached=True, errors=errors))
        else:
            todo[index] = (module, key, options)
    if todo:
        check_java()
        check_z3()
        warm = keep_warm > 0 and answers(warm_socket(nagini, jobs, reported))
        echo(f"hprl-verify: {'using the warm' if warm else 'starting'} Nagini "
             f"{nagini.version} for {len(todo)} module(s) ({total - len(todo)} cached"
             f"{'' if warm else '; the JVM takes ~25 s to start'})...")
        verifier = _Verifier(nagini, jobs, cache.parent / "nagini-server.log", timeout,
                             reported, keep_warm)
        report.verifier_started, report.startup_seconds = True, verifier.startup_seconds
        report.verifier_warm = verifier.warm
        try:
            verifier.send([{"id": i, "path": str(m.path.resolve()),
                            "base_dir": str(m.path.resolve().parent),
                            "viper_args": viper_args(options)}
                           for i, (m, _, options) in todo.items()])
            while len(done) < total:
                reply = verifier.next(timeout)
                if "id" not in reply:
                    break
                module, key, _ = todo[reply["id"]]
                result = _result(module, reply)
                if result.status is not Status.VERIFIER_ERROR:
                    _write_atomic(cache / f"{key}.json", result.to_json())
                finish(reply["id"], result)
        finally:
            verifier.close()
        for index, (module, _, _) in todo.items():
            if index not in done:  # the verifier died or went silent: say so per module
                finish(index, _result(module, {"error": f"no result within {timeout:.0f} s "
                                                        f"(log: {verifier.log})"}))
    report.results = [done[i] for i in range(total)]
    for module, result in zip(modules, report.results, strict=True):
        if not first_error:
            _record_certificate(module, result, nagini.version)
    report.seconds = time.monotonic() - start
    return report


def _write_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write JSON so a reader never sees half a file (a killed run leaves none)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    part = path.with_name(f".{path.name}.{os.getpid()}.part")
    part.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    part.replace(path)


# --- certificates --------------------------------------------------------------------


def certificate_path(module: Path) -> Path:
    """Where the certificate of `module` lives: `__proofs__/<stem>.json` beside it."""
    return module.parent / CERTIFICATE_DIR / f"{module.stem}.json"


def _record_certificate(module: Module, result: ModuleResult, nagini: str) -> None:
    """A proved module gets a certificate; any other outcome removes a stale one."""
    path = certificate_path(module.path)
    if result.status is not Status.PROVED:
        path.unlink(missing_ok=True)
        return
    _write_atomic(path, {
        "format": CERTIFICATE_FORMAT, "module": module.path.name,
        "sha256": result.sha256, "imports": dependencies(module), "nagini": nagini,
        "options": module_options(module.source), "status": result.status.value,
        "seconds": result.seconds,
        "obligations": [asdict(o) for o in result.obligations]})


def certificate_problem(module: Path) -> str | None:
    """Why `module` has no passing certificate (None when it has one): the certificate must
    name this content's sha256, Nagini 1.3.1, hprl's options, every obligation proved, and
    the current sha256 of each module it imported."""
    path = certificate_path(module)
    try:
        cert = json.loads(path.read_text())
        source = module.read_bytes()
    except FileNotFoundError as err:
        return f"{err.filename}: no such file (run `hprl-verify {module}`)"
    except (OSError, ValueError) as err:
        return f"{path}: unreadable certificate: {err}"
    if not isinstance(cert, dict) or cert.get("format") != CERTIFICATE_FORMAT:
        return f"{path}: not a {CERTIFICATE_FORMAT} certificate"
    checks = [
        (cert.get("sha256") == _sha256(source), "the module changed since it was proved"),
        (cert.get("nagini") == NAGINI_VERSION, f"not proved with Nagini {NAGINI_VERSION}"),
        (cert.get("options") == module_options(source), "proved with other options"),
        (cert.get("status") == Status.PROVED.value
         and all(o.get("status") == "proved" for o in cert.get("obligations", [])),
         "not every obligation proved"),
    ]
    for name, sha in dict(cert.get("imports") or {}).items():
        dep = module.parent / name
        checks.append((dep.is_file() and _sha256(dep.read_bytes()) == sha,
                       f"imported module {name} changed since the proof"))
    for ok, why in checks:
        if not ok:
            return f"{path}: {why}"
    return None


def certified(module: Path) -> bool:
    """True when `module` (its current content) has a passing proof certificate."""
    return certificate_problem(module) is None
