"""The manoeuvres and learning algorithms by name, importable without highway-env or torch.

One list serves the envs, the shipped models and the command line.
"""

#: The paper's five manoeuvres (Section 4.1), in canonical order.
NAMES = ("drive_straight", "left_turn", "right_turn", "change_left_lane", "change_right_lane")
#: The two learners of Table 1.
ALGO_NAMES = ("dqn", "ddpg")
