"""The proof runner behind `hprl-verify`: Nagini over every annotated module, cached, with
a proof certificate per proved module that the shield loader checks.

- A module is annotated when it imports `nagini_contracts`. Each is verified itself: a
  module that imports another only trusts the other's contracts (NAGINI.md), so it is
  proved only when every annotated module it imports is proved too (`requires`).
- What the verifier reads is a private copy of exactly the bytes that were hashed (the
  module and the modules it imports): a file changed during the run cannot be proved in
  place of the hashed one.
- All modules of a run go to one long-lived verifier process (`nagini_server.py` in
  Nagini's venv): the JVM start (~25 s cold) is paid once per run, not per file. With
  `keep_warm` that process outlives the run, on a Unix socket, and the next runs use it.
- A result is cached under the sha256 of the module, of the modules it imports from the
  verified tree (transitively), of the options, of Nagini's version and of the provers
  (z3's binary and version, Java's version): an unchanged tree answers from the cache
  without starting a JVM.
- A proved module gets a certificate `__proofs__/<module>.json` beside it; `certified(path)`
  checks one (docs/verify.md).
"""

from __future__ import annotations

import ast
import contextlib
import fcntl
import hashlib
import json
import os
import queue
import shutil
import signal
import socket
import stat
import struct
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import IO, Any

from hprl.codegen.emit import CONTRACTS_COMMAND, SHIELD_COMMAND, generated_by
from hprl.nagini_env import (
    NAGINI_VERSION,
    SERVER,
    NaginiInstall,
    VerifySetupError,
    provers,
)
from hprl.trusted import Trusted, trusted_constructs

OPTIONS: dict[str, Any] = {"float_encoding": "real", "number_of_errors_to_report": 0,
                           "backend": "silicon", "short_circuit": True}  # nagini_server.py's
# The first line of a module hprl-ltl wrote, which is proved without short-circuit
# evaluation (`module_options`).
GENERATED = (generated_by(SHIELD_COMMAND), generated_by(CONTRACTS_COMMAND))
CERTIFICATE_DIR = "__proofs__"
CLOSE_GRACE = 2.0  # s a verifier has to end after its last request, before it is killed
CERTIFICATE_FORMAT = "hprl-proof-certificate/2"
_SUN_PATH = 108  # bytes a Unix socket's address holds, its final NUL included
_SKIP_DIRS = {CERTIFICATE_DIR, "__pycache__"}
# Calls whose failure Nagini reports at their own position: kind of obligation by name.
_OBLIGATIONS = {"Assert": "assert", "Ensures": "postcondition",
                "Exsures": "exceptional postcondition", "Invariant": "invariant"}


class Status(StrEnum):
    """A module's outcome; every status but PROVED makes the run exit 1."""

    PROVED = "proved"
    TRUSTED = "trusted"  # proved, but under a construct it assumes (`hprl.trusted`)
    IMPORT_UNPROVED = "import_unproved"  # proved, but an annotated import is not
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
    trusted: tuple[Trusted, ...] = ()  # what the proof assumes (status TRUSTED unless allowed)

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["status"] = self.status.value
        return data

    @staticmethod
    def from_json(data: dict[str, Any]) -> ModuleResult:
        return ModuleResult(
            data["path"], data["sha256"], Status(data["status"]), data["seconds"],
            data["cached"], tuple(Obligation(**o) for o in data["obligations"]),
            tuple(Diagnostic(**d) for d in data["errors"]),
            tuple(Trusted(**t) for t in data.get("trusted", ())))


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
    return {os.path.relpath(f, here): _sha256(src) for f, src in sorted(found.items())}


def _annotated(source: bytes) -> bool:
    try:
        return _imports_nagini(ast.parse(source))
    except SyntaxError:
        return b"nagini_contracts" in source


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
              options: dict[str, Any], prover: dict[str, str]) -> str:
    material = {"module": _sha256(module.source), "imports": deps, "options": options,
                "nagini": nagini, "server": _sha256(SERVER.read_bytes()), "provers": prover}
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


def _result(module: Module, reply: dict[str, Any], stage: Path) -> ModuleResult:
    """A module's result from the verifier's reply (`VerifyResult.to_dict()` or an error)
    on its copy under `stage`."""
    sha = _sha256(module.source)
    if "error" in reply:
        error = Diagnostic(str(module.path), 1, 1, "verifier.error", reply["error"])
        return ModuleResult(str(module.path), sha, Status.VERIFIER_ERROR, 0.0, False,
                            _obligations(module, Status.VERIFIER_ERROR, []), (error,))
    data = reply["result"]
    errors = tuple(Diagnostic(_shown(d["file"], module, stage), d["startLine"],
                              d["startCol"] + 1,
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


def _shown(file: str, module: Module, stage: Path) -> str:
    """A diagnostic's file as the user named it. Viper gives the module's name without its
    folder, so a relative name is the module's own folder's; a file of the private copy
    under `stage` is named by its original."""
    path = Path(file) if os.path.isabs(file) else module.path.parent / file
    if path.is_relative_to(stage):
        path = Path("/") / path.relative_to(stage)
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


def socket_dir() -> Path:
    """This user's folder for warm verifiers' sockets, `$TMPDIR/hprl-verify-<uid>`: made
    0700, and refused unless it is a folder this user owns that nobody else can write to
    (a socket another user planted there could answer "proved" to everything)."""
    path = Path(tempfile.gettempdir()) / f"hprl-verify-{os.getuid()}"
    with contextlib.suppress(FileExistsError):
        path.mkdir(mode=0o700)
    info = path.lstat()
    if (not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid()
            or info.st_mode & 0o077):
        raise VerifySetupError(
            f"{path}: error: not a private folder of this user (owner uid {info.st_uid}, "
            f"mode {stat.filemode(info.st_mode)}; a warm verifier's socket must be in a "
            f"0700 folder of uid {os.getuid()}): remove it")
    return path


def _install_key(install: NaginiInstall) -> str:
    """An install by its venv (the interpreter's path as given, not resolved: every
    checkout's venv resolves to the same Python)."""
    return _sha256(str(Path(os.path.abspath(install.python))).encode())[:12]


def warm_socket(install: NaginiInstall, jobs: int, errors: int,
                prover: dict[str, str]) -> Path:
    """Where a kept-warm verifier for this install, these options, this server code and
    these provers listens (short: a Unix socket path must fit in 108 bytes)."""
    key = json.dumps([jobs, errors, _sha256(SERVER.read_bytes()), prover], sort_keys=True)
    path = socket_dir() / f"{_install_key(install)}-{_sha256(key.encode())[:12]}.sock"
    if len(os.fsencode(path)) >= _SUN_PATH:
        raise VerifySetupError(f"error: cannot reach the Nagini verifier's socket {path}: "
                               f"AF_UNIX path too long")
    return path


def _kill_group(process: subprocess.Popen[str]) -> None:
    """Kill a verifier started in its own session, with its JVM's z3 children."""
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(process.pid, signal.SIGKILL)
    process.wait()


class _Verifier:
    """The long-lived `nagini_server.py` process: requests in, results out as they finish.

    With `keep_warm` > 0 the process serves a Unix socket (`warm_socket`) and exits after
    `keep_warm` idle seconds; a running one is reused, else one is started detached.
    Without, it is this run's own, in a session of its own; it ends with the run, or by
    itself as soon as this process is gone (it watches its parent)."""

    def __init__(self, install: NaginiInstall, jobs: int, log: Path, timeout: float,
                 errors: int, prover: dict[str, str], keep_warm: float = 0.0) -> None:
        log.parent.mkdir(parents=True, exist_ok=True)
        self.log = log
        self.cwd = log.parent  # mypy (inside Nagini) writes its caches into the cwd
        self.process: subprocess.Popen[str] | None = None
        self._socket: socket.socket | None = None
        self._out: IO[str]
        self._in: IO[str]
        self._log_file = log.open("a")  # a warm server may be writing to it too
        command = [str(install.python), "-I", str(SERVER), "--jobs", str(jobs),
                   "--errors", str(errors), "--z3", prover["z3"]]
        if keep_warm > 0:
            path = warm_socket(install, jobs, errors, prover)
            self._socket = self._connect(path, [*command, "--listen", str(path), "--idle",
                                                str(keep_warm)], timeout)
            self._out = self._socket.makefile("r")
            self._in = self._socket.makefile("w")
        else:
            self.process = self._spawn([*command, "--parent", str(os.getpid())], pipes=True)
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

    def _spawn(self, command: list[str], pipes: bool) -> subprocess.Popen[str]:
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
        pipe = subprocess.PIPE if pipes else subprocess.DEVNULL
        return subprocess.Popen(command, stdin=pipe, stdout=pipe, stderr=self._log_file,
                                text=True, env=env, cwd=self.cwd, start_new_session=True)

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
                server = self._spawn(command, pipes=False)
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
        """The requests, then `end`: the server answers them all. The input stays open:
        its end before every answer came means this client is gone, and the server stops
        working for it."""
        for request in requests:
            self._in.write(json.dumps(request) + "\n")
        self._in.write(json.dumps({"end": True}) + "\n")
        self._in.flush()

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
                with contextlib.suppress(OSError):
                    self._in.close()
                self.process.wait(timeout=CLOSE_GRACE)
            except subprocess.TimeoutExpired:
                _kill_group(self.process)
        self._log_file.close()


def _peer_uid(sock: socket.socket) -> int:
    """The uid of the process that listens on the other end of a Unix socket."""
    creds = sock.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, struct.calcsize("3i"))
    uid: int = struct.unpack("3i", creds)[1]
    return uid


def _dial(path: Path) -> socket.socket | None:
    """A connection to the verifier's socket `path`; None when none listens there (no
    file, or a stale one left by a verifier that died). A socket this user does not own,
    or a listener of another uid, is a set-up error: it is not this user's verifier. Any
    other failure (the path unusable, permission denied) is one too: starting a verifier
    would fail on the same path."""
    try:
        owner = path.lstat().st_uid
    except FileNotFoundError:
        return None
    except OSError as err:
        raise VerifySetupError(f"error: cannot reach the Nagini verifier's socket {path}: "
                               f"{err.strerror or err}") from None
    if owner != os.getuid():
        raise VerifySetupError(f"{path}: error: the verifier's socket belongs to uid {owner}, "
                               f"not to this user ({os.getuid()}): remove it")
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
    peer = _peer_uid(sock)
    if peer != os.getuid():
        sock.close()
        raise VerifySetupError(f"{path}: error: the process on the verifier's socket runs "
                               f"as uid {peer}, not as this user ({os.getuid()}): not asked")
    return sock


def answers(path: Path) -> bool:
    """Whether a verifier listens on the socket `path`."""
    sock = _dial(path)
    if sock is None:
        return False
    sock.close()
    return True


def stop_warm(install: NaginiInstall) -> int:
    """Stops every kept-warm verifier of this install, whatever its options, provers or
    server code; how many were running."""
    stopped = 0
    for path in sorted(socket_dir().glob(f"{_install_key(install)}-*.sock")):
        dialled = _dial(path)
        if dialled is None:
            path.unlink(missing_ok=True)
            continue
        with dialled as sock:
            sock.sendall(b'{"stop": true}\n')
            sock.shutdown(socket.SHUT_WR)
            while sock.recv(4096):  # the hello, then EOF once it has stopped
                pass
        stopped += 1
    return stopped


# --- the run -------------------------------------------------------------------------


def default_cache_dir() -> Path:
    from hprl.nagini_env import home

    return Path(os.environ.get("HPRL_VERIFY_CACHE") or home() / ".hprl-verify")


@dataclass(frozen=True)
class _Job:
    """A module to verify: the bytes hashed for it (its own and its imports'), its cache
    key and its options."""

    module: Module
    imports: dict[Path, bytes]
    key: str
    options: dict[str, Any]

    def requires(self) -> dict[Path, str]:
        """sha256 of each annotated module it imports: each must be proved too."""
        return {p: _sha256(src) for p, src in self.imports.items() if _annotated(src)}


def run(paths: Sequence[Path], install: Callable[[], NaginiInstall], *,
        cache_dir: Path | None = None, jobs: int = 2, timeout: float = 600.0,
        progress: Callable[[ModuleResult, int, int], None] | None = None,
        echo: Callable[[str], None] = lambda _: None, first_error: bool = False,
        keep_warm: float = 0.0, allow_trusted: bool = False) -> Report:
    """Verify every annotated module under `paths`; `install()` gives Nagini (provisioning
    it if needed). `timeout` bounds the verifier's start and each module's wait. With
    `first_error` Viper stops each method at its first failure (a verdict, not a report:
    mutants) and no certificate is written. With `keep_warm` > 0 the verifier stays up that
    many idle seconds for the next run, and a warm one is used if running. A module with
    trusted constructs (`hprl.trusted`) is `trusted`, not `proved`, unless `allow_trusted`."""
    reported = 1 if first_error else OPTIONS["number_of_errors_to_report"]  # per method
    start = time.monotonic()
    modules = discover(paths)
    nagini = install()
    prover = provers(nagini)
    cache = (cache_dir or default_cache_dir()) / "results"
    report = Report(nagini=nagini.version)
    raw, todo = _jobs(modules, nagini.version, prover, reported)
    final = _Finals(modules, todo, raw, allow_trusted, progress)
    made = dict(todo)
    _from_cache(todo, cache, final.add)
    if todo:
        with _one_plain_verifier(cache.parent, keep_warm, echo):
            _from_cache(todo, cache, final.add)  # another run may have proved them meanwhile
            if todo:
                report.verifier_started = True
                _verify(todo, nagini, prover, cache, final, report, jobs=jobs,
                        timeout=timeout, reported=reported, keep_warm=keep_warm, echo=echo)
    report.results = final.all()
    for index, result in enumerate(report.results):
        if not first_error:
            _record_certificate(made.get(index), result, nagini.version, prover)
    report.seconds = time.monotonic() - start
    return report


def _jobs(modules: list[Module], nagini: str, prover: dict[str, str], reported: int,
          ) -> tuple[dict[int, ModuleResult], dict[int, _Job]]:
    """By module index: the results a module's syntax error decides, and the others' jobs
    (their imports, options and cache key)."""
    raw: dict[int, ModuleResult] = {}
    todo: dict[int, _Job] = {}
    for index, module in enumerate(modules):
        if module.tree is None:
            raw[index] = _syntax_result(module)
            continue
        imports = imported_sources(module)
        options = {**module_options(module.source), "number_of_errors_to_report": reported}
        key = cache_key(module, dependencies(module, imports), nagini, options, prover)
        todo[index] = _Job(module, imports, key, options)
    return raw, todo


def _from_cache(todo: dict[int, _Job], cache: Path,
                add: Callable[[int, ModuleResult], None]) -> None:
    """Takes each job whose result is cached out of `todo`, its result to `add`."""
    for index, job in list(todo.items()):
        hit = cache / f"{job.key}.json"
        if not hit.is_file():
            continue
        cached = ModuleResult.from_json(json.loads(hit.read_text()))
        path = str(job.module.path)
        errors = tuple(replace(e, file=path) if e.file == cached.path else e
                       for e in cached.errors)  # named as in this run
        del todo[index]
        add(index, replace(cached, path=path, cached=True, errors=errors))


@contextlib.contextmanager
def _one_plain_verifier(folder: Path, keep_warm: float,
                        echo: Callable[[str], None]) -> Iterator[None]:
    """Holds this cache's lock while a run's own verifier runs: a second run waits, then
    finds the first one's results cached, instead of starting a JVM of its own. A warm
    verifier serves concurrent runs itself, so those take no lock."""
    if keep_warm > 0:
        yield
        return
    folder.mkdir(parents=True, exist_ok=True)
    with (folder / "nagini-server.lock").open("a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            echo(f"hprl-verify: waiting for another hprl-verify run on {folder}...")
            fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def _staged(stage: Path, job: _Job) -> dict[str, str]:
    """Writes the job's hashed bytes under `stage`, at their own absolute paths (so every
    import resolves as beside the originals); the request's path and base_dir."""
    here = stage / str(job.module.path.resolve()).lstrip("/")
    for path, source in [(here, job.module.source),
                         *((stage / str(p).lstrip("/"), s) for p, s in job.imports.items())]:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(source)
    return {"path": str(here), "base_dir": str(here.parent)}


def _verify(todo: dict[int, _Job], nagini: NaginiInstall, prover: dict[str, str],
            cache: Path, final: _Finals, report: Report, *, jobs: int, timeout: float,
            reported: int, keep_warm: float, echo: Callable[[str], None]) -> None:
    """Verifies the jobs of `todo` on a private copy of their bytes; caches each verdict."""
    warm = keep_warm > 0 and answers(warm_socket(nagini, jobs, reported, prover))
    started = cache.parent / "verifier-start.json"  # the last start this cache measured
    last = None if warm else _last_start(started)
    echo(f"hprl-verify: {'using the warm' if warm else 'starting'} Nagini "
         f"{nagini.version} for {len(todo)} module(s) ({final.cached} cached"
         f"{'' if last is None else f'; its last start took {last:.1f} s'})...")
    cache.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix="stage-", dir=cache.parent))  # 0700
    try:
        requests = [{"id": i, **_staged(stage, job), "viper_args": viper_args(job.options)}
                    for i, job in todo.items()]
        verifier = _Verifier(nagini, jobs, cache.parent / "nagini-server.log", timeout,
                             reported, prover, keep_warm)
        report.startup_seconds, report.verifier_warm = verifier.startup_seconds, verifier.warm
        if not verifier.warm:
            _write_atomic(started, {"seconds": verifier.startup_seconds})
        try:
            verifier.send(requests)
            answered: set[int] = set()
            while len(answered) < len(todo):
                reply = verifier.next(timeout)
                if reply.get("id") not in todo:
                    break
                job = todo[reply["id"]]
                result = _result(job.module, reply, stage)
                if result.status is not Status.VERIFIER_ERROR:
                    _write_atomic(cache / f"{job.key}.json", result.to_json())
                answered.add(reply["id"])
                final.add(reply["id"], result)
        finally:
            verifier.close()
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    for index, job in todo.items():
        if index not in answered:  # the verifier died or went silent: say so per module
            final.add(index, _result(job.module, {"error": f"no result within {timeout:.0f} "
                                                           f"s (log: {verifier.log})"}, stage))


class _Finals:
    """A run's results as they come, made final: a module Nagini proved is `trusted`
    when it has trusted constructs (unless allowed), and `import_unproved` when an
    annotated module it imports is not proved (in this run, or by its certificate). A
    result is final, and shown, once those it imports from this run are."""

    def __init__(self, modules: list[Module], jobs: dict[int, _Job],
                 raw: dict[int, ModuleResult], allow_trusted: bool,
                 progress: Callable[[ModuleResult, int, int], None] | None) -> None:
        self.modules, self.allow_trusted, self.progress = modules, allow_trusted, progress
        self.requires = {i: job.requires() for i, job in jobs.items()}
        self.index = {m.path.resolve(): i for i, m in enumerate(modules)}
        self.raw: dict[int, ModuleResult] = {}
        self.final: dict[int, ModuleResult] = {}
        self.cached = 0
        for index, result in raw.items():
            self.add(index, result)

    def add(self, index: int, result: ModuleResult) -> None:
        self.raw[index] = result
        self.cached += result.cached
        self._flush(force=False)

    def _waits(self, index: int) -> bool:
        return any(self.index[dep] not in self.final for dep in self.requires.get(index, {})
                   if dep in self.index and self.index[dep] != index)

    def _flush(self, force: bool) -> None:
        changed = True
        while changed:
            changed = False
            for index in sorted(set(self.raw) - set(self.final)):
                if force or not self._waits(index):
                    self.final[index] = self._made_final(index)
                    changed = True
                    if self.progress is not None:
                        self.progress(self.final[index], len(self.final), len(self.modules))
            force = False  # once: a cycle of imports is broken at its first module

    def _made_final(self, index: int) -> ModuleResult:
        result, module = self.raw[index], self.modules[index]
        if result.status is not Status.PROVED or module.tree is None:
            return result
        trusted = trusted_constructs(module.tree)
        status = Status.TRUSTED if trusted and not self.allow_trusted else Status.PROVED
        problems = []
        for dep, sha in self.requires.get(index, {}).items():
            mine = self.index.get(dep)
            why = _import_problem(dep, sha, None if mine is None else
                                  self.final.get(mine) or self.raw.get(mine), self.allow_trusted)
            if why is not None:
                rel = os.path.relpath(dep, module.path.resolve().parent)
                problems.append(Diagnostic(str(module.path), _import_line(module.tree, dep),
                                           1, "import.unproved",
                                           f"imports {rel}, which is not proved: {why}"))
        if problems:
            status = Status.IMPORT_UNPROVED
        return replace(result, status=status, trusted=trusted,
                       errors=(*result.errors, *problems))

    def all(self) -> list[ModuleResult]:
        while len(self.final) < len(self.raw):
            self._flush(force=True)
        return [self.final[i] for i in range(len(self.modules))]


def _import_problem(dep: Path, sha: str, result: ModuleResult | None,
                    allow_trusted: bool) -> str | None:
    """Why the annotated import `dep`, hashed `sha` for its importer, is not proved:
    by its `result` in this run, else by its certificate; None when it is."""
    if result is not None:
        if result.status is not Status.PROVED:
            return result.status.value.replace("_", " ")
        return None if result.sha256 == sha else "it changed during the run"
    try:
        if _sha256(dep.read_bytes()) != sha:
            return "it changed during the run"
    except OSError as err:
        return f"unreadable: {err.strerror or err}"
    return certificate_problem(dep, allow_trusted)


def _import_line(tree: ast.Module, dep: Path) -> int:
    """The line of the import that names `dep`'s module (1 when it is imported through
    another module)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom):
            named = [a.name for a in node.names]
            if isinstance(node, ast.ImportFrom):
                named.append(node.module or "")
            if any(n.split(".")[-1] in (dep.stem, dep.parent.name) for n in named if n):
                return node.lineno
    return 1


def _last_start(path: Path) -> float | None:
    """The verifier start that `path` recorded (seconds), or None: none recorded yet, or
    unreadable (then the line names no figure rather than a wrong one)."""
    try:
        seconds = json.loads(path.read_text())["seconds"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return float(seconds) if isinstance(seconds, int | float) else None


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


def _record_certificate(job: _Job | None, result: ModuleResult, nagini: str,
                        prover: dict[str, str]) -> None:
    """A proved (or trusted) module gets a certificate of what was verified, with what,
    and what it assumes; any other outcome removes a stale one."""
    path = certificate_path(Path(result.path))
    if job is None or result.status not in (Status.PROVED, Status.TRUSTED):
        path.unlink(missing_ok=True)
        return
    here = job.module.path.resolve().parent
    _write_atomic(path, {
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
    except FileNotFoundError as err:
        if Path(err.filename) == path and module.is_file() and not _annotated(
                module.read_bytes()):  # hprl-verify would refuse it: say why instead
            return (f"{module}: not a Nagini-annotated module (it does not import "
                    "nagini_contracts), so there is no proof to certify")
        return f"{err.filename}: no such file (run `hprl-verify {module}`)"
    except (OSError, ValueError) as err:
        return f"{path}: unreadable certificate: {err}"
    if not isinstance(cert, dict) or cert.get("format") != CERTIFICATE_FORMAT:
        return f"{path}: not a {CERTIFICATE_FORMAT} certificate"
    trusted = list(cert.get("trusted") or [])
    checks = [
        (cert.get("sha256") == _sha256(source), "the module changed since it was proved"),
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
        checks.append((dep.is_file() and _sha256(dep.read_bytes()) == sha,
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
