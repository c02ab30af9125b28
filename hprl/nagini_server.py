"""The long-lived Nagini verifier behind `hprl-verify`, run inside Nagini's own venv.

It runs under Python 3.12+ with only Nagini installed (its pins clash with hprl's), so it
imports nothing from hprl. JPype allows one JVM per process, so one process verifies every
module: the JVM start and Viper's prelude (~25 s cold) are paid once, not per file.

Protocol, JSON lines: the client sends requests `{"id": N, "path": P, "base_dir": D,
"viper_args": A}`, then `{"end": true}` (D, the module's folder, is where its imports are
looked up; A, optional, Silicon flags of this module from `VIPER_FLAGS`), and keeps its
end open until it has every answer: an end of input before that means the client is gone,
and the server drops its requests (queued ones are not started, running ones cancelled).
The server sends
`{"ready": true, "nagini": VERSION, "seconds": S, "warm": W}` once the JVM is up, then one
`{"id": N, "result": {...}}` (Nagini's `VerifyResult.to_dict()`) or `{"id": N, "error": M}`
per request, in completion order. Everything else (the JVM's and Nagini's chatter) goes
to stderr, which the caller keeps as a log.

By default the conversation is stdin/stdout and the process ends with it; with
`--parent PID` it also ends, with its provers (its process group), as soon as PID is no
longer its parent (the client was killed). With
`--listen SOCKET` it is one conversation per connection on a Unix socket, and the process
outlives its callers until `--idle` seconds pass without one (or a `{"stop": true}`
request): later runs skip the JVM start and find its JIT warm and ViperServer's
per-member cache filled (`hprl-verify --keep-warm`). S is then 0 and W true for every
connection after the first.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import json
import os
import shutil
import signal
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import CancelledError, Future, ThreadPoolExecutor
from importlib.metadata import version
from typing import Any, TextIO

# Options of every run; hprl's cache key and certificates record the same values.
FLOAT_ENCODING = "real"  # the default leaves float operations uninterpreted
# Silicon flags a request may add for its module (hprl.verify.viper_args).
VIPER_FLAGS = frozenset({"--disableShortCircuitingEvaluations"})
_REQUEST = threading.local()  # `viper_args` of the request the thread is verifying


def _jvm_tmpdir() -> str:
    """A temporary folder of this process for the JVM (`java.io.tmpdir`, through
    `JAVA_TOOL_OPTIONS`, read when JPype starts it): ViperServer writes a journal there on
    every start, which it never removes (one file per run was left in /tmp). `_drop_tmpdir`
    copies the journal into stderr, the log hprl keeps, and removes the folder."""
    path = tempfile.mkdtemp(prefix="hprl-viper-")
    given = os.environ.get("JAVA_TOOL_OPTIONS", "")
    os.environ["JAVA_TOOL_OPTIONS"] = f"{given} -Djava.io.tmpdir={path}".strip()
    return path


def _drop_tmpdir(path: str) -> None:
    for journal in sorted(os.listdir(path)):
        if journal.startswith("viperserver_journal_"):
            with open(os.path.join(path, journal), errors="replace") as f:
                text = f.read()
            if text:
                sys.stderr.write(f"ViperServer journal {journal}:\n{text}")
    shutil.rmtree(path, ignore_errors=True)


def _silicon_args(errors: int) -> None:
    """Nagini's service API builds Silicon's command line without extra Viper arguments;
    append ours where both of its backends (ViperServer and direct Silicon) read it:
    `errors` per method, 0 for every error (the default reports the first), branches
    explored in parallel (the shield's repair chain: 47 -> 43 s cold, 48 -> 32 s for a
    changed shield, docs/verify.md) and the request's own flags (`_REQUEST`: Nagini builds
    the line in the thread that verifies)."""
    import nagini_translation.verifier as verifier
    import nagini_translation.viper_server as viper_server

    build = verifier.build_silicon_backend_args

    def with_ours(viper_args: list[str], *rest: Any) -> list[str]:
        result: list[str] = build([*viper_args, f"--numberOfErrorsToReport={errors}",
                                   "--parallelizeBranches",
                                   *getattr(_REQUEST, "viper_args", ())], *rest)
        return result

    verifier.build_silicon_backend_args = with_ours
    viper_server.build_silicon_backend_args = with_ours


class _Connections:
    """Unix-socket conversations with one verifier; exits the process when idle."""

    def __init__(self, path: str, idle: float) -> None:
        self.path, self.idle = path, idle
        self.lock = threading.Lock()
        self.open = 0
        self.last = time.monotonic()
        self.server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.server.bind(path)  # fails if another server holds it: that one serves
        os.chmod(path, 0o600)
        self.server.listen()

    def begin(self) -> None:
        with self.lock:
            self.open += 1

    def end(self) -> None:
        with self.lock:
            self.open -= 1
            self.last = time.monotonic()

    def watch(self, stop: Callable[[], None]) -> None:
        """Calls `stop` once no conversation has been open for `idle` seconds."""
        while True:
            time.sleep(min(self.idle, 5.0))
            with self.lock:
                if self.open == 0 and time.monotonic() - self.last >= self.idle:
                    break
        stop()

    def close(self) -> None:
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        self.server.close()


_CONVERSATIONS = itertools.count()


def _converse(lines: Iterable[str], send: Callable[[dict[str, Any]], None],
              verify: Callable[[dict[str, Any], str], dict[str, Any]],
              pool: ThreadPoolExecutor, left: Callable[[list[Future[None]], list[str]], None],
              ) -> bool:
    """Submits each request line until `end`, sends each reply as it completes; waits for
    all. When the input ends first (before `end`, or before the last reply), the client
    is gone: `left(its futures, its job tokens)`. Returns whether a `{"stop": true}`
    request came."""
    pending: list[Future[None]] = []
    tokens: list[str] = []
    conversation = next(_CONVERSATIONS)
    replied = itertools.count()  # next(): replies counted before each is sent

    def answer(request: dict[str, Any], token: str) -> None:
        reply = verify(request, token)
        next(replied)
        send(reply)

    it = iter(lines)
    for line in it:
        if not line.strip():
            continue
        request = json.loads(line)
        if request.get("stop"):
            return True
        if request.get("end"):
            sys.stderr.write(f"a client sent {len(pending)} request(s)\n")
            break
        tokens.append(f"{conversation}:{request['id']}")
        pending.append(pool.submit(answer, request, tokens[-1]))
    else:
        left(pending, tokens)
        return False
    def watch() -> None:
        with contextlib.suppress(OSError, ValueError):
            for _ in it:  # nothing more is expected: read until the end of input
                pass
        if next(replied) < len(pending):  # the client left before its last reply
            left(pending, tokens)

    threading.Thread(target=watch, daemon=True).start()
    for future in pending:
        with contextlib.suppress(CancelledError):
            future.result()
    return False


def _watch_parent(parent: int, abort: Callable[[], None]) -> None:
    """Calls `abort` once `parent` is no longer this process's parent (it died)."""
    while os.getppid() == parent:
        time.sleep(0.2)
    abort()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--jobs", type=int, default=2, help="modules verified at once")
    parser.add_argument("--errors", type=int, default=0,
                        help="errors reported per method (0: all; 1 stops at the first)")
    parser.add_argument("--listen", help="serve conversations on this Unix socket")
    parser.add_argument("--idle", type=float, default=900.0,
                        help="with --listen: seconds without a conversation before exiting")
    parser.add_argument("--z3", help="the z3 Silicon runs (hprl hashed this one)")
    parser.add_argument("--parent", type=int,
                        help="without --listen: end as soon as this process is gone")
    args = parser.parse_args()
    # The protocol owns the real stdout; anything printed to fd 1 lands in the log.
    out: TextIO = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    connections = _Connections(args.listen, args.idle) if args.listen else None

    start = time.monotonic()
    tmpdir = _jvm_tmpdir()

    def abort() -> None:  # the client is gone: this process and its provers end now
        _drop_tmpdir(tmpdir)
        sys.stderr.write("hprl-verify's client is gone: stopping\n")
        sys.stderr.flush()
        os.killpg(os.getpgrp(), signal.SIGKILL)

    if args.parent is not None:
        threading.Thread(target=_watch_parent, args=(args.parent, abort), daemon=True).start()
    _silicon_args(args.errors)
    from nagini_translation.service import VerificationService

    service = VerificationService(float_encoding=FLOAT_ENCODING, z3_path=args.z3)
    ready = {"ready": True, "nagini": version("nagini"), "seconds": time.monotonic() - start,
             "warm": False}

    def verify(request: dict[str, Any], token: str) -> dict[str, Any]:
        flags = list(request.get("viper_args") or [])
        if not VIPER_FLAGS.issuperset(flags):
            return {"id": request["id"], "error": f"unknown Silicon flags {flags}"}
        _REQUEST.viper_args = flags
        try:
            result = service.verify(request["path"], base_dir=request.get("base_dir"),
                                    job_token=token)
            return {"id": request["id"], "result": result.to_dict()}
        except Exception as err:  # one module's crash must not lose the others' results
            return {"id": request["id"], "error": f"{type(err).__name__}: {err}"}

    def stop() -> None:
        if connections is not None:
            connections.close()
        out.close()
        _drop_tmpdir(tmpdir)
        sys.stderr.flush()
        # no `service.shutdown()`: the process's end stops all it would (the provers see
        # the end of their input); the JVM's non-daemon threads would keep it alive
        # without `_exit`
        os._exit(0)

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        if connections is None:
            lock = threading.Lock()

            def send(message: dict[str, Any]) -> None:
                with lock:
                    out.write(json.dumps(message) + "\n")
                    out.flush()

            send(ready)
            _converse(sys.stdin, send, verify, pool, lambda _, __: abort())
            stop()
            return
        threading.Thread(target=connections.watch, args=(stop,), daemon=True).start()

        def left(pending: list[Future[None]], tokens: list[str]) -> None:
            if not pending:  # a client that only asked whether a verifier answers here
                return
            dropped = sum(f.cancel() for f in pending)  # not started: never will be
            for token in tokens:  # running: stopped (a finished one's token is unknown)
                service.cancel(token)
            sys.stderr.write(f"a client left: {dropped} queued request(s) dropped, the "
                             f"running ones cancelled\n")

        first = True
        while True:
            conn, _ = connections.server.accept()
            connections.begin()
            hello = {**ready, "seconds": ready["seconds"] if first else 0.0, "warm": not first}
            first = False
            threading.Thread(target=_serve, args=(conn, hello, verify, pool, connections, stop,
                                                  left), daemon=True).start()


def _serve(conn: socket.socket, hello: dict[str, Any],
           verify: Callable[[dict[str, Any], str], dict[str, Any]], pool: ThreadPoolExecutor,
           connections: _Connections, stop: Callable[[], None],
           left: Callable[[list[Future[None]], list[str]], None]) -> None:
    """One client's conversation on its connection."""
    lock = threading.Lock()
    stream = conn.makefile("rw", buffering=1)

    def send(message: dict[str, Any]) -> None:
        with lock, contextlib.suppress(OSError):  # a client that left loses its replies
            stream.write(json.dumps(message) + "\n")
            stream.flush()

    try:
        send(hello)
        stopping = _converse(stream, send, verify, pool, left)
    except (OSError, ValueError):
        stopping = False
    finally:
        with contextlib.suppress(OSError):
            stream.close()
            conn.close()
        connections.end()
    if stopping:
        stop()


if __name__ == "__main__":
    main()
