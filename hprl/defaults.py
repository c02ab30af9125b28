"""Embedded defaults: where the shipped spec (and, later, models) live inside the package."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def default_spec_path() -> Path:
    """The paper's five properties, shipped as `hprl/specs/driving.ltl`."""
    return Path(str(resources.files("hprl.specs").joinpath("driving.ltl")))


def default_trace_path() -> Path:
    """A recorded drive through a red light, shipped as `hprl/specs/example_trace.csv`."""
    return Path(str(resources.files("hprl.specs").joinpath("example_trace.csv")))
