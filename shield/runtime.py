"""The runtime shield: the generated, Nagini-proved module itself, run each control step.

`Shield.from_spec(spec)` synthesises the game, generates the shield module's source
(`hprl.shield.module`, the text `hprl-ltl compile --shield` writes and
`hprl-verify` proves) and runs exactly that text, which no certificate covers (it warns
once per text: `UnprovedShieldWarning`); `Shield.load(path, spec)` runs a shield file only
when its proof certificate passes, the entry point that deploys a proved shield.
`step(observation, proposed)` converts the inputs to Python values (numpy scalars
included) and the module's `Observation`/`Control`, calls its `check_functional_safety`
and returns the control it sent as a new object of the proposed type: the proposed values
when the module passed the proposal (minimal interference), else the repair. Outside
Nagini's venv the module's contract calls are given a meaning by `hprl.shield.contracts`.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import sys
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, TypeVar

import numpy as np

from hprl.ltl.spec import Spec
from hprl.monitors.signals import SignalError, check_value, plainly_valid

from . import contracts
from .atoms import ShieldError
from .game import Game, solve
from .module import generate_shield

C = TypeVar("C")


class UnprovedShieldWarning(UserWarning):
    """A shield runs generated text that no proof certificate covers (`Shield.from_spec`)."""


_WARNED: set[str] = set()  # sha256 of the texts warned about in this process


@dataclass(frozen=True)
class Decision:
    """What one step sent: the control, and the properties whose monitors the repair
    moved (empty: the proposed control went through unchanged)."""

    control: Any
    interventions: tuple[str, ...]


_SPECIFICATION = frozenset({"Requires", "Ensures", "Invariant", "Assert"})


class _Specifications(ast.NodeTransformer):
    """Drops contract statements (`Requires(...)`, `Ensures(...)`, ...): they are what
    Nagini proves, side-effect free by its rules, so not evaluating them changes no
    result; every other statement runs as written."""

    def visit_Expr(self, node: ast.Expr) -> ast.AST | None:
        call = node.value
        if (isinstance(call, ast.Call) and isinstance(call.func, ast.Name)
                and call.func.id in _SPECIFICATION):
            return None
        return node

    def visit_FunctionDef(self, node: ast.FunctionDef) -> ast.AST:
        self.generic_visit(node)
        node.body = node.body or [ast.copy_location(ast.Pass(), node)]  # a lemma
        return node


def load_source(source: str, name: str) -> ModuleType:
    """Run a generated module's text as a fresh module (no file, no import path). The
    statements run are the text's, line for line; its contracts are not evaluated (the
    five-property shield's postconditions would cost more than its body each step)."""
    contracts.install()
    digest = hashlib.sha256(source.encode("utf-8")).hexdigest()
    module = ModuleType(f"hprl_generated_{name}_{digest[:12]}")
    module.__file__ = f"<generated {name}.py sha256 {digest}>"
    sys.modules[module.__name__] = module  # dataclasses look their module up
    tree = _Specifications().visit(ast.parse(source, module.__file__))
    exec(compile(tree, module.__file__, "exec"), module.__dict__)
    return module


class Shield:
    """Keeps every shielded property of a spec from being violated, whatever the agent
    proposes, by running the generated shield module of `Shield.from_spec`."""

    def __init__(self, spec: Spec, game: Game, source: str) -> None:
        self.spec = spec
        self.game = game
        self.source = source
        self.sha256 = hashlib.sha256(source.encode("utf-8")).hexdigest()
        self.module = load_source(source, "shield")
        self._members = {n: {m: i for i, m in enumerate(s.type.members)}
                         for n, s in spec.observations.items() if s.type.kind == "enum"}
        self._next = [(p, getattr(self.module, f"next_{p}")) for p in game.properties]
        self._winning = self.module.winning
        self._observed = tuple((n, s, plainly_valid(s)) for n, s in spec.observations.items())
        self._controls = tuple((n, s, plainly_valid(s)) for n, s in spec.controls.items())
        self.reset()

    @classmethod
    def from_spec(cls, spec: Spec, properties: list[str] | None = None) -> Shield:
        """Synthesise the shield of `spec` (every property, or those named) and run its
        text unproved (a warning, once per text); deploy with `Shield.load`."""
        game = solve(spec, properties)
        shield = cls(spec, game, generate_shield(spec, game))
        if shield.sha256 not in _WARNED:
            _WARNED.add(shield.sha256)
            warnings.warn(UnprovedShieldWarning(
                f"{spec.file}: this shield (sha256 {shield.sha256[:12]}) runs generated text "
                "no proof certificate covers; to deploy a proved one, write it with "
                "`hprl-ltl compile --shield`, prove it with `hprl-verify` and run it with "
                "Shield.load(path, spec)"), stacklevel=2)
        return shield

    @classmethod
    def load(cls, path: str | Path, spec: Spec, require_proof: bool = True,
             properties: list[str] | None = None) -> Shield:
        """Run a proved shield file: it must be the text this spec generates for
        `properties` (default: its safety properties, as `hprl-ltl compile --shield`) and,
        with `require_proof`, carry a passing `hprl-verify` certificate for that text."""
        from hprl.verify import certificate_problem

        path = Path(path)
        game = solve(spec, spec.safety_properties if properties is None else properties)
        source = path.read_text(encoding="utf-8")
        if source != generate_shield(spec, game):
            raise ShieldError(f"{path}: not the shield {spec.file} generates (regenerate it "
                              "with `hprl-ltl compile --shield`)")
        if require_proof and (problem := certificate_problem(path)):
            hint = "" if "hprl-verify" in problem else f" (run `hprl-verify {path}`)"
            raise ShieldError(f"{path}: no passing proof: {problem}{hint}")
        return cls(spec, game, source)

    def reset(self) -> None:
        self.state = self.module.State(*self.game.initial)

    def observation(self, observation: Mapping[str, object]) -> Any:
        """The spec's observation as the module's `Observation` (values checked, enums as
        their member's index): what the module, and code proved against its contracts,
        is called with."""
        fields = {}
        for name, sig, valid in self._observed:
            if name not in observation:
                raise SignalError(f"missing observation {name!r}")
            value = _python(observation[name])
            problem = None if valid(value) else check_value(sig, value)
            if problem:
                raise SignalError(f"observation {name!r}: {problem}")
            fields[name] = self._members[name][str(value)] if name in self._members else value
        return self.module.Observation(**fields)

    def step(self, observation: Mapping[str, object], proposed: C) -> Decision:
        """One control step: the control to send and which monitors it had to move."""
        o = self.observation(observation)
        values = {k: _python(v) for k, v in _values_of(proposed).items()}
        for name, sig, valid in self._controls:
            if name not in values:
                raise SignalError(f"missing control {name!r}")
            problem = None if valid(values[name]) else check_value(sig, values[name])
            if problem:
                raise SignalError(f"control {name!r}: {problem}")
        c = self.module.Control(**{n: values[n] for n, _, _ in self._controls})
        before = self.state
        step = self.module.check_functional_safety(before, o, c)
        if not self._winning(*(getattr(step.state, p) for p in self.game.properties)):
            # the proof says this cannot happen for the reals; Python computes in doubles
            raise ShieldError(f"the shield's step left its winning region (state {step.state} "
                              f"after {o} and {step.control}): not sending a control its "
                              "proof does not cover")
        self.state, sent = step.state, step.control
        if sent is c:
            return Decision(_with_values(proposed, values), ())
        moved = tuple(p for p, step in self._next
                      if step(getattr(before, p), o, c) != getattr(self.state, p))
        repaired = {**values, **{n: getattr(sent, n) for n, _, _ in self._controls}}
        return Decision(_with_values(proposed, repaired), moved)

    def advance(self, observation: Mapping[str, object], sent: object) -> None:
        """Move the monitors on a control sent without the shield (it only watches: an
        unshielded run), so their state is that of the run, winning or not."""
        o = self.observation(observation)
        values = {k: _python(v) for k, v in _values_of(sent).items()}
        c = self.module.Control(**{n: values[n] for n, _, _ in self._controls})
        self.state = self.module.State(*(step(getattr(self.state, p), o, c)
                                         for p, step in self._next))

    def __repr__(self) -> str:
        return (f"<Shield {self.spec.file}: {len(self.game.properties)} properties, "
                f"{len(self.game.winning)} winning states, module sha256 {self.sha256[:12]}>")


def _python(value: object) -> object:
    """A numpy scalar as the Python value it holds (`np.float32(0.7)` is 0.699999988...,
    compared as such): the module is proved, and run, on Python values."""
    return value.item() if isinstance(value, np.generic) else value


def _values_of(control: object) -> dict[str, object]:
    if isinstance(control, Mapping):
        return dict(control)
    if dataclasses.is_dataclass(control) and not isinstance(control, type):
        return {f.name: getattr(control, f.name) for f in dataclasses.fields(control)}
    raise TypeError(f"a control is a mapping or a dataclass, got {type(control).__name__}")


def _with_values(control: C, values: Mapping[str, object]) -> C:
    """A new control of `control`'s type holding `values` (never the caller's own object,
    which the caller may change after the step)."""
    if isinstance(control, Mapping):
        return type(control)(values)  # type: ignore[call-arg]
    fields = {f.name for f in dataclasses.fields(control)}  # type: ignore[arg-type]
    return dataclasses.replace(control, **{k: v for k, v in values.items()  # type: ignore[type-var]
                                           if k in fields})


def shielded(shield: Shield, policy: Callable[[Any], C],
             observe: Callable[[Any], Mapping[str, object]], stop: C) -> Callable[[Any], C]:
    """A policy whose every action goes through the shield. `observe` turns the policy's
    input into the spec's observation; an exception inside the policy sends `stop`
    (through the shield too), never a crash of the control loop."""

    def act(x: Any) -> C:
        try:
            proposed = policy(x)
        except Exception:
            proposed = stop
        result: C = shield.step(observe(x), proposed).control
        return result

    return act
