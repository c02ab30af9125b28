"""hprl.agents: the town (one driving world), its option envs and their trained agents.

Names load on first use, so `from hprl.agents import Control` (what a shield needs) pulls in
neither torch nor highway-env.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hprl.agents.catalog import ALGO_NAMES, NAMES, TOWN_NAMES
    from hprl.agents.control import EMERGENCY_STOP, Control
    from hprl.agents.models import (
        ModelError,
        check_shipped_models,
        load_model,
        shipped_models,
    )
    from hprl.agents.shielded import ShieldedResult, run_shielded
    from hprl.agents.town.learning import TOWN_OPTIONS
    from hprl.agents.town.learning import make_town_env as make_env
    from hprl.agents.town.option_envs.base import TownOptionEnv
    from hprl.agents.town.perception import TownPerception
    from hprl.agents.training import EvalResult, evaluate, train

#: public name -> (module under hprl.agents, its name there)
_EXPORTS = {
    "Control": ("control", "Control"), "EMERGENCY_STOP": ("control", "EMERGENCY_STOP"),
    "NAMES": ("catalog", "NAMES"), "TOWN_NAMES": ("catalog", "TOWN_NAMES"),
    "ALGO_NAMES": ("catalog", "ALGO_NAMES"),
    "make_env": ("town.learning", "make_town_env"),
    "TOWN_OPTIONS": ("town.learning", "TOWN_OPTIONS"),
    "TownOptionEnv": ("town.option_envs.base", "TownOptionEnv"),
    "TownPerception": ("town.perception", "TownPerception"),
    "ModelError": ("models", "ModelError"),
    "check_shipped_models": ("models", "check_shipped_models"),
    "load_model": ("models", "load_model"), "shipped_models": ("models", "shipped_models"),
    "ShieldedResult": ("shielded", "ShieldedResult"), "run_shielded": ("shielded", "run_shielded"),
    "EvalResult": ("training", "EvalResult"), "evaluate": ("training", "evaluate"),
    "train": ("training", "train"),
}

__all__ = [
    "ALGO_NAMES",
    "EMERGENCY_STOP",
    "NAMES",
    "TOWN_NAMES",
    "TOWN_OPTIONS",
    "Control",
    "EvalResult",
    "ModelError",
    "ShieldedResult",
    "TownOptionEnv",
    "TownPerception",
    "check_shipped_models",
    "evaluate",
    "load_model",
    "make_env",
    "run_shielded",
    "shipped_models",
    "train",
]


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'hprl.agents' has no attribute {name!r}")
    module, attr = _EXPORTS[name]
    return getattr(import_module(f"hprl.agents.{module}"), attr)


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
