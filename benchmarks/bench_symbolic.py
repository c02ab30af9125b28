#!/usr/bin/env python3
"""Symbolic monitors: compile time and memory where the letter table would be 2^n wide.

Run from the repository root with the project's interpreter:

    .venv/bin/python benchmarks/bench_symbolic.py [--steps 1000000] [--quick]
    .venv/bin/python benchmarks/bench_symbolic.py --only-shared    # tables 4 and 5
    .venv/bin/python benchmarks/bench_symbolic.py --only-compile   # table 5

Every case runs in a fresh subprocess, so its peak RSS is its own. Times are CPU seconds.
Baselines measured in the same run: the dense, letter-by-letter construction (the test
oracle `tests/monitor_reference.py`, the algorithm the monitors used before guards) where
it finishes, and a hand-written loop for the generated module's throughput.

1. `G(p0 -> X p1) & G(p2 -> X p3) & ...`, 8…32 atoms: `compile_monitor` (the product of
   the atom-disjoint parts), the whole minimal automaton (`build_automaton`, while it
   fits 10 s; "refused" where the edge budget stops it, with the seconds it took), and the
   dense construction.
2. `G(a -> X^n b)`, n = 8…30, on a 1,000,000-step trace (a lane change is triggered on 1%
   of the steps, or 5% for the hard row; b always holds): `hprl-ltl monitor`'s offline
   run, on the fly past the state limit.
3. One property over 32 atoms (`G(p0 & … & p19 & X p20 -> X((p21|…|p25) Rbar (p26 & …
   & p31)))`): compile, and the generated module's `step` against a hand-written loop.
4. Conjunctions whose conjuncts share atoms (`G(p0 -> X p1) & G(p1 -> X p2) & ...`, and
   the until, release, past and mixed families of `tests/test_monitors_product.py`), 8 and
   16 atoms: `compile_monitor` + 200,000 `Monitor.step_letter` calls, on a trace of random
   letters, each replaced by the conjunction's witness letter where it would violate (so
   the trace stays pending and keeps reaching new states). Beside it, the same on the
   code of `--baseline` (default: the commit before the product of shared-atom conjuncts),
   run from a `git archive` copy in a subprocess, '-' where it runs past 60 s (8 atoms) or
   30 s (16 atoms).
5. `hprl-ltl compile` on specs whose construction explodes (`G F b0 & … & G F b11`,
   `F b0 U … U F b11`, 30 nested `U` over three atoms, `G((b0 S b1) & … & (b11 S b0))`,
   and the 16-atom next and until families): the command's CPU seconds and exit status
   (0: module written, 2: refused with one error line), with the default state limit and
   with `--max-states 500`, beside the baseline's (killed after 30 s).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
BASELINE = "1428707"  # the code before conjuncts sharing atoms ran as products
SHARED_STEPS = 200_000
BASELINE_TIMEOUT = {8: 60, 16: 30}  # s; the issue measured the baseline at 2.4-15 s on 8
# atoms and over 120 s on 16


def family(atoms: int) -> str:
    return " & ".join(f"G(p{2 * i} -> X p{2 * i + 1})" for i in range(atoms // 2))


def chain(n: int) -> str:
    return "G(a -> " + "X " * n + "b)"


WIDE = ("G(" + " & ".join(f"p{i}" for i in range(20)) + " & X p20 -> X((" +
        " | ".join(f"p{i}" for i in range(21, 26)) + ") Rbar (" +
        " & ".join(f"p{i}" for i in range(26, 32)) + ")))")


def shared(kind: str, atoms: int) -> str:
    from conjunction_families import family

    return family(kind, atoms)


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def case(kind: str, arg: str, steps: int) -> dict[str, float]:
    """One measurement, in this (fresh) process."""
    import numpy as np

    from hprl.ltl import parse_formula
    from hprl.monitors import StateLimitError, build_automaton, compile_monitor

    out: dict[str, float] = {}
    if kind == "shared_trace":  # arg: family:atoms:file; written with this code's witness
        from hprl.monitors.product import witness

        fam, n, path = arg.split(":", 2)
        f = parse_formula(shared(fam, int(n)))
        machine = compile_monitor(f).machine
        c = witness(f, 10_000)
        assert c is not None
        rng = np.random.default_rng(24)
        word = rng.integers(0, 1 << int(n), steps).tolist()
        s = machine.initial
        for i, x in enumerate(word):
            t = machine.successor(s, x)
            if machine.verdicts[t] == "violated":
                word[i] = c
                t = machine.successor(s, c)
            s = t
        np.save(path, np.asarray(word, dtype=np.int64))
    elif kind == "shared":  # arg: family:atoms:file; runs on this code or the baseline's
        fam, n, path = arg.split(":", 2)
        letters = np.load(path).tolist()
        t0 = time.process_time()
        m = compile_monitor(parse_formula(shared(fam, int(n))))
        step = m.step_letter
        pending = sum(step(x) == "pending" for x in letters)
        out["seconds"] = time.process_time() - t0
        out["pending"] = pending
        out["machine"] = {"Automaton": 0, "OnTheFly": 1, "Product": 2}[
            type(m.machine).__name__]
    elif kind in ("family", "family_explicit", "family_dense"):
        f = parse_formula(family(int(arg)))
        t0 = time.process_time()
        if kind == "family":
            m = compile_monitor(f)
            out["states"] = m.num_states
        elif kind == "family_explicit":
            try:
                out["states"] = build_automaton(f).num_states
            except StateLimitError:  # the edge budget: refused, and how fast
                out["states"] = -1
        else:
            from monitor_reference import dense_monitor

            out["states"] = len(dense_monitor(f)[0])
        out["seconds"] = time.process_time() - t0
    elif kind == "chain":
        from hprl.monitors.trace import run_letters

        n, p = arg.split("@")
        rng = np.random.default_rng(2026)
        word = (rng.random(steps) < float(p)).astype(np.int64) | 2  # b always true
        t0 = time.process_time()
        m = compile_monitor(parse_formula(chain(int(n))))
        _, decided = run_letters(m.machine, word)
        out["seconds"] = time.process_time() - t0
        out["states"] = m.num_states
        out["on_the_fly"] = float(type(m.machine).__name__ == "OnTheFly")
        assert decided is None
    elif kind == "wide":
        from hprl.codegen import write
        from hprl.ltl import parse_spec

        names = [f"p{i}" for i in range(32)]
        text = "".join(f"signal {x} : bool\n" for x in names) + f"property wide : {WIDE}\n"
        tmp = Path(tempfile.mkdtemp())
        t0 = time.process_time()
        spec = parse_spec(text, file=str(tmp / "wide.ltl"))
        write(spec, tmp)
        out["compile_seconds"] = time.process_time() - t0
        sys.path.insert(0, str(tmp))
        import wide_monitor  # the generated module

        rng = np.random.default_rng(7)
        rows = [tuple(r) for r in (rng.random((steps, 32)) < 0.95).tolist()]
        step = wide_monitor.wide().step

        def generated() -> None:
            for r in rows:
                step(*r)

        def handwritten() -> None:  # the same rule by hand, as an inline loop
            before, active = False, False
            for r in rows:
                active = active or (before and r[20])
                if active and any(r[21:26]):
                    active = False
                elif active and not all(r[26:32]):
                    break  # violated: decided for good
                before = all(r[:20])

        for name, fn in (("generated", generated), ("handwritten", handwritten)):
            best = float("inf")
            for _ in range(3):
                t0 = time.process_time()
                fn()
                best = min(best, time.process_time() - t0)
            out[f"{name}_steps_per_s"] = steps / best
    out["peak_mb"] = peak_mb()
    return out


def run(kind: str, arg: str, steps: int, timeout: float,
        code: Path | None = None) -> dict[str, float] | None:
    """One case in a fresh process: on this checkout, or on the code unpacked at `code`
    (its folder is put first on the import path, so `import hprl` finds it)."""
    env = None if code is None else {**os.environ, "PYTHONPATH": str(code)}
    try:
        res = subprocess.run([sys.executable, __file__, "--case", kind, arg, "--steps",
                              str(steps)], capture_output=True, text=True, timeout=timeout,
                             check=True, env=env)
    except subprocess.TimeoutExpired:
        return None
    return dict(json.loads(res.stdout.splitlines()[-1]))


def unpack(rev: str, into: Path) -> Path:
    """The code of `rev`, as `into/hprl` (a checkout's root is a package: __init__.py)."""
    (into / "hprl").mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True,
                             check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into / "hprl")], input=archive, check=True)
    return into


def compile_cpu(spec: Path, out: Path, timeout: float, code: Path | None = None,
                limit: tuple[str, ...] = ()) -> tuple[int, float] | None:
    """`hprl-ltl compile` in a fresh process: (exit status, its CPU seconds), None if
    killed at `timeout`."""
    env = None if code is None else {**os.environ, "PYTHONPATH": str(code)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    try:
        # cwd: not the checkout, whose hprl/ folder `-c` would import ahead of PYTHONPATH
        res = subprocess.run([sys.executable, "-c", "from hprl.cli import ltl_main; ltl_main()",
                              "compile", str(spec), "-o", str(out), *limit],
                             capture_output=True, text=True, timeout=timeout, env=env,
                             cwd=spec.parent)
    except subprocess.TimeoutExpired:
        return None
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return res.returncode, (after.ru_utime + after.ru_stime - before.ru_utime
                            - before.ru_stime)


def compile_specs(baseline: str) -> None:
    """Table 5: compile never hangs (and the baseline's, on the same specs)."""
    from conjunction_families import SPECS, spec_text

    tmp = Path(tempfile.mkdtemp())
    code = unpack(baseline, tmp / "base")

    print("\n5. hprl-ltl compile: CPU s of the command (exit status: 0 written, 2 refused); "
          "baseline '-' = killed after 30 s")
    print(f"{'spec':>8} {'default':>12} {'--max-states 500':>17} {'baseline':>12}")

    def cell(r: tuple[int, float] | None) -> str:
        return "-" if r is None else f"{r[1]:.2f} (rc {r[0]})"

    for name, (atoms, formula) in SPECS.items():
        spec = tmp / f"{name}.ltl"
        spec.write_text(spec_text(atoms, formula))
        new = compile_cpu(spec, tmp / f"out_{name}", 120)
        small = compile_cpu(spec, tmp / f"out_{name}_500", 120, limit=("--max-states", "500"))
        old = compile_cpu(spec, tmp / f"old_{name}", 30, code)
        print(f"{name:>8} {cell(new):>12} {cell(small):>17} {cell(old):>12}")
    shutil.rmtree(tmp)


def shared_atoms(baseline: str) -> None:
    """Table 4: this code and the baseline's, on the same traces."""
    print(f"\n4. conjuncts sharing atoms: compile + {SHARED_STEPS:,} online steps, CPU s "
          f"(fresh process each); baseline = {baseline}, '-' = over 60 s (8 atoms) or "
          "30 s (16)")
    print(f"{'family':>8} {'atoms':>5} {'machine':>8} {'seconds':>8} {'baseline':>9} "
          f"{'ratio':>7} {'pending':>8}")
    tmp = Path(tempfile.mkdtemp())
    code = unpack(baseline, tmp / "base")
    machines = {0: "minimal", 1: "on fly", 2: "product"}
    for fam in ("next", "until", "release", "past", "mixed"):
        for n in (8, 16):
            arg = f"{fam}:{n}:{tmp / f'{fam}{n}.npy'}"
            run("shared_trace", arg, SHARED_STEPS, 600)
            new = run("shared", arg, SHARED_STEPS, 120)
            assert new is not None
            old = run("shared", arg, SHARED_STEPS, BASELINE_TIMEOUT[n], code)
            if old is not None:
                assert old["pending"] == new["pending"], (fam, n)  # the same verdicts
            base = "-" if old is None else f"{old['seconds']:.2f}"
            ratio = "" if old is None else f"{old['seconds'] / new['seconds']:.1f}x"
            print(f"{fam:>8} {n:>5} {machines[int(new['machine'])]:>8} "
                  f"{new['seconds']:>8.2f} {base:>9} {ratio:>7} {new['pending']:>8.0f}")
    shutil.rmtree(tmp)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--quick", action="store_true", help="fewer rows, smaller trace")
    ap.add_argument("--baseline", default=BASELINE, help="the revision table 4 compares "
                    f"with (default {BASELINE})")
    ap.add_argument("--only-shared", action="store_true", help="only tables 4 and 5")
    ap.add_argument("--only-compile", action="store_true", help="only table 5")
    ap.add_argument("--case", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        print(json.dumps(case(args.case[0], args.case[1], args.steps)))
        return
    if args.only_shared or args.only_compile:
        if args.only_shared:
            shared_atoms(args.baseline)
        compile_specs(args.baseline)
        return
    steps = 100_000 if args.quick else args.steps

    print("1. G(p0 -> X p1) & G(p2 -> X p3) & ...: CPU s, peak MB (fresh process each); "
          "'-' = over 10 s")
    print(f"{'atoms':>5} {'states':>7} {'compile_monitor':>16} {'MB':>6} "
          f"{'whole automaton':>16} {'dense (before)':>15} {'dense / whole':>14}")
    for atoms in ((8, 12, 16, 32) if args.quick else (8, 10, 12, 14, 16, 20, 24, 28, 32)):
        mon = run("family", str(atoms), steps, 120)
        assert mon is not None
        whole = run("family_explicit", str(atoms), steps, 10) if atoms <= 16 else None
        dense = run("family_dense", str(atoms), steps, 10) if atoms <= 14 else None

        def cell(r: dict[str, float] | None) -> str:
            if r is not None and r["states"] < 0:
                return f"refused {r['seconds']:.1f}"
            return "-" if r is None else f"{r['seconds']:.3f}"

        ratio = (f"{dense['seconds'] / whole['seconds']:.1f}x"
                 if dense and whole and whole["states"] > 0 else "")
        print(f"{atoms:>5} {2 ** (atoms // 2) + 1:>7} {mon['seconds']:>16.3f} "
              f"{mon['peak_mb']:>6.0f} {cell(whole):>16} {cell(dense):>15} {ratio:>14}")

    print(f"\n2. G(a -> X^n b) on a {steps:,}-step trace: CPU s (compile + run), peak MB")
    print(f"{'n':>3} {'a on':>5} {'machine':>10} {'states':>8} {'seconds':>8} {'MB':>6}")
    for n, p in ([(8, 0.01), (12, 0.01), (30, 0.01), (30, 0.05)] if args.quick else
                 [(8, 0.01), (10, 0.01), (12, 0.01), (14, 0.01), (16, 0.01), (20, 0.01),
                  (24, 0.01), (30, 0.01), (30, 0.05)]):
        r = run("chain", f"{n}@{p}", steps, 600)
        assert r is not None
        kind = "on the fly" if r["on_the_fly"] else "minimal"
        print(f"{n:>3} {p:>5.0%} {kind:>10} {r['states']:>8.0f} {r['seconds']:>8.2f} "
              f"{r['peak_mb']:>6.0f}")

    r = run("wide", "32", min(steps, 200_000), 600)
    assert r is not None
    print("\n3. one property over 32 atoms, generated module (hprl-ltl compile)")
    print(f"  compile (check + construction + write): {r['compile_seconds']:.3f} s")
    print(f"  generated step: {r['generated_steps_per_s']:,.0f} steps/s; hand-written loop "
          f"{r['handwritten_steps_per_s']:,.0f} steps/s; ratio "
          f"{r['generated_steps_per_s'] / r['handwritten_steps_per_s']:.2f}")
    shared_atoms(args.baseline)
    compile_specs(args.baseline)


if __name__ == "__main__":
    main()
