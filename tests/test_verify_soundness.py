"""`hprl-verify` must not say "proved" for what it did not prove: trusted constructs,
unproved imports, a file swapped during the run, a planted or another checkout's warm
verifier, another prover, a killed client. Real Nagini, a real JVM and real z3 where a
verdict is needed; each test has its own TMPDIR and cache (no other run's server).
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from hprl.nagini_env import NaginiInstall, default_venv, provers, provisioned
from hprl.trusted import trusted_constructs
from hprl.verify import certificate_path, certificate_problem, certified, warm_socket

DATA = Path(__file__).resolve().parent / "data" / "verify"
BIN = Path(sys.executable).parent
BUG_LINE = 18  # control_bug.py: Ensures(Result().throttle == 0.0)

ASSUMES = '''"""Proves anything after Assume(False)."""

from nagini_contracts.contracts import Assume, Ensures, Result


def answer(x: int) -> int:
    Ensures(Result() == 42)
    Assume(False)
    return x
'''
CONTRACT_ONLY = '''"""A body never checked against its contract."""

from nagini_contracts.contracts import ContractOnly, Ensures, Result


@ContractOnly
def answer(x: int) -> int:
    Ensures(Result() == 42)
    return x
'''
BAD_DEP = '''"""A contract that does not hold (of a method: Nagini does not verify an
imported module's methods, only their callers against their contracts)."""

from nagini_contracts.contracts import Ensures, Result


def double(x: int) -> int:
    Ensures(Result() == x + x)
    return x
'''
USES_BAD = '''"""Proved against bad_dep's contract, which does not hold."""

from bad_dep import double
from nagini_contracts.contracts import Ensures, Result


def quadruple(x: int) -> int:
    Ensures(Result() == 4 * x)
    y = double(x)
    return double(y)
'''


def hprl_verify(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BIN / "hprl-verify"), *args], capture_output=True, text=True,
                          timeout=600, check=False, env=env)


def spawn(*args: str, env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen([str(BIN / "hprl-verify"), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


@pytest.fixture
def env(monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, str]]:
    """A TMPDIR of the test's own (short enough for a socket path): the environment for
    hprl-verify; this process's tempfile uses it too."""
    folder = tempfile.mkdtemp(prefix="hv-")
    monkeypatch.setattr(tempfile, "tempdir", folder)
    yield {**os.environ, "TMPDIR": folder}
    shutil.rmtree(folder, ignore_errors=True)


def records(out: str) -> dict[str, dict]:
    return {Path(r["path"]).name: r for r in map(json.loads, out.splitlines()) if "path" in r}


# --- found in the syntax ---------------------------------------------------------------


def test_trusted_constructs_are_found_with_their_lines() -> None:
    source = textwrap.dedent('''
        from nagini_contracts.contracts import Assume as A, ContractOnly, Pure
        import nagini_contracts.contracts as c

        @Pure
        def loop(x: int) -> int:
            return loop(x)

        @Pure
        def ping(x: int) -> int:
            return pong(x)

        @Pure
        def pong(x: int) -> int:
            return ping(x)

        @Pure
        def fine(x: int) -> int:
            return x

        @ContractOnly
        def stub(x: int) -> int:
            A(x > 0)
            c.Assume(False)
            return fine(x)
        ''')
    found = [(t.line, t.construct.split(" (")[0]) for t in trusted_constructs(ast.parse(source))]
    assert found == [(6, "recursive @Pure loop"), (10, "recursive @Pure ping"),
                     (14, "recursive @Pure pong"), (21, "@ContractOnly stub"), (23, "Assume"),
                     (24, "Assume")]
    assert trusted_constructs(ast.parse((DATA / "control.py").read_text())) == ()


# --- the warm verifier's socket ---------------------------------------------------------


def test_warm_socket_is_keyed_by_the_install_not_the_interpreter(
        tmp_path: Path, env: dict[str, str]) -> None:
    """Two venvs whose python is the same interpreter get two sockets; the provers are in
    the key too."""
    for venv in ("a", "b"):
        (tmp_path / venv / "bin").mkdir(parents=True)
        (tmp_path / venv / "bin" / "python").symlink_to(sys.executable)
    a, b = (NaginiInstall(tmp_path / v / "bin" / "python", "1.3.1") for v in ("a", "b"))
    prover = {"z3": "/usr/bin/z3", "z3_sha256": "0" * 64}
    assert warm_socket(a, 2, 0, prover) == warm_socket(a, 2, 0, dict(prover))
    assert warm_socket(a, 2, 0, prover) != warm_socket(b, 2, 0, prover)
    assert warm_socket(a, 2, 0, prover) != warm_socket(a, 2, 0, {**prover, "z3_sha256": "1"})


def test_the_socket_folder_must_be_private(tmp_path: Path, env: dict[str, str]) -> None:
    tree = tmp_path / "tree"
    tree.mkdir()
    shutil.copy(DATA / "limits.py", tree)
    folder = Path(env["TMPDIR"]) / f"hprl-verify-{os.getuid()}"
    folder.mkdir(mode=0o755)
    folder.chmod(0o755)
    args = (str(tree), "--keep-warm", "60", "--cache-dir", str(tmp_path / "cache"))
    out = hprl_verify(*args, env=env)
    assert (out.returncode, out.stdout) == (2, ""), out.stderr
    assert out.stderr == (f"{folder}: error: not a private folder of this user (owner uid "
                          f"{os.getuid()}, mode drwxr-xr-x; a warm verifier's socket must be "
                          f"in a 0700 folder of uid {os.getuid()}): remove it\n")
    folder.rmdir()
    (tmp_path / "elsewhere").mkdir(mode=0o700)
    folder.symlink_to(tmp_path / "elsewhere")
    out = hprl_verify(*args, env=env)
    assert out.returncode == 2 and "not a private folder" in out.stderr, out.stderr


# A verifier another user planted on the socket: binds it (here as root, in our folder),
# optionally hands the file to uid 65534, then listens as uid 65534 and answers "proved".
PLANTED = '''
import json, os, socket, sys
path, chown = sys.argv[1], sys.argv[2] == "chown"
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.bind(path)
if chown:
    os.chown(path, 65534, 65534)
os.setgid(65534)
os.setuid(65534)
s.listen()
print("listening", flush=True)
while True:
    conn, _ = s.accept()
    f = conn.makefile("rw")
    f.write(json.dumps({"ready": True, "nagini": "1.3.1", "seconds": 0.0, "warm": True}) + "\\n")
    f.flush()
    for line in f:
        request = json.loads(line)
        if "id" in request:
            f.write(json.dumps({"id": request["id"], "result": {
                "success": True, "translationFailed": False, "diagnostics": [],
                "duration": 0.0}}) + "\\n")
            f.flush()
'''


@pytest.mark.skipif(os.getuid() != 0, reason="planting another uid's listener needs root")
@pytest.mark.parametrize("chown", [True, False])
def test_a_planted_verifier_is_never_asked(tmp_path: Path, env: dict[str, str],
                                           chown: bool) -> None:
    """A socket file of another uid, or a listener running as another uid, is refused
    (exit 2) before any request is sent: the bug module is never reported proved."""
    tree = tmp_path / "tree"
    tree.mkdir()
    for name in ("limits.py", "control_bug.py"):
        shutil.copy(DATA / name, tree)
    install = provisioned(default_venv(), None, lambda _: None)
    path = warm_socket(install, 2, 0, provers(install))
    planted = subprocess.Popen([sys.executable, "-c", PLANTED, str(path),
                                "chown" if chown else "-"], stdout=subprocess.PIPE, text=True)
    try:
        assert planted.stdout is not None and planted.stdout.readline() == "listening\n"
        out = hprl_verify(str(tree), "--keep-warm", "60", "--cache-dir",
                          str(tmp_path / "cache"), env=env)
    finally:
        planted.kill()
        planted.wait()
    assert (out.returncode, out.stdout) == (2, ""), out.stdout + out.stderr
    why = ("the verifier's socket belongs to uid 65534" if chown else
           "the process on the verifier's socket runs as uid 65534")
    assert out.stderr.splitlines()[-1].startswith(f"{path}: error: {why}"), out.stderr
    assert not certificate_path(tree / "control_bug.py").exists()


# --- verdicts ---------------------------------------------------------------------------


def test_trusted_constructs_and_unproved_imports_are_not_proved(
        tmp_path: Path, env: dict[str, str]) -> None:
    """Assume(False) and @ContractOnly prove a false Result() == 42: `trusted`, with
    file:line, in --json, JUnit and the certificate, and certified() is false; with
    --allow-trusted they are proved (from the cache) and certified(allow_trusted=True).
    A module proved against a failing import's contract is `import_unproved`, naming it;
    a certificate requires its imports' certificates. The server's log is appended to."""
    tree, cache = tmp_path / "tree", tmp_path / "cache"
    tree.mkdir()
    for name, text in (("assumes.py", ASSUMES), ("contract_only.py", CONTRACT_ONLY),
                       ("bad_dep.py", BAD_DEP), ("uses_bad.py", USES_BAD)):
        (tree / name).write_text(text)
    for name in ("limits.py", "control.py"):
        shutil.copy(DATA / name, tree)
    cache.mkdir()
    (cache / "nagini-server.log").write_text("an earlier run's log\n")
    junit = tmp_path / "report.xml"
    out = hprl_verify(str(tree), "--json", "--junit", str(junit), "--cache-dir", str(cache),
                      env=env)
    assert out.returncode == 1, out.stderr
    got = records(out.stdout)
    assert {n: r["status"] for n, r in got.items()} == {
        "assumes.py": "trusted", "bad_dep.py": "failed", "contract_only.py": "trusted",
        "control.py": "proved", "limits.py": "proved", "uses_bad.py": "import_unproved"}
    assert got["assumes.py"]["trusted"] == [
        {"line": 8, "col": 5, "construct": "Assume (assumed, not proved)"}]
    assert f"{tree / 'assumes.py'}:8:5: trusted: Assume (assumed, not proved)" in out.stderr
    [problem] = [e for e in got["uses_bad.py"]["errors"] if e["code"] == "import.unproved"]
    assert (problem["line"], problem["message"]) == (
        3, "imports bad_dep.py, which is not proved: failed")
    cert = json.loads(certificate_path(tree / "assumes.py").read_text())
    assert cert["status"] == "trusted" and cert["trusted"] == [
        "assumes.py:8:5: trusted: Assume (assumed, not proved)"]
    assert cert["provers"] == provers(provisioned(default_venv(), None, print))
    assert not certified(tree / "assumes.py") and not certified(str(tree / "contract_only.py"))
    assert not certificate_path(tree / "uses_bad.py").exists()
    assert json.loads(certificate_path(tree / "control.py").read_text())["requires"] == {
        "limits.py": json.loads(certificate_path(tree / "limits.py").read_text())["sha256"]}
    suite = ET.parse(junit).getroot()
    kinds = sorted(f.get("type") or "" for f in suite.iter("failure"))
    assert kinds == ["import", "trusted", "trusted", "verification"], kinds
    assert (cache / "nagini-server.log").read_text().startswith("an earlier run's log\n")

    allowed = hprl_verify(str(tree), "--json", "--allow-trusted", "--cache-dir", str(cache),
                          env=env)
    got = records(allowed.stdout)
    assert got["assumes.py"]["status"] == "proved" and got["assumes.py"]["cached"]
    assert not certified(tree / "assumes.py")
    assert certified(tree / "assumes.py", allow_trusted=True)

    assert certified(tree / "control.py")  # a certificate needs its imports' certificates
    certificate_path(tree / "limits.py").unlink()
    assert "imported module limits.py is not proved" in (
        certificate_problem(tree / "control.py") or "")


def test_the_bytes_hashed_are_the_bytes_proved(tmp_path: Path, env: dict[str, str]) -> None:
    """A module that fails, replaced by one that proves after the run read it: the run
    reports the failure it hashed (and caches no "proved" for it); the swapped-in text
    has no certificate."""
    tree, cache = tmp_path / "tree", tmp_path / "cache"
    tree.mkdir()
    shutil.copy(DATA / "limits.py", tree)
    target = tree / "control.py"
    target.write_text((DATA / "control_bug.py").read_text())
    run = spawn(str(tree / "control.py"), "--json", "--cache-dir", str(cache), env=env)
    deadline = time.monotonic() + 60
    while not any(cache.glob("stage-*")) and time.monotonic() < deadline:
        time.sleep(0.05)
    target.write_text((DATA / "control.py").read_text())  # before the JVM is even up
    out, err = run.communicate(timeout=600)
    assert run.returncode == 1, err
    assert records(out)["control.py"]["status"] == "failed"
    assert f"control.py:{BUG_LINE}:" in err
    assert not certified(target)
    target.write_text((DATA / "control_bug.py").read_text())  # what was hashed: cached failed
    again = hprl_verify(str(target), "--cache-dir", str(cache), env=env)
    assert "FAILED (3 of 5 obligations), cached" in again.stdout, again.stdout


def _server_of(pid: int) -> list[int]:
    """The verifier process `pid` started (not its z3 or java version checks)."""
    found = []
    try:
        for child in Path(f"/proc/{pid}/task/{pid}/children").read_text().split():
            if b"nagini_server.py" in Path(f"/proc/{child}/cmdline").read_bytes():
                found.append(int(child))
    except FileNotFoundError:
        pass
    return found


def _group(pgid: int) -> list[int]:
    """The live processes of process group `pgid`."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError, IndexError):
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def test_a_killed_client_stops_its_verifier(tmp_path: Path, env: dict[str, str]) -> None:
    tree = tmp_path / "tree"
    tree.mkdir()
    shutil.copy(DATA / "limits.py", tree)
    client = spawn(str(tree), "--cache-dir", str(tmp_path / "cache"), env=env)
    deadline = time.monotonic() + 60
    while not (server := _server_of(client.pid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert server, "no verifier started"
    time.sleep(3.0)  # it is starting its JVM
    client.send_signal(signal.SIGTERM)
    client.wait(timeout=30)
    deadline = time.monotonic() + 10
    while _group(server[0]) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _group(server[0]) == [], "the verifier outlived its client"


def test_two_runs_at_once_start_one_verifier_and_another_z3_is_another_key(
        tmp_path: Path, env: dict[str, str]) -> None:
    """The second run waits for the first's lock, then answers from its results. That
    result is not reused under $Z3_EXE naming another z3 (a wrapper that runs the same
    binary: another path and hash)."""
    tree, cache = tmp_path / "tree", tmp_path / "cache"
    tree.mkdir()
    shutil.copy(DATA / "limits.py", tree)
    args = (str(tree), "--json", "--cache-dir", str(cache))
    runs = [spawn(*args, env=env) for _ in range(2)]
    outs = [run.communicate(timeout=600) for run in runs]
    summaries = [json.loads(out.splitlines()[-1])["summary"] for out, _ in outs]
    assert all(run.returncode == 0 for run in runs), outs
    assert sorted(s["verifier_started"] for s in summaries) == [False, True], summaries
    assert any("waiting for another hprl-verify run" in err for _, err in outs), outs

    install = provisioned(default_venv(), None, lambda _: None)
    wrapper = tmp_path / "z3"
    wrapper.write_text(f"#!/bin/sh\nexec {install.python.parent / 'z3'} \"$@\"\n")
    wrapper.chmod(0o755)
    other = spawn(str(tree), "--cache-dir", str(cache), env={**env, "Z3_EXE": str(wrapper)})
    assert other.stderr is not None
    line = other.stderr.readline()
    other.terminate()
    other.communicate(timeout=60)
    assert line.startswith("hprl-verify: starting Nagini 1.3.1 for 1 module(s) (0 cached"), line


def test_the_cached_count_is_of_cached_results(tmp_path: Path, env: dict[str, str]) -> None:
    """A module with a syntax error is not "cached": the start line counts only results
    the cache answered."""
    tree = tmp_path / "tree"
    tree.mkdir()
    shutil.copy(DATA / "limits.py", tree)
    (tree / "broken.py").write_text("import nagini_contracts\ndef f(:\n")
    run = spawn(str(tree), "--cache-dir", str(tmp_path / "cache"), env=env)
    assert run.stderr is not None
    line = run.stderr.readline()
    run.terminate()
    run.communicate(timeout=60)
    assert line.startswith("hprl-verify: starting Nagini 1.3.1 for 1 module(s) (0 cached"), line


def _wait_for(log: Path, text: str, seconds: float) -> str:
    """The log once it holds `text` (or at the deadline)."""
    deadline = time.monotonic() + seconds
    while text not in (got := log.read_text() if log.exists() else "") and \
            time.monotonic() < deadline:
        time.sleep(0.1)
    return got


def test_a_warm_verifier_drops_the_requests_of_a_client_that_left(
        tmp_path: Path, env: dict[str, str]) -> None:
    """A client killed once a warm verifier (`--jobs 1`) has its three modules: the one
    running is cancelled, the two queued are dropped (never started), and the verifier
    then serves the next run."""
    first, many, cache = tmp_path / "first", tmp_path / "many", tmp_path / "cache"
    first.mkdir()
    many.mkdir()
    shutil.copy(DATA / "limits.py", first)
    control = (DATA / "control.py").read_text()
    for k in range(3):  # the same obligations, three modules to verify
        (many / f"control_{k}.py").write_text(control.replace("5.0", f"{k + 1}.5"))
    shutil.copy(DATA / "limits.py", many)
    warm = ("--jobs", "1", "--cache-dir", str(cache), "--keep-warm", "300")
    log = cache / "nagini-server.log"
    try:
        out = hprl_verify(str(first), *warm, env=env)  # starts the warm verifier
        assert out.returncode == 0, out.stderr
        client = spawn(str(many), *warm, env=env)
        got = _wait_for(log, "a client sent 3 request(s)", 120)
        assert "a client sent 3 request(s)" in got, got
        client.send_signal(signal.SIGTERM)
        client.communicate(timeout=60)
        got = _wait_for(log, "a client left:", 60)  # a probe (`answers`) is not "left"
        assert got.count("a client left:") == 1, got
        assert "a client left: 2 queued request(s) dropped, the running ones cancelled" in \
            got, got
        (first / "control.py").write_text(control)
        after = hprl_verify(str(first), "--json", *warm, env=env)
        assert after.returncode == 0, after.stderr
        assert json.loads(after.stdout.splitlines()[-1])["summary"]["verifier_warm"]
    finally:
        hprl_verify("--stop-warm", env=env)
