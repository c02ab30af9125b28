"""The runtime shield: each control step, let the proposed control through or repair it.

`Shield.step(observation, proposed)` evaluates the observation atoms on the observation
and the control atoms on the proposed control, looks up which control letters keep every
monitor in the winning region, and returns the proposed object itself when its letter is
one of them (minimal interference). Otherwise, for each allowed letter, it changes only the
control variables that the differing atoms read, to the values of that letter's z3
witness (if the kept variables spoil the letter, every variable of the witness: the
witness realises its letter exactly), and sends the repair that changes the fewest
values. Then every monitor steps on the letter sent.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from hprl.ltl.spec import Spec
from hprl.monitors.automaton import pack
from hprl.monitors.signals import AtomEvaluator, SignalError, check_value

from .atoms import ShieldError, names_read
from .game import Game, Joint, solve

C = TypeVar("C")


@dataclass(frozen=True)
class Decision:
    """What one step sent: the control, and the properties it was repaired for (empty:
    the proposed control went through unchanged)."""

    control: Any
    interventions: tuple[str, ...]


class Shield:
    """Keeps every monitored property of a spec from being violated, whatever the agent
    proposes; built by `Shield.from_spec` (synthesis) from a solved `Game`."""

    def __init__(self, spec: Spec, game: Game) -> None:
        self.spec = spec
        self.game = game
        self._evaluator = AtomEvaluator(spec)
        self._reads = {key: names_read(spec, f) for key, f in
                       ((k, self._atom(k)) for k in game.ctrl.atoms)}
        self._obs_signals = sorted({n for k in game.obs.atoms
                                    for n in names_read(spec, self._atom(k))})
        self.state: Joint = game.initial
        for letter, values in game.ctrl.witness.items():  # the witnesses must be exact
            if self._letter(game.ctrl.atoms, values) != letter:
                raise ShieldError(f"z3's witness {dict(values)} for control letter {letter} "
                                  "does not evaluate to it in floating point")

    @classmethod
    def from_spec(cls, spec: Spec, properties: list[str] | None = None) -> Shield:
        """Synthesise the shield of `spec` (every property, or those named)."""
        return cls(spec, solve(spec, properties))

    def _atom(self, key: str) -> Any:
        return next(a for p in self.spec.properties.values() for a in p.formula.atoms()
                    if a.atom_key == key)

    def _letter(self, atoms: tuple[str, ...], env: Mapping[str, object]) -> int:
        return int(pack(self._evaluator.values(atoms, env)))

    def reset(self) -> None:
        self.state = self.game.initial

    def allowed(self, observation: Mapping[str, object]) -> tuple[int, ...]:
        """The control letters that keep every monitor winning after this observation."""
        return self.game.allowed[(self.state, self._observe(observation))]

    def _observe(self, observation: Mapping[str, object]) -> int:
        for name in self._obs_signals:
            if name not in observation:
                raise SignalError(f"missing observation {name!r}")
            problem = check_value(self.spec.signals[name], observation[name])
            if problem:
                raise SignalError(f"observation {name!r}: {problem}")
        return self._letter(self.game.obs.atoms, observation)

    def step(self, observation: Mapping[str, object], proposed: C) -> Decision:
        """One control step: the control to send and why it differs, if it does."""
        game = self.game
        o = self._observe(observation)
        values = _values_of(proposed)
        for name in self.spec.controls:
            if name in values:
                problem = check_value(self.spec.signals[name], values[name])
                if problem:
                    raise SignalError(f"control {name!r}: {problem}")
        allowed = game.allowed[(self.state, o)]
        env = {**observation, **values}
        c = self._letter(game.ctrl.atoms, env)
        control: Any = proposed
        blamed: tuple[str, ...] = ()
        if c not in allowed:
            repaired, sent, changed = min(
                (self._repair(observation, values, c, t, allowed) for t in allowed),
                key=lambda r: (sum(r[0][n] != values.get(n) for n in r[2]),
                               (r[1] ^ c).bit_count(), r[1]))
            blamed = self._blame(o, c, changed)
            control = _with_values(proposed, repaired)
            c = sent
        self.state = game.step(self.state, game.joint_letter(o, c))
        assert self.state in game.winning  # by construction of `allowed`
        return Decision(control, blamed)

    def _repair(self, observation: Mapping[str, object], values: dict[str, object], c: int,
                target: int, allowed: tuple[int, ...]
                ) -> tuple[dict[str, object], int, set[str]]:
        """Towards `target`: the variables the differing atoms read, set to the witness's
        values (or, if what is kept spoils that, every variable of the witness)."""
        witness = self.game.ctrl.witness[target]
        changed = {n for i, k in enumerate(self.game.ctrl.atoms) if (target ^ c) >> i & 1
                   for n in self._reads[k] if n in witness}
        repaired = {**values, **{n: witness[n] for n in changed}}
        sent = self._letter(self.game.ctrl.atoms, {**observation, **repaired})
        if sent not in allowed:
            changed = set(witness)
            repaired, sent = {**values, **witness}, target
        return repaired, sent, changed

    def _blame(self, o: int, c: int, changed: set[str]) -> tuple[str, ...]:
        """The properties the proposed control would have lost on their own; when only
        their combination loses, those whose atoms read a changed control."""
        game = self.game
        nxt = game.step(self.state, game.joint_letter(o, c))
        own = tuple(name for name, s, w in zip(game.properties, nxt, game.own_winning,
                                                strict=True) if s not in w)
        if own:
            return own
        return tuple(name for name, a in zip(game.properties, game.automata, strict=True)
                     if any(self._reads.get(k, set()) & changed for k in a.atoms))

    def __repr__(self) -> str:
        return (f"<Shield {self.spec.file}: {len(self.game.properties)} properties, "
                f"{len(self.game.winning)} winning states>")


def _values_of(control: object) -> dict[str, object]:
    if isinstance(control, Mapping):
        return dict(control)
    if dataclasses.is_dataclass(control) and not isinstance(control, type):
        return {f.name: getattr(control, f.name) for f in dataclasses.fields(control)}
    raise TypeError(f"a control is a mapping or a dataclass, got {type(control).__name__}")


def _with_values(control: C, values: Mapping[str, object]) -> C:
    if isinstance(control, Mapping):
        return dict(values)  # type: ignore[return-value]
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
