"""hprl.agents: the driving world, the paper's five manoeuvre envs and their trained agents.

Names load on first use, so `from hprl.agents import Control` (what a shield needs) pulls in
neither torch nor highway-env.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hprl.agents.catalog import ALGO_NAMES, NAMES
    from hprl.agents.control import EMERGENCY_STOP, Control
    from hprl.agents.envs import ManoeuvreEnv, make_env
    from hprl.agents.models import (
        ModelError,
        check_shipped_models,
        load_model,
        shipped_models,
    )
    from hprl.agents.perception import Perception
    from hprl.agents.training import EvalResult, evaluate, train

_EXPORTS = {
    "Control": "control", "EMERGENCY_STOP": "control",
    "NAMES": "catalog", "ALGO_NAMES": "catalog", "ManoeuvreEnv": "envs", "make_env": "envs",
    "ModelError": "models", "check_shipped_models": "models", "load_model": "models",
    "shipped_models": "models",
    "Perception": "perception",
    "EvalResult": "training", "evaluate": "training", "train": "training",
}

__all__ = [
    "ALGO_NAMES",
    "EMERGENCY_STOP",
    "NAMES",
    "Control",
    "EvalResult",
    "ManoeuvreEnv",
    "ModelError",
    "Perception",
    "check_shipped_models",
    "evaluate",
    "load_model",
    "make_env",
    "shipped_models",
    "train",
]


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'hprl.agents' has no attribute {name!r}")
    return getattr(import_module(f"hprl.agents.{_EXPORTS[name]}"), name)


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
