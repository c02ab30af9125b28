"""A module Nagini refuses before verifying: a type error (str where float is declared)."""

from nagini_contracts.contracts import Ensures, Result


def half(x: float) -> float:
    Ensures(Result() == x / 2.0)
    return "half"
