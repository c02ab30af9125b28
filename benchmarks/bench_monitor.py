#!/usr/bin/env python3
"""Monitor throughput and compile time against rtamt 0.4.10 and reelay 25.0.0.

Run from the repository root with the project's interpreter:

    .venv/bin/python benchmarks/bench_monitor.py [--steps 1000000] [--tool-steps 100000]

The competitors live in their own venv (`benchmarks/.venv`, made from
`benchmarks/requirements.txt` on first use: `python3.11 -m venv benchmarks/.venv &&
benchmarks/.venv/bin/pip install -r benchmarks/requirements.txt`); this script runs itself
there with `--tools` on the same trace. Every process also times a hand-written 2-state
automaton (inline loop) so that ratios can be normalised on a noisy machine. Throughput is
steps per CPU second (`time.process_time`), best of a few repetitions.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TOOLS_VENV = ROOT / "benchmarks" / ".venv"
FUTURE = "G((!red & X red) -> X(stop W !red))"
RBAR = "G((!red & X red) -> X(!red Rbar stop))"
PAST = "G((red S (red & Y !red)) -> stop)"
SPEC = f"""signal red : bool
signal stop : bool
property future : {FUTURE}
property rbar : {RBAR}
property past : {PAST}
"""


def make_trace(n: int, seed: int = 2026) -> tuple[np.ndarray, np.ndarray]:
    """Red phases of ~50 steps; the car stops on red except for rare slips."""
    rng = np.random.default_rng(seed)
    flips = rng.random(n) < 0.02
    red = (np.cumsum(flips) % 2).astype(bool)
    stop = np.where(red, rng.random(n) < 0.999, rng.random(n) < 0.1)
    return red, stop


def rate(fn: Callable[[], object], steps: int, repeat: int = 3) -> float:
    """Steps per CPU second, best of `repeat`."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return steps / max(best, 1e-9)


def handwritten(red: list[bool], stop: list[bool]) -> int:
    """The 2-state automaton of the red-light rule, inline: flags steps that violate it."""
    active, prev, flagged = False, True, 0
    for r, s in zip(red, stop, strict=True):
        if r and (active or not prev):
            active = True
            if not s:
                flagged += 1
        else:
            active = False
        prev = r
    return flagged


def first_flag(red: list[bool], stop: list[bool]) -> int | None:
    """The first step `handwritten` flags (the cross-check, not timed)."""
    active, prev = False, True
    for i, (r, s) in enumerate(zip(red, stop, strict=True)):
        if r and (active or not prev):
            active = True
            if not s:
                return i
        else:
            active = False
        prev = r
    return None


# ---------------------------------------------------------------------------------------
# competitors (run inside benchmarks/.venv)


def tools(trace: Path, steps: int, rtamt_steps: int) -> dict[str, float]:
    import rtamt
    from reelay.discrete_timed_monitor import discrete_timed_monitor

    data = np.load(trace)
    red, stop = data["red"][:steps].tolist(), data["stop"][:steps].tolist()
    out = {"handwritten": rate(lambda: handwritten(red, stop), len(red))}

    def reelay_run() -> None:
        m = discrete_timed_monitor(pattern="({red} since ({red} and pre(not {red}))) -> {stop}")
        update = m.update
        for r, s in zip(red, stop, strict=True):
            update({"red": r, "stop": s})

    out["reelay"] = rate(reelay_run, len(red), repeat=1)

    def rtamt_spec() -> rtamt.StlDiscreteTimeSpecification:
        spec = rtamt.StlDiscreteTimeSpecification()
        spec.declare_var("red", "float")
        spec.declare_var("stop", "float")
        spec.spec = "((red >= 0.5) since ((red >= 0.5) and prev(red < 0.5))) -> (stop >= 0.5)"
        spec.parse()
        return spec

    n_rtamt = min(len(red), rtamt_steps)
    fr = [float(x) for x in red[:n_rtamt]]
    fs = [float(x) for x in stop[:n_rtamt]]

    def rtamt_online() -> None:
        spec = rtamt_spec()
        for i in range(n_rtamt):
            spec.update(i, [("red", fr[i]), ("stop", fs[i])])

    def rtamt_offline() -> None:
        spec = rtamt_spec()
        t = list(range(n_rtamt))
        spec.evaluate({"time": t, "red": fr, "stop": fs})

    out["rtamt_online"] = rate(rtamt_online, n_rtamt, repeat=1)
    out["rtamt_offline"] = rate(rtamt_offline, n_rtamt, repeat=1)
    return out


def ensure_tools_venv() -> Path:
    python = TOOLS_VENV / "bin" / "python"
    if not python.exists():
        subprocess.run(["python3.11", "-m", "venv", str(TOOLS_VENV)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "-q", "-r",
                        str(ROOT / "benchmarks" / "requirements.txt")], check=True)
    return python


# ---------------------------------------------------------------------------------------
# ours (run with the project's interpreter)


def ours(red_arr: np.ndarray, stop_arr: np.ndarray) -> dict[str, float]:
    from hprl.codegen import write
    from hprl.ltl import parse_formula, parse_spec
    from hprl.monitors import build_automaton, compile_monitor
    from hprl.monitors.trace import check_columns, run_letters

    red, stop = red_arr.tolist(), stop_arr.tolist()
    n = len(red)
    out = {"handwritten": rate(lambda: handwritten(red, stop), n)}

    tmp = Path(tempfile.mkdtemp())
    (tmp / "bench.ltl").write_text(SPEC)
    spec = parse_spec(SPEC, file=str(tmp / "bench.ltl"))
    write(spec, tmp / "gen")
    sys.path.insert(0, str(tmp / "gen"))
    import bench_monitor as gen  # the generated module

    for prop in ("future", "rbar", "past"):
        def generated(cls: type = gen.PROPERTIES[prop]) -> None:
            step = cls().step
            for r, s in zip(red, stop, strict=True):
                step(r, s)

        out[f"generated_{prop}"] = rate(generated, n)

    mon = compile_monitor(RBAR)
    rows = [{"red": bool(x & 1), "stop": bool(x & 2)} for x in range(4)]
    letters = (red_arr.astype(np.int64) | (stop_arr.astype(np.int64) << 1))
    dict_rows = [rows[x] for x in letters.tolist()]

    def monitor_step() -> None:
        step = mon.step
        mon.reset()
        for row in dict_rows:
            step(row)

    out["Monitor.step"] = rate(monitor_step, n)
    auto = mon.automaton
    out["offline_run_letters"] = rate(lambda: run_letters(auto, letters), n)
    cols = {"red": red_arr, "stop": stop_arr}
    out["offline_check_columns_3_props"] = rate(lambda: check_columns(spec, cols), n)
    one = parse_spec(f"signal red : bool\nsignal stop : bool\nproperty rbar : {RBAR}\n")
    out["offline_check_columns_1_prop"] = rate(lambda: check_columns(one, cols), n)

    # agreement: every monitor is decided (violated) where the hand-written one first flags
    decided = {run_letters(compile_monitor(t).automaton, letters)[1] for t in (FUTURE, RBAR, PAST)}
    step = gen.PROPERTIES["rbar"]().step
    decided.add(next((i for i, (r, s) in enumerate(zip(red, stop, strict=True))
                      if step(r, s) == "violated"), None))
    assert decided == {first_flag(red, stop)}, decided

    from hprl.ltl import load_spec

    driving = load_spec(ROOT / "specs" / "driving.ltl")
    for name, p in driving.properties.items():
        t0 = time.perf_counter()
        build_automaton(p.formula)
        out[f"compile_ms_{name}"] = (time.perf_counter() - t0) * 1e3
    ps = [f"p{i}" for i in range(12)]
    big = parse_formula(f"G(({' & '.join(ps[:5])} & X {ps[5]}) -> "
                        f"X(({ps[6]} | {ps[7]}) Rbar ({' & '.join(ps[8:])})))")
    t0 = time.perf_counter()
    build_automaton(big)
    out["compile_ms_12_props"] = (time.perf_counter() - t0) * 1e3
    mixed = parse_formula("G((p0 & X p1) -> X((p2 | p3 | p4) Rbar "
                          "(p5 & (p6 S p7) & !p8 & (p9 | p10) & Y p11)))")
    t0 = time.perf_counter()
    build_automaton(mixed)
    out["compile_ms_12_props_with_past"] = (time.perf_counter() - t0) * 1e3
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--tool-steps", type=int, default=100_000, help="steps for reelay")
    ap.add_argument("--rtamt-steps", type=int, default=20_000,
                    help="steps for rtamt (about 50 s per million steps)")
    ap.add_argument("--tools", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.tools:
        print(json.dumps(tools(args.tools, args.tool_steps, args.rtamt_steps)))
        return

    red, stop = make_trace(args.steps)
    trace = Path(tempfile.mkdtemp()) / "trace.npz"
    np.savez(trace, red=red, stop=stop)
    python = ensure_tools_venv()
    theirs = json.loads(subprocess.run(
        [str(python), __file__, "--tools", str(trace), "--tool-steps", str(args.tool_steps),
         "--rtamt-steps", str(args.rtamt_steps)],
        check=True, capture_output=True, text=True).stdout)
    mine = ours(red, stop)

    print(f"trace: {args.steps:,} steps ({int(red.sum()):,} red); CPU steps/s, best of 3 "
          f"(reelay: first {min(args.tool_steps, args.steps):,} steps, rtamt: first "
          f"{min(args.rtamt_steps, args.steps):,}, one run each)")
    print(f"{'measure':34} {'steps/s':>14} {'/ hand-written':>15}")
    for label, table in (("ours", mine), ("tools", theirs)):
        hand = table["handwritten"]
        for k, v in table.items():
            if not k.startswith("compile"):
                print(f"{label + ': ' + k:34} {v:14,.0f} {v / hand:15.3f}")
    print()
    gen_rate = min(mine[f"generated_{p}"] for p in ("future", "rbar", "past"))
    norm = mine["handwritten"] / theirs["handwritten"]  # machine-speed drift between processes
    for tool in ("reelay", "rtamt_online", "rtamt_offline"):
        raw = gen_rate / theirs[tool]
        print(f"generated (slowest of 3) vs {tool:14} {raw:10.1f}x  "
              f"(normalised by hand-written: {raw / norm:.1f}x)")
    # like for like: our offline path (propositions + letters + run) against rtamt's
    raw = mine["offline_check_columns_1_prop"] / theirs["rtamt_offline"]
    print(f"offline (1 property) vs rtamt_offline  {raw:10.1f}x  "
          f"(normalised by hand-written: {raw / norm:.1f}x)")
    print()
    for k, v in mine.items():
        if k.startswith("compile"):
            print(f"{k:34} {v:10.1f} ms")


if __name__ == "__main__":
    main()
