"""A model card's learning curve: rolling success rate and return from SB3's training
monitor (`runs/STEM/monitor.monitor.csv`, written by `hprl train`), with the checkpoints
`--select-every` scored on validation seeds (`<model>.selection.json`) when given.

Run: .venv/bin/python benchmarks/learning_curve.py MONITOR_CSV OUT.png [--selection JSON]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("monitor", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--selection", type=Path)
    parser.add_argument("--window", type=int, default=100, help="episodes per rolling mean")
    args = parser.parse_args()
    log = pd.read_csv(args.monitor, skiprows=1)
    steps = log["l"].cumsum()
    fig, (ax_s, ax_r) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    ax_s.plot(steps, 100 * log["success"].astype(float).rolling(args.window, 1).mean(),
              label=f"training episodes (rolling {args.window})")
    if args.selection:
        checks = json.loads(args.selection.read_text())
        ax_s.plot([c["steps"] for c in checks], [100 * c["success_rate"] for c in checks],
                  "o-", label="greedy policy, validation seeds")
    ax_s.set_ylabel("success %")
    ax_s.legend(fontsize=8)
    ax_r.plot(steps, log["r"].rolling(args.window, 1).mean())
    ax_r.set_ylabel("return")
    ax_r.set_xlabel("environment steps")
    fig.suptitle(args.monitor.parent.name)
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)


if __name__ == "__main__":
    main()
