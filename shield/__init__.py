"""hprl.shield: a safety shield synthesised from a spec's LTL safety properties.

`Shield.from_spec(spec)` solves the safety game on the properties' monitor automata
(`game`: the environment picks the observation letter, the shield the control letter;
letters that cannot happen are excluded with z3, `atoms`) and runs it (`runtime`): the
proposed control goes through when it keeps every monitor winning, else the closest
repair does. `shielded(...)` wraps any policy. A spec that cannot be enforced is refused
with a `ShieldError` naming the observations that force a violation. `ShieldWrapper`
(gymnasium) filters an env's actions.
"""

from .atoms import ShieldError
from .game import Game, solve
from .runtime import Decision, Shield, UnprovedShieldWarning, shielded

__all__ = ["Decision", "Game", "Shield", "ShieldError", "UnprovedShieldWarning", "shielded",
           "solve"]


def __getattr__(name: str) -> object:
    """`ShieldWrapper` loads gymnasium: only on first use."""
    if name in ("ShieldWrapper", "as_control"):
        from . import wrappers

        return getattr(wrappers, name)
    raise AttributeError(f"module 'hprl.shield' has no attribute {name!r}")
