#!/usr/bin/env python3
"""Shield synthesis time and per-step overhead against a pass-through, in one run.

Run from the repository root with the project's interpreter:

    .venv/bin/python benchmarks/bench_shield.py [--steps 20000]

Synthesis: `Shield.from_spec` on the shipped spec (game, z3 witnesses, module generation
and loading), CPU seconds, best of 3. Overhead: the same seeded stream of observations and
proposed controls stepped through (a) a pass-through that only converts and validates the
inputs as the shield does, and (b) the shield (the generated module, contracts included);
per-step CPU µs and the difference.
"""

from __future__ import annotations

import argparse
import random
import time
from pathlib import Path

from hprl.ltl import load_spec
from hprl.monitors.signals import check_value
from hprl.shield import Shield

ROOT = Path(__file__).resolve().parent.parent


def stream(n: int, seed: int = 7) -> list[tuple[dict[str, object], dict[str, float]]]:
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        obs: dict[str, object] = {
            "light": rng.choice(["green"] * 8 + ["yellow", "red"]),
            "speed": rng.uniform(0, 20), "dist_lead": rng.choice([10.0, 30.0, 60.0]),
            "lat_gap": rng.choice([0.5, 2.0, 3.0]), "lane_change": rng.random() < 0.05,
            "lane_change_away": False, "in_junction": rng.random() < 0.1,
            "priority_ego": 1, "priority_other": rng.choice([0, 2]),
            "target_gap": rng.choice([5.0, 20.0])}
        ctrl = {"throttle": rng.uniform(0, 1), "brake": 0.0, "steer": rng.uniform(-0.2, 0.2)}
        out.append((obs, ctrl))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    args = ap.parse_args()
    spec = load_spec(ROOT / "specs" / "driving.ltl")
    best = float("inf")
    for _ in range(3):
        t0 = time.process_time()
        shield = Shield.from_spec(spec)
        best = min(best, time.process_time() - t0)
    print(f"synthesis of {len(spec.properties)} properties: {best:.3f} s "
          f"({len(shield.game.winning)} winning states)")

    rows = stream(args.steps)
    sigs = spec.signals

    def passthrough() -> None:
        for obs, ctrl in rows:
            for name, value in obs.items():
                check_value(sigs[name], value)
            for name, value in ctrl.items():
                check_value(sigs[name], value)

    def shielded() -> None:
        shield.reset()
        step = shield.step
        for obs, ctrl in rows:
            step(obs, ctrl)

    timing = {}
    for name, fn in (("pass-through", passthrough), ("shield", shielded)):
        t = float("inf")
        for _ in range(3):
            t0 = time.process_time()
            fn()
            t = min(t, time.process_time() - t0)
        timing[name] = t / len(rows) * 1e6
        print(f"{name:>13}: {timing[name]:7.2f} µs/step")
    print(f"shield overhead: {timing['shield'] - timing['pass-through']:.2f} µs/step "
          f"({timing['shield'] / timing['pass-through']:.1f}x the pass-through)")


if __name__ == "__main__":
    main()
