"""Issue 10's baseline bar on a small count: `benchmarks/bench_town_baselines.py` itself
(a uniformly random policy, and the best constant action swept over Table 1's ranges) on
every town option env, against the shipped town models on the same seeds."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from hprl.agents.town.learning import TOWN_OPTIONS

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "bench_town_baselines.py"
#: success points a trained model must score over the better baseline here. The bar is 40
#: on 50 episodes (docs/performance.md); a 10-episode rate moves in steps of 10 points
#: (change_left_lane's DQN: 90% on these 10 seeds, 98% on 50; change_right_lane's best
#: constant, chosen on the next 10, 70% here, 44% on 50), so 20 here.
SMALL_COUNT_MARGIN = 20


def test_shipped_town_models_beat_random_and_constant_actions() -> None:
    """10 seeded episodes per policy and the benchmark's 5 × 5 grid of constants: a model
    that lost its skill, or a scene a constant solves, fails."""
    res = subprocess.run([sys.executable, str(BENCH), "--episodes", "10", "--grid", "5"],
                         capture_output=True, text=True, timeout=600, check=False)
    assert res.returncode == 0, res.stderr
    rows = res.stdout.splitlines()[1:]
    assert [row.split()[0] for row in rows] == list(TOWN_OPTIONS)
    for row in rows:
        margins = [int(m) for m in re.findall(r"margin ([+-]\d+)", row)]
        assert len(margins) == 2 and min(margins) >= SMALL_COUNT_MARGIN, row  # DQN, DDPG
