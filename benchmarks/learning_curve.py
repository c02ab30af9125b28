"""A model card's learning curve: rolling success rate and return from SB3's training
monitor (`runs/STEM/monitor.monitor.csv`, written by `hprl train`), with the checkpoints
`--select-every` scored on validation seeds (`<model>.selection.json`) when given.

Run: .venv/bin/python benchmarks/learning_curve.py OUT.png [--monitor CSV] [--selection JSON]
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
    parser.add_argument("out", type=Path)
    parser.add_argument("--monitor", type=Path)
    parser.add_argument("--selection", type=Path)
    parser.add_argument("--window", type=int, default=100, help="episodes per rolling mean")
    args = parser.parse_args()
    if args.monitor is None and args.selection is None:
        parser.error("give --monitor, --selection or both")
    fig, (ax_s, ax_r) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    if args.monitor:
        log = pd.read_csv(args.monitor, skiprows=1)
        steps = log["l"].cumsum()
        ax_s.plot(steps, 100 * log["success"].astype(float).rolling(args.window, 1).mean(),
                  label=f"training episodes (rolling {args.window})")
        ax_r.plot(steps, log["r"].rolling(args.window, 1).mean(), label="training episodes")
    if args.selection:
        checks = json.loads(args.selection.read_text())
        ax_s.plot([c["steps"] for c in checks], [100 * c["success_rate"] for c in checks],
                  "o-", label="greedy policy, validation seeds")
        ax_r.plot([c["steps"] for c in checks], [c["mean_return"] for c in checks], "o-",
                  label="greedy policy, validation seeds")
    ax_s.set_ylabel("success %")
    ax_s.legend(fontsize=8, ncol=2, frameon=False, loc="lower left",
                bbox_to_anchor=(0.0, 1.0))  # above the axes: never over the data
    ax_r.set_ylabel("mean return")
    ax_r.set_xlabel("environment steps")
    fig.suptitle(args.out.stem)
    fig.tight_layout()  # makes room for the legend above the first axes
    fig.savefig(args.out, dpi=80)


if __name__ == "__main__":
    main()
