"""hprl: hierarchical program-triggered RL with LTL safety shields."""
