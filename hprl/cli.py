"""Command lines."""


def main() -> None:
    """Entry point for `hprl`."""


def ltl_main() -> None:
    """Entry point for `hprl-ltl`."""


def verify_main() -> None:
    """Entry point for `hprl-verify`."""
