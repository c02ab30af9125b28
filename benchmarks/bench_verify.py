"""hprl-verify: a cold run over a folder of annotated modules, the unchanged re-run (the
cache, no JVM) and a run with one module changed (one that no other imports), each as a
user runs the command; then the same with `--keep-warm` (the verifier outlives each run),
where "changed" is also a code change: a local variable of the module renamed (of the
first method that has one, then of a generated shield's `check_functional_safety`), so
the method that holds it is verified again (ViperServer's per-member cache may answer a
comment-only change from the members it already proved); and, warm, each other module
changed in turn.

    .venv/bin/python benchmarks/bench_verify.py [DIR]

DIR defaults to proofs/ when it holds annotated modules, else to the provable modules of
tests/data/verify plus two variants of control.py (four modules). It works on a copy, with
a fresh cache; prints wall seconds and the ratios against the cold run of the same run.
"""

from __future__ import annotations

import ast
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hprl.mutants import ENTRY
from hprl.nagini_env import VerifySetupError
from hprl.verify import dependencies, discover

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def _tree(given: str | None, into: Path) -> Path:
    if given is not None:
        shutil.copytree(given, into)
        return into
    try:
        discover([ROOT / "proofs"])
        shutil.copytree(ROOT / "proofs", into, ignore=shutil.ignore_patterns("__proofs__"))
        return into
    except VerifySetupError:
        pass
    into.mkdir()
    data = ROOT / "tests" / "data" / "verify"
    for name in ("limits.py", "control.py"):
        shutil.copy(data / name, into / name)
    control = (data / "control.py").read_text()
    for k in (1, 2):  # the same proof obligations, a different module to verify
        (into / f"control_{k}.py").write_text(control.replace("5.0", f"{k + 1}.5"))
    return into


def _timed(tree: Path, cache: Path, *extra: str) -> tuple[float, dict[str, object]]:
    start = time.perf_counter()
    out = subprocess.run([str(BIN / "hprl-verify"), str(tree), "--json", "--cache-dir",
                          str(cache), *extra], capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - start
    if out.returncode != 0:
        sys.exit(f"hprl-verify failed (exit {out.returncode}):\n{out.stdout}{out.stderr}")
    summary: dict[str, object] = json.loads(out.stdout.splitlines()[-1])["summary"]
    return seconds, summary


def _rename_local(path: Path, function: str | None = None) -> bool:
    """Rename the first local variable of a non-@Pure function (the first that has one,
    or `function`): a code change that keeps the proof; False when there is none."""
    text = path.read_text()
    for node in ast.walk(ast.parse(text)):
        if (isinstance(node, ast.FunctionDef) and not node.decorator_list
                and function in (None, node.name)):
            names = [n.id for n in ast.walk(node)
                     if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)]
            if names:
                path.write_text(re.sub(rf"\b{names[0]}\b", f"{names[0]}_renamed", text))
                return True
    return False


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tree = _tree(sys.argv[1] if len(sys.argv) > 1 else None, Path(tmp) / "tree")
        pristine = {p: p.read_text() for p in tree.rglob("*.py")}
        cache = Path(tmp) / "cache"
        modules = discover([tree])
        cold, s_cold = _timed(tree, cache)
        rerun, s_rerun = _timed(tree, cache)
        imported = {(m.path.parent / d).resolve() for m in modules for d in dependencies(m)}
        changed = next(m.path for m in reversed(modules) if m.path.resolve() not in imported)
        changed.write_text(changed.read_text() + "# changed\n")
        one, s_one = _timed(tree, cache)
        for p, text in pristine.items():
            p.write_text(text)
        subprocess.run([str(BIN / "hprl-verify"), "--stop-warm"], capture_output=True,
                       check=False)
        warm_args = ("--keep-warm", "600")
        warm_cache = Path(tmp) / "warm-cache"
        try:
            w_cold, _ = _timed(tree, warm_cache, *warm_args)
            changed.write_text(changed.read_text() + "# changed\n")
            w_one, s_w_one = _timed(tree, warm_cache, *warm_args)
            w_code = _timed(tree, warm_cache, *warm_args)[0] if _rename_local(changed) else None
            w_entry = (_timed(tree, warm_cache, *warm_args)[0]  # a generated shield's entry
                       if _rename_local(changed, ENTRY) else None)
            w_each = {}  # every other module changed in turn (a comment), warm
            for other in (m.path for m in modules if m.path != changed):
                other.write_text(other.read_text() + "# changed\n")
                w_each[other.name] = _timed(tree, warm_cache, *warm_args)[0]
        finally:
            subprocess.run([str(BIN / "hprl-verify"), "--stop-warm"], capture_output=True,
                           check=False)
    source = sys.argv[1] if len(sys.argv) > 1 else "the default set"
    print(f"{len(modules)} annotated modules, a copy of {source}")
    print(f"cold run           {cold:7.2f} s  (verifier start {s_cold['startup_seconds']} s)")
    print(f"unchanged re-run   {rerun:7.2f} s  (verifier started: {s_rerun['verifier_started']},"
          f" cached {s_rerun['cached']}/{len(modules)})")
    print(f"one module changed {one:7.2f} s  ({changed.name})")
    print(f"                               (verifier start {s_one['startup_seconds']} s, "
          f"cached {s_one['cached']}/{len(modules)})")
    print(f"ratio re-run / cold       {rerun / cold:.4f}  ({cold / rerun:.0f}x faster)")
    print(f"ratio one-changed / cold  {one / cold:.3f}")
    print("with --keep-warm (the verifier started by the first run serves the next ones)")
    print(f"cold run, starting it          {w_cold:7.2f} s")
    print(f"one module changed (comment)   {w_one:7.2f} s  (warm: {s_w_one['verifier_warm']})")
    if w_code is not None:
        print(f"one module changed (code)      {w_code:7.2f} s  (a local renamed)")
        print(f"ratio code-changed warm / cold {w_code / cold:.3f}")
    if w_entry is not None:
        print(f"one module changed (code)      {w_entry:7.2f} s  (a local of {ENTRY} renamed)")
        print(f"ratio entry-changed warm / cold {w_entry / cold:.3f}")
    print(f"ratio comment-changed warm / cold {w_one / cold:.3f}")
    for name, seconds in w_each.items():
        print(f"{name} changed (comment), warm {seconds:7.2f} s  "
              f"ratio to cold {seconds / cold:.3f}")


if __name__ == "__main__":
    main()
