"""The agents and learning algorithms by name, importable without highway-env or torch.

One list serves the town's option envs, the shipped models and the command line.
"""

#: The paper's five manoeuvres (Section 4.1), in canonical order.
NAMES = ("drive_straight", "left_turn", "right_turn", "change_left_lane", "change_right_lane")
#: The agents: the town's options, the five manoeuvres and crossing a junction straight on
#: (the paper's drive-straight agent does both; the town splits them at the stop line,
#: where the program decides whether the ego may go).
TOWN_NAMES = (*NAMES, "straight_through")
#: The two learners of Table 1.
ALGO_NAMES = ("dqn", "ddpg")
#: Seeds are 0 .. MAX_SEED: SB3's `set_random_seed` seeds numpy's legacy 32-bit generator.
MAX_SEED = 2**32 - 1


def seed_problem(first: int, count: int = 1) -> str | None:
    """Why seeds `first .. first + count - 1` cannot be used, or None."""
    if first < 0 or first + count - 1 > MAX_SEED:
        more = f" (with the {count - 1} after it)" if count > 1 and first >= 0 else ""
        return f"seed {first}{more} is out of range: seeds are 0 .. {MAX_SEED}"
    return None


def agent_problem(name: str) -> str | None:
    """Why `name` is not an agent (`TOWN_NAMES`), or None."""
    if name in TOWN_NAMES:
        return None
    return f"unknown agent {name!r}; expected one of: {', '.join(TOWN_NAMES)}"


def check_name(name: str) -> None:
    """A ValueError unless `name` is an agent (`agent_problem`)."""
    if problem := agent_problem(name):
        raise ValueError(problem)
