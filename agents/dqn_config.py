"""DQN hyper-parameters for the manoeuvre agents.

From the paper (Table 1 and Section 5): MLP state × 64 × 32 × actions, ε-greedy from
ε0 = 1 down to ε_min = 0.03, replay buffer of 1,000,000, discount γ = 0.99; actions are the
Table 1 range discretised into a grid (each option env's `DQN_BINS`). Ours: SB3 decays ε
linearly over the first 30% of training instead of ×0.995 per step; Adam lr 1e-3 and batch
64 follow the original HPRL code; the target-update period and learning start are ours.
"""

from typing import Any

POLICY_KWARGS: dict[str, Any] = {"net_arch": [64, 32]}  # paper

HYPERPARAMS: dict[str, Any] = {
    "policy_kwargs": POLICY_KWARGS,
    "exploration_initial_eps": 1.0,  # paper
    "exploration_final_eps": 0.03,  # paper
    "exploration_fraction": 0.3,  # ours
    "buffer_size": 1_000_000,  # paper
    "gamma": 0.99,  # paper
    "learning_rate": 1e-3,  # original code
    "batch_size": 64,  # original code
    "learning_starts": 500,  # ours
    "target_update_interval": 500,  # ours
    "train_freq": 1,
    "gradient_steps": 1,
    "n_steps": 1,  # paper: one-step Q-learning targets (SB3's n-step returns when > 1)
}
