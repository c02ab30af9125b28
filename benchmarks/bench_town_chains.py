"""Handover chains on the town (issue 10's list) with the Table 1 reference controllers as
stand-in agents: success % per chain over seeded episodes, and how far failed chains got.

The bar (>= 95% per chain for both algorithms) is for the retrained models; this measures
that the handovers are feasible and where the reference controllers fall short.
Run: .venv/bin/python benchmarks/bench_town_chains.py [--episodes N]
"""

from __future__ import annotations

import argparse

from hprl.agents.town.chains import CHAINS, evaluate_chain
from hprl.agents.town.reference import REFERENCE


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=50)
    args = parser.parse_args()
    print(f"{'chain':<48} {'success %':>9}  options completed: episodes")
    for key, (names, _) in CHAINS.items():
        policies = [lambda env, obs, n=n: REFERENCE[n](env) for n in names]
        stats = evaluate_chain(names, policies, args.episodes, 1000)
        print(f"{key:<48} {100 * stats.success_rate:>9.0f}  {stats.completed}", flush=True)


if __name__ == "__main__":
    main()
