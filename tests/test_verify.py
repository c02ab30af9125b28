"""`hprl-verify` with real Nagini 1.3.1 and a real JVM: one cold verifier run over
tests/data/verify (shared by the tests of this file), one more for a changed module.

The data: limits.py (a @Pure clamp with Requires/Ensures), control.py (a frozen Control
dataclass and an emergency stop proved against limits' contract), control_bug.py (the same
with the throttle not zeroed: its postcondition on line 18 fails) and typo.py (a type error:
Nagini refuses it before verifying).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from hprl.nagini_env import NaginiInstall, default_venv, provisioned
from hprl.verify import (
    Module,
    Status,
    cache_key,
    certificate_path,
    certificate_problem,
    certified,
    dependencies,
    discover,
    module_options,
    run,
)

DATA = Path(__file__).resolve().parent / "data" / "verify"
BIN = Path(sys.executable).parent
BUG_LINE = 18  # control_bug.py: Ensures(Result().throttle == 0.0)
BUG_REASON = "Assertion Result().throttle == 0.0 might not hold."


def hprl_verify(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BIN / "hprl-verify"), *args], capture_output=True, text=True,
                          timeout=600, check=False, env=env)


@dataclass(frozen=True)
class FirstRun:
    tree: Path
    cache: Path
    junit: Path
    out: subprocess.CompletedProcess[str]
    modules: dict[str, dict]  # by file name, from --json
    summary: dict


@pytest.fixture(scope="module")
def first(tmp_path_factory: pytest.TempPathFactory) -> FirstRun:
    """The one cold run: every data module, --json and --junit, a fresh cache."""
    base = tmp_path_factory.mktemp("verify")
    tree, cache, junit = base / "tree", base / "cache", base / "report.xml"
    shutil.copytree(DATA, tree)
    out = hprl_verify(str(tree), "--json", "--junit", str(junit), "--cache-dir", str(cache))
    records = [json.loads(line) for line in out.stdout.splitlines()]
    modules = {Path(r["path"]).name: r for r in records if "path" in r}
    return FirstRun(tree, cache, junit, out, modules, records[-1]["summary"])


def test_failing_module_exits_1_with_file_line_and_reason(first: FirstRun) -> None:
    assert first.out.returncode == 1, first.out.stderr
    bug = first.modules["control_bug.py"]
    path = str(first.tree / "control_bug.py")
    assert bug["status"] == "failed"
    error = bug["errors"][0]
    assert (error["file"], error["line"], error["reason"]) == (path, BUG_LINE, BUG_REASON)
    assert error["code"] == "postcondition.violated:assertion.false"
    failed = [o for o in bug["obligations"] if o["status"] == "failed"]
    assert failed == [
        {"kind": "postcondition", "line": BUG_LINE, "status": "failed", "reason": BUG_REASON},
        # both branches of gentle_stop: every error is reported, not one per method
        *({"kind": "assert", "line": n, "status": "failed",
           "reason": "Assertion stop.brake == 1.0 might not hold."} for n in (30, 33))]
    # the progress lines (stderr under --json) name it the way an editor jumps to it
    assert f"{path}:{BUG_LINE}:13: error: Postcondition of emergency_stop might not hold. " \
           f"{BUG_REASON}" in first.out.stderr
    assert f"{path}: FAILED (3 of 5 obligations)" in first.out.stderr


def test_proved_modules_list_each_obligation_and_get_a_certificate(first: FirstRun) -> None:
    lines = {name: [(o["kind"], o["line"], o["status"]) for o in first.modules[name]["obligations"]]
             for name in ("control.py", "limits.py")}
    assert lines == {
        "control.py": [("postcondition", 18, "proved"), ("postcondition", 19, "proved"),
                       ("assert", 21, "proved")],
        "limits.py": [("postcondition", 12, "proved"), ("postcondition", 13, "proved")],
    }
    assert all(first.modules[n]["status"] == "proved" for n in lines)
    assert certified(first.tree / "control.py") and certified(first.tree / "limits.py")
    cert = json.loads(certificate_path(first.tree / "control.py").read_text())
    assert cert["nagini"] == "1.3.1" and cert["options"]["float_encoding"] == "real"
    assert list(cert["imports"]) == ["limits.py"]
    for name in ("control_bug.py", "typo.py"):
        assert not certified(first.tree / name)
        assert not certificate_path(first.tree / name).exists()


def test_translation_errors_are_told_apart_from_failures(first: FirstRun) -> None:
    typo = first.modules["typo.py"]
    assert typo["status"] == "translation_error"
    [error] = typo["errors"]
    assert (error["line"], error["code"]) == (8, "type.error")
    assert "Incompatible return value type" in error["message"]
    assert f"{first.tree / 'typo.py'}: TRANSLATION ERROR" in first.out.stderr
    s = first.summary
    assert (s["modules"], s["proved"], s["failed"], s["translation_error"], s["cached"]) == \
        (4, 2, 1, 1, 0)
    assert s["verifier_started"] and s["nagini"] == "1.3.1"


def test_junit_report(first: FirstRun) -> None:
    suite = ET.parse(first.junit).getroot()
    assert (suite.tag, suite.get("failures"), suite.get("errors")) == ("testsuite", "3", "1")
    cases = suite.findall("testcase")
    assert suite.get("tests") == str(len(cases)) == "11"  # 3 + 5 + 2 obligations, 1 error
    failure = next(c for c in cases if c.find("failure") is not None)
    assert failure.get("classname") == str(first.tree / "control_bug.py")
    assert failure.get("name") == f"postcondition at line {BUG_LINE}"
    assert BUG_REASON in (failure.find("failure").get("message") or "")  # type: ignore[union-attr]
    [error] = [c for c in cases if c.find("error") is not None]
    assert error.get("classname") == str(first.tree / "typo.py")


def test_unchanged_rerun_answers_from_the_cache_without_a_jvm(first: FirstRun) -> None:
    start = time.perf_counter()
    report = run([first.tree], lambda: provisioned(default_venv(), None, print),
                 cache_dir=first.cache)
    assert time.perf_counter() - start < 1.0
    assert not report.verifier_started
    assert all(r.cached for r in report.results)
    assert [r.status for r in report.results] == [
        Status.PROVED, Status.FAILED, Status.PROVED, Status.TRANSLATION_ERROR]
    out = hprl_verify(str(first.tree / "control.py"), "--cache-dir", str(first.cache),
                      "--nagini", str(default_venv()))
    assert out.returncode == 0, out.stderr
    assert "proved (3 obligations), cached" in out.stdout
    assert "no verifier started" in out.stdout
    out = hprl_verify(str(first.tree / "typo.py"), "--cache-dir", str(first.cache))
    assert out.returncode == 1, out.stderr  # a translation error alone fails the run
    assert "TRANSLATION ERROR (not verified), cached" in out.stdout


def test_an_import_is_part_of_the_key(first: FirstRun, tmp_path: Path) -> None:
    shutil.copytree(first.tree, tmp_path / "t")
    [control] = [m for m in discover([tmp_path / "t" / "control.py"])]

    def key(module: Module) -> str:
        return cache_key(module, dependencies(module), "1.3.1", module_options(module.source),
                         {"z3": "z3"})

    before = key(control)
    assert certified(control.path)
    limits = tmp_path / "t" / "limits.py"
    limits.write_text(limits.read_text().replace("MAX_BRAKE = 1.0", "MAX_BRAKE = 0.9"))
    assert key(control) != before
    assert "imported module limits.py changed" in (certificate_problem(control.path) or "")
    control.path.write_text(control.path.read_text() + "\n")
    assert "the module changed" in (certificate_problem(control.path) or "")


# `x != 0 and positive(x)` in a contract: the call's precondition holds only with
# short-circuit `and`.
SHORT_CIRCUIT = """{doc}

from nagini_contracts.contracts import Ensures, Pure, Requires, Result


@Pure
def positive(x: int) -> bool:
    Requires(x != 0)
    return x > 0


def guarded(x: int) -> bool:
    Ensures(Result() == (x != 0 and positive(x)))
    return x != 0 and positive(x)
"""
CALL_LINE = 13  # the Ensures of guarded


def test_generated_modules_are_proved_without_short_circuit(tmp_path: Path) -> None:
    """A hand-written module keeps Python's short-circuit `and`; one whose first line says
    hprl-ltl generated it is proved without (stricter: each operand well-defined alone),
    so the same call is refused there, at its line. One module at a time: ViperServer
    gives two identical programs verified at once (these two differ only in their
    docstrings) one result, whatever their flags."""
    tree = tmp_path / "t"
    tree.mkdir()
    generated = '"""Stubs for p, generated by `hprl-ltl compile --contracts` from a spec."""'
    (tree / "hand.py").write_text(SHORT_CIRCUIT.format(doc='"""Written by hand."""'))
    (tree / "gen.py").write_text(SHORT_CIRCUIT.format(doc=generated))
    assert module_options((tree / "hand.py").read_bytes())["short_circuit"]
    assert not module_options((tree / "gen.py").read_bytes())["short_circuit"]
    out = hprl_verify(str(tree), "--json", "--jobs", "1", "--cache-dir", str(tmp_path / "c"))
    assert out.returncode == 1, out.stderr
    records = {Path(r["path"]).name: r for r in map(json.loads, out.stdout.splitlines())
               if "path" in r}
    assert records["hand.py"]["status"] == "proved"
    assert records["gen.py"]["status"] == "failed"
    [error] = records["gen.py"]["errors"]
    assert error["line"] == CALL_LINE and "precondition" in error["message"].lower(), error
    cert = json.loads(certificate_path(tree / "hand.py").read_text())
    assert cert["options"]["short_circuit"] is True


def test_dependencies_follow_imports_transitively(tmp_path: Path) -> None:
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "__init__.py").write_text("")
    (tmp_path / "pkg" / "b.py").write_text("from . import c\n")
    (tmp_path / "pkg" / "c.py").write_text("X = 1\n")
    top = tmp_path / "top.py"
    top.write_text("import nagini_contracts.contracts\nfrom pkg.b import y\n"
                   "from ........................................ import z\n")
    [module] = discover([tmp_path])  # the only annotated one
    assert module.path == top
    assert sorted(dependencies(module)) == ["pkg/__init__.py", "pkg/b.py", "pkg/c.py"]


def test_changed_module_is_verified_again(first: FirstRun, tmp_path: Path) -> None:
    for name in ("control.py", "limits.py"):
        shutil.copy(first.tree / name, tmp_path / name)
    control = tmp_path / "control.py"
    control.write_text(control.read_text() + "# changed\n")
    # the start line names the verifier start this cache measured last, none before one
    assert "its last start took" not in first.out.stderr
    last = json.loads((first.cache / "verifier-start.json").read_text())["seconds"]
    out = hprl_verify(str(tmp_path), "--json", "--cache-dir", str(first.cache))
    assert out.returncode == 0, out.stderr
    assert f"(1 cached; its last start took {last:.1f} s)..." in out.stderr
    records = {Path(r["path"]).name: r for r in map(json.loads, out.stdout.splitlines())
               if "path" in r}
    assert (records["control.py"]["cached"], records["limits.py"]["cached"]) == (False, True)
    assert records["control.py"]["status"] == "proved"
    assert certified(control)


def test_set_up_errors_are_one_line_exit_2(tmp_path: Path) -> None:
    plain = tmp_path / "plain"
    plain.mkdir()
    (plain / "x.py").write_text("x = 1\n")
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    shutil.copy(DATA / "limits.py", fresh / "limits.py")
    (fresh / "limits.py").write_text((fresh / "limits.py").read_text() + "# not cached\n")
    no_java = {**{k: v for k, v in os.environ.items() if k != "JAVA_HOME"},
               "PATH": str(tmp_path / "empty-bin")}
    cases = [
        ((str(plain), "--python", "/nonexistent"), None,
         "--python /nonexistent: error: not a Python interpreter that runs"),
        ((str(tmp_path / "missing"),), None,
         f"{tmp_path / 'missing'}: error: no such file or directory"),
        ((str(plain),), None, f"{plain}: error: no Nagini-annotated module (a .py file that "
                              f"imports nagini_contracts) found"),
        ((str(fresh), "--cache-dir", str(tmp_path / "cache")), no_java,
         "error: Java not found on PATH or in $JAVA_HOME (Nagini's Viper backends need "
         "Java 11+): install a JDK, e.g. `apt-get install openjdk-17-jre-headless`"),
    ]
    cases.append(((str(fresh), "--cache-dir", str(tmp_path / "cache")),
                  {**os.environ, "Z3_EXE": str(tmp_path / "z3")},
                  f"error: Z3_EXE={tmp_path / 'z3'} is not an executable file (the prover "
                  f"Nagini's Silicon runs): fix it, or unset Z3_EXE to use the z3 installed "
                  f"with Nagini"))
    no_python = {**os.environ, "PATH": str(tmp_path / "empty-bin"),
                 "PYENV_ROOT": str(tmp_path / "no-pyenv"),
                 "HPRL_NAGINI_VENV": str(tmp_path / "venv")}  # not provisioned yet
    cases.append(((str(fresh),), no_python,
                  f"error: Nagini 1.3.1 needs Python 3.12+, found none on PATH or under "
                  f"{tmp_path / 'no-pyenv' / 'versions'}: install one (e.g. `pyenv install "
                  f"3.12`) or pass --python PY"))
    cases.append(((str(fresh), "--nagini", str(plain)), None,
                  f"--nagini {plain}: error: no Nagini install there (expected a venv with "
                  f"nagini installed, or its bin/python)"))
    for args, env, message in cases:
        out = hprl_verify(*args, env=env)
        assert (out.returncode, out.stdout, out.stderr) == (2, "", message + "\n"), args


def test_an_unusable_verifier_socket_is_a_set_up_error(tmp_path: Path) -> None:
    """A socket path the system refuses (here: longer than a Unix socket address holds,
    from a long TMPDIR) is one clear error and exit 2, not a traceback and not "no
    verifier running"."""
    long_tmp = tmp_path / ("d" * 110)
    long_tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(long_tmp)}
    tree = tmp_path / "tree"
    tree.mkdir()
    shutil.copy(DATA / "limits.py", tree)
    for args in ((str(tree), "--jobs", "1", "--cache-dir", str(tmp_path / "cache"),
                  "--keep-warm", "60"),):
        out = hprl_verify(*args, env=env)
        assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
        last = out.stderr.splitlines()[-1]
        assert last.startswith("error: cannot reach the Nagini verifier's socket "
                               f"{long_tmp}/hprl-verify-"), out.stderr
        assert last.endswith(": AF_UNIX path too long"), out.stderr


def test_a_changed_server_never_answers_for_the_new_one(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """The warm socket is keyed by the server's code: a verifier kept warm by an older
    hprl is not asked to verify for a newer one (it would ignore what it does not know)."""
    import hprl.verify.verifier as verify

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    install = NaginiInstall(Path(sys.executable), "1.3.1")
    prover = {"z3": "z3"}
    before = verify.warm_socket(install, jobs=2, errors=0, prover=prover)
    assert verify.warm_socket(install, jobs=2, errors=0, prover=prover) == before
    changed = tmp_path / "nagini_server.py"
    changed.write_bytes(verify.SERVER.read_bytes() + b"# another version\n")
    monkeypatch.setattr(verify, "SERVER", changed)
    assert verify.warm_socket(install, jobs=2, errors=0, prover=prover) != before


@pytest.fixture
def own_tmpdir(monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, str]]:
    """A TMPDIR of the test's own, short enough for a socket path (pytest's are not): the
    environment for hprl-verify, and this process's tempfile uses it too."""
    folder = tempfile.mkdtemp(prefix="hv-")
    monkeypatch.setattr(tempfile, "tempdir", folder)
    yield {**os.environ, "TMPDIR": folder}
    shutil.rmtree(folder, ignore_errors=True)


def test_keep_warm_serves_the_next_run_and_stops_on_request(
        tmp_path: Path, own_tmpdir: dict[str, str]) -> None:
    """--keep-warm leaves the verifier on its socket (a stale socket file from a dead
    server is replaced); the next run is served warm, without a JVM start, with the same
    verdicts (the bug still fails on its line); --stop-warm ends it, though it was
    started with other options (--jobs 1). Its own TMPDIR: no other checkout's server."""
    import socket

    from hprl.nagini_env import provers
    from hprl.verify import warm_socket

    env = own_tmpdir
    install = provisioned(default_venv(), None, lambda _: None)
    path = warm_socket(install, jobs=1, errors=0, prover=provers(install))
    stale = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    stale.bind(str(path))  # bound, never listening: connecting is refused
    stale.close()
    tree, cache = tmp_path / "tree", str(tmp_path / "cache")
    tree.mkdir()
    shutil.copy(DATA / "limits.py", tree)
    args = ("--json", "--jobs", "1", "--cache-dir", cache, "--keep-warm", "120")
    try:
        cold = hprl_verify(str(tree), *args, env=env)
        assert cold.returncode == 0, cold.stdout + cold.stderr
        assert not json.loads(cold.stdout.splitlines()[-1])["summary"]["verifier_warm"]
        assert "hprl-verify: starting Nagini" in cold.stderr  # the stale file is no server
        shutil.copy(DATA / "control_bug.py", tree)
        warm = hprl_verify(str(tree), *args, env=env)
        summary = json.loads(warm.stdout.splitlines()[-1])["summary"]
        assert warm.returncode == 1 and "warm verifier" in warm.stderr
        assert "hprl-verify: using the warm Nagini" in warm.stderr
        assert summary["verifier_warm"] and summary["startup_seconds"] == 0.0
        assert summary["cached"] == 1 and summary["failed"] == 1
        assert f"control_bug.py:{BUG_LINE}:" in warm.stderr
    finally:
        stopped = hprl_verify("--stop-warm", env=env)
    assert "stopped the warm verifier (1)" in stopped.stderr
    assert not path.exists()


def test_certificate_problem_of_a_module_without_contracts(tmp_path: Path) -> None:
    """A plain module (the monitor module `hprl-ltl compile` writes) has nothing to prove:
    `certificate_problem` says so instead of suggesting `hprl-verify`, which refuses it;
    an annotated module without a certificate still gets the command."""
    plain = tmp_path / "driving_monitor.py"
    shutil.copy(Path(__file__).resolve().parents[1] / "proofs" / "generated" / plain.name,
                plain)
    assert certificate_problem(plain) == (
        f"{plain}: not a Nagini-annotated module (it does not import nagini_contracts), so "
        "there is no proof to certify")
    shutil.copy(DATA / "control.py", tmp_path / "control.py")
    assert certificate_problem(tmp_path / "control.py") == (
        f"{tmp_path / '__proofs__' / 'control.json'}: no such file: `hprl-verify "
        f"{tmp_path / 'control.py'}` has not proved this module (it writes the certificate "
        "only when every obligation is proved, and a failed proof removes it)")
    assert certificate_problem(tmp_path / "gone.py") == f"{tmp_path / 'gone.py'}: no such file"
