"""hprl-verify cold, this checkout against another commit's, in the same session: each
round runs both on a fresh copy of DIR with a fresh cache (no warm verifier), in
alternating order, and prints the wall seconds and the ratio this/baseline.

    .venv/bin/python benchmarks/bench_verify_baseline.py COMMIT [DIR] [--rounds N]

COMMIT is installed (a plain copy, `pip install --target`) into a temporary folder and
run with this venv's Python and this checkout's Nagini venv; DIR defaults to
proofs/generated (the shipped shield and its contract stubs). With `--own-tree` the
baseline proves DIR as it is in COMMIT (its generator's modules: the previous code
whole, runner and proofs), this checkout DIR as it is here.

    .venv/bin/python benchmarks/bench_verify_baseline.py COMMIT --own-tree
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hprl.nagini_env import default_venv

ROOT = Path(__file__).resolve().parents[1]


def _install(commit: str, into: Path, tree: Path) -> tuple[Path, Path]:
    """`commit` of this repository installed as a package folder under `into`, and a copy
    of folder `tree` (a path in this checkout) as it is in `commit`."""
    source, target = into / "src", into / "pkg"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(source),
                    commit], check=True, capture_output=True)
    try:
        shutil.copytree(source / tree.resolve().relative_to(ROOT), into / "tree",
                        ignore=shutil.ignore_patterns("__proofs__"))
        subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                        "--no-build-isolation", "--target", str(target), str(source)],
                       check=True, capture_output=True)
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(source)],
                       check=True, capture_output=True)
    return target, into / "tree"


def _cold(command: list[str], tree: Path, work: Path, env: dict[str, str]) -> float:
    copy, cache = work / "tree", work / "cache"
    shutil.rmtree(work, ignore_errors=True)
    shutil.copytree(tree, copy, ignore=shutil.ignore_patterns("__proofs__"))
    start = time.perf_counter()
    done = subprocess.run([*command, str(copy), "--json", "--cache-dir", str(cache),
                           "--nagini", str(default_venv())],
                          capture_output=True, text=True, env=env, check=False)
    seconds = time.perf_counter() - start
    summary = json.loads(done.stdout.splitlines()[-1])["summary"]
    if done.returncode != 0 or summary["cached"]:
        raise SystemExit(f"not a cold proof: {done.stderr[-2000:]}")
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("commit")
    parser.add_argument("tree", nargs="?", default=str(ROOT / "proofs" / "generated"))
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--own-tree", action="store_true",
                        help="the baseline proves DIR as it is in COMMIT")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-verify-") as tmp:
        base = Path(tmp)
        package, their_tree = _install(args.commit, base, Path(args.tree))
        trees = {"this": Path(args.tree), "baseline": their_tree if args.own_tree
                 else Path(args.tree)}
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        runs = {"this": ([str(Path(sys.executable).parent / "hprl-verify")], env),
                "baseline": ([sys.executable, "-c", "from hprl.cli import verify_main; "
                              "verify_main()"], {**env, "PYTHONPATH": str(package)})}
        times: dict[str, list[float]] = {name: [] for name in runs}
        for round_ in range(args.rounds):
            order = list(runs) if round_ % 2 == 0 else list(reversed(runs))
            for name in order:
                command, run_env = runs[name]
                times[name].append(_cold(command, trees[name], base / name, run_env))
                print(f"round {round_ + 1}: {name:<8} cold {times[name][-1]:6.1f} s", flush=True)
    this, baseline = (statistics.median(times[n]) for n in ("this", "baseline"))
    print(f"median cold: this {this:.1f} s, baseline ({args.commit}) {baseline:.1f} s, "
          f"ratio {this / baseline:.2f}")


if __name__ == "__main__":
    main()
