"""The long-lived verifier process (`nagini_server.py` in Nagini's venv) seen from the
client: a run's own, or a kept-warm one on a Unix socket in a private folder whose peer is
checked to be this user."""

from __future__ import annotations

import contextlib
import json
import os
import queue
import signal
import socket
import stat
import struct
import subprocess
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from hprl.nagini_env import SERVER, NaginiInstall, VerifySetupError
from hprl.verify.modules import sha256

CLOSE_GRACE = 2.0  # s a verifier has to end after its last request, before it is killed
_SUN_PATH = 108  # bytes a Unix socket's address holds, its final NUL included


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
    return sha256(str(Path(os.path.abspath(install.python))).encode())[:12]


def warm_socket(install: NaginiInstall, jobs: int, errors: int,
                prover: dict[str, str]) -> Path:
    """Where a kept-warm verifier for this install, these options, this server code and
    these provers listens (short: a Unix socket path must fit in 108 bytes)."""
    key = json.dumps([jobs, errors, sha256(SERVER.read_bytes()), prover], sort_keys=True)
    path = socket_dir() / f"{_install_key(install)}-{sha256(key.encode())[:12]}.sock"
    if len(os.fsencode(path)) >= _SUN_PATH:
        raise VerifySetupError(f"error: cannot reach the Nagini verifier's socket {path}: "
                               f"AF_UNIX path too long")
    return path


def _kill_group(process: subprocess.Popen[str]) -> None:
    """Kill a verifier started in its own session, with its JVM's z3 children."""
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(process.pid, signal.SIGKILL)
    process.wait()


class Verifier:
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
