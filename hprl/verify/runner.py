"""A run: the modules' jobs, answers from the cache, one verifier for the rest (a private
copy of the hashed bytes), each result made final (trusted, imports proved) and
certified."""

from __future__ import annotations

import ast
import contextlib
import fcntl
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace
from pathlib import Path

from hprl.nagini_env import NaginiInstall, provers
from hprl.trusted import trusted_constructs
from hprl.verify.certificates import certificate_problem, record_certificate, write_json
from hprl.verify.modules import (
    OPTIONS,
    Job,
    Module,
    cache_key,
    dependencies,
    discover,
    imported_sources,
    module_options,
    sha256,
    viper_args,
)
from hprl.verify.results import Diagnostic, ModuleResult, Report, Status, result_of, syntax_result
from hprl.verify.verifier import Verifier, answers, warm_socket


def default_cache_dir() -> Path:
    from hprl.nagini_env import home

    return Path(os.environ.get("HPRL_VERIFY_CACHE") or home() / ".hprl-verify")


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
            record_certificate(made.get(index), result, nagini.version, prover)
    report.seconds = time.monotonic() - start
    return report


def _jobs(modules: list[Module], nagini: str, prover: dict[str, str], reported: int,
          ) -> tuple[dict[int, ModuleResult], dict[int, Job]]:
    """By module index: the results a module's syntax error decides, and the others' jobs
    (their imports, options and cache key)."""
    raw: dict[int, ModuleResult] = {}
    todo: dict[int, Job] = {}
    for index, module in enumerate(modules):
        if module.tree is None:
            raw[index] = syntax_result(module)
            continue
        imports = imported_sources(module)
        options = {**module_options(module.source), "number_of_errors_to_report": reported}
        key = cache_key(module, dependencies(module, imports), nagini, options, prover)
        todo[index] = Job(module, imports, key, options)
    return raw, todo


def _from_cache(todo: dict[int, Job], cache: Path,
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


def _staged(stage: Path, job: Job) -> dict[str, str]:
    """Writes the job's hashed bytes under `stage`, at their own absolute paths (so every
    import resolves as beside the originals); the request's path and base_dir."""
    here = stage / str(job.module.path.resolve()).lstrip("/")
    for path, source in [(here, job.module.source),
                         *((stage / str(p).lstrip("/"), s) for p, s in job.imports.items())]:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(source)
    return {"path": str(here), "base_dir": str(here.parent)}


def _verify(todo: dict[int, Job], nagini: NaginiInstall, prover: dict[str, str],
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
        verifier = Verifier(nagini, jobs, cache.parent / "nagini-server.log", timeout,
                             reported, prover, keep_warm)
        report.startup_seconds, report.verifier_warm = verifier.startup_seconds, verifier.warm
        if not verifier.warm:
            write_json(started, {"seconds": verifier.startup_seconds})
        try:
            verifier.send(requests)
            answered: set[int] = set()
            while len(answered) < len(todo):
                reply = verifier.next(timeout)
                if reply.get("id") not in todo:
                    break
                job = todo[reply["id"]]
                result = result_of(job.module, reply, stage)
                if result.status is not Status.VERIFIER_ERROR:
                    write_json(cache / f"{job.key}.json", result.to_json())
                answered.add(reply["id"])
                final.add(reply["id"], result)
        finally:
            verifier.close()
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    for index, job in todo.items():
        if index not in answered:  # the verifier died or went silent: say so per module
            final.add(index, result_of(job.module, {"error": f"no result within {timeout:.0f} "
                                                           f"s (log: {verifier.log})"}, stage))


class _Finals:
    """A run's results as they come, made final: a module Nagini proved is `trusted`
    when it has trusted constructs (unless allowed), and `import_unproved` when an
    annotated module it imports is not proved (in this run, or by its certificate). A
    result is final, and shown, once those it imports from this run are."""

    def __init__(self, modules: list[Module], jobs: dict[int, Job],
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
        if sha256(dep.read_bytes()) != sha:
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
