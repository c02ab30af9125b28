"""DDPG hyper-parameters for the manoeuvre agents.

From the paper: replay buffer of 1,000,000 and γ = 0.99 (Section 5); continuous actions
inside the Table 1 range. The paper's DDPG networks (Table 1) concatenate a radar point-cloud
branch (512 × 256) with the state; our envs expose only the paper's state tuple, so the radar
branch has nothing to read. Ours: actor and critic are both the DQN-sized state × 64 × 32 MLP,
Gaussian exploration noise σ = 0.2 on the [-1, 1] action scale, SB3's default soft target
update τ = 0.005, lr 1e-3, batch 64.
"""

from typing import Any

POLICY_KWARGS: dict[str, Any] = {"net_arch": [64, 32]}  # ours (paper's needs radar input)
NOISE_SIGMA = 0.2  # ours

HYPERPARAMS: dict[str, Any] = {
    "policy_kwargs": POLICY_KWARGS,
    "buffer_size": 1_000_000,  # paper
    "gamma": 0.99,  # paper
    "learning_rate": 1e-3,  # ours
    "batch_size": 64,  # ours
    "learning_starts": 500,  # ours
    "tau": 0.005,  # SB3 default
    "train_freq": 1,
    "gradient_steps": 1,
}
