"""Town traffic at 0, 10, 40 and 120 cars: CPU ms per policy step with our fast paths and
with highway-env's own O(n²) leader search, collision checks and IDM act, same seeds, same run
(both give the same trajectories: tests/test_town_density.py), and the behaviour bars.

Run: .venv/bin/python benchmarks/bench_density.py [--steps 300] [--seeds 5] [--stock-steps 60]

Bars (at 120 cars): <= 40 ms per step and >= 7x faster than the stock search; over
`--steps` steps on each of `--seeds` seeds 0 traffic crashes, no negative speed, no red
crossed, nobody standing still 30 s or more but behind a red.
"""

from __future__ import annotations

import argparse

from hprl.agents.town.stats import traffic_stats

DENSITIES = (0, 10, 40, 120)
MAX_MS, MIN_RATIO, MAX_STUCK_S = 40.0, 7.0, 30.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=300, help="policy steps per seed")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0 .. N-1 at 120 cars")
    parser.add_argument("--stock-steps", type=int, default=60,
                        help="policy steps of each stock-search measurement (it is slow)")
    args = parser.parse_args()
    print(f"{'cars':>5} {'on map':>7} {'grid ms/step':>13} {'stock ms/step':>14} {'ratio':>6}")
    ratio = ms = 0.0
    for n in DENSITIES:
        grid = traffic_stats(n, args.stock_steps, seed=0)
        stock = traffic_stats(n, args.stock_steps, seed=0, indexed=False)
        ratio, ms = stock.ms_per_step / max(grid.ms_per_step, 1e-9), grid.ms_per_step
        print(f"{n:>5} {grid.mean_vehicles:>7.1f} {grid.ms_per_step:>13.1f} "
              f"{stock.ms_per_step:>14.1f} {ratio:>5.1f}x", flush=True)
    print(f"\n120 cars, {args.steps} steps ({args.steps / 5:.0f} s) per seed:")
    print(f"{'seed':>5} {'on map':>7} {'ms/step':>8} {'crashes':>8} {'min speed':>10} "
          f"{'red crossed':>12} {'stuck>=20s':>11} {'longest still s':>16}")
    worst = {"crashes": 0, "min_speed": float("inf"), "red": 0, "stuck_s": 0.0, "ms": 0.0}
    for seed in range(args.seeds):
        s = traffic_stats(120, args.steps, seed)
        print(f"{seed:>5} {s.mean_vehicles:>7.1f} {s.ms_per_step:>8.1f} {s.traffic_crashes:>8} "
              f"{s.min_speed:>10.2f} {s.red_crossings:>12} {s.stuck:>11} "
              f"{s.longest_stuck_s:>16.1f}", flush=True)
        worst["crashes"] += s.traffic_crashes
        worst["red"] += s.red_crossings
        worst["min_speed"] = min(worst["min_speed"], s.min_speed)
        worst["stuck_s"] = max(worst["stuck_s"], s.longest_stuck_s)
        worst["ms"] = max(worst["ms"], s.ms_per_step)
    bars = [
        (f"120 cars: {ms:.1f} ms/step <= {MAX_MS:.0f} (stock-size run)", ms <= MAX_MS),
        (f"120 cars: {ratio:.1f}x the stock search >= {MIN_RATIO:.0f}x", ratio >= MIN_RATIO),
        (f"traffic crashes {worst['crashes']} == 0", worst["crashes"] == 0),
        (f"lowest speed {worst['min_speed']:.2f} >= 0", worst["min_speed"] >= 0.0),
        (f"red lights crossed {worst['red']} == 0", worst["red"] == 0),
        (f"longest standstill not behind a red {worst['stuck_s']:.1f} s < {MAX_STUCK_S:.0f}",
         worst["stuck_s"] < MAX_STUCK_S),
    ]
    print()
    for text, ok in bars:
        print(f"{'met   ' if ok else 'MISSED'} {text}")


if __name__ == "__main__":
    main()
