"""A checked spec as a value: its signals and controls (types, bounds), consts,
propositions, properties and their `safe` controls. `spec.parse_spec` builds one from
text; everything downstream (monitors, shield, code generation) reads only this."""

from __future__ import annotations

import dataclasses
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

from .formula import Formula

TypeKind = Literal["bool", "int", "float", "enum"]


@dataclass(frozen=True)
class SignalType:
    """The type of a signal: bool, int, float, or an enum with its ordered members."""

    kind: TypeKind
    members: tuple[str, ...] = ()

    def __str__(self) -> str:
        return f"enum {{{', '.join(self.members)}}}" if self.kind == "enum" else self.kind


@dataclass(frozen=True)
class Signal:
    """A declared name read each step: observed (`signal`) or actuated (`control`), with
    the closed range `[lo, hi]` its values lie in, when declared (`float [0, 1]`)."""

    name: str
    type: SignalType
    is_control: bool
    line: int
    bounds: tuple[float, float] | None = None

    @property
    def typed_bounds(self) -> tuple[int | float, int | float] | None:
        """`bounds` as values of the signal's type (ints for an int signal), for the
        back ends that write or solve with them."""
        if self.bounds is None or self.type.kind != "int":
            return self.bounds
        return int(self.bounds[0]), int(self.bounds[1])


@dataclass(frozen=True)
class SafeControl:
    """`safe p : brake = 1.0, ...`: the control values a shield sends when property `p`
    obliges it to act (the controls not named keep their proposed values)."""

    property: str
    values: Mapping[str, float]
    line: int


@dataclass(frozen=True)
class Const:
    name: str
    value: float
    is_int: bool
    line: int


@dataclass(frozen=True)
class Proposition:
    """A named boolean expression over one step's signals (no temporal operator)."""

    name: str
    formula: Formula
    line: int
    doc: str = ""


@dataclass(frozen=True)
class Property:
    """A named LTL property; its atoms are proposition names, boolean signals and
    inline comparisons."""

    name: str
    formula: Formula
    line: int
    doc: str = ""
    text: str = ""  # the formula as written (comments cut, whitespace runs as one space)


@dataclass(frozen=True)
class Spec:
    """A checked spec file. Mappings keep declaration order and are read-only."""

    file: str
    source: str
    signals: Mapping[str, Signal]
    consts: Mapping[str, Const]
    props: Mapping[str, Proposition]
    properties: Mapping[str, Property]
    sha256: str = field(default="")
    safe: Mapping[str, SafeControl] = field(default_factory=lambda: MappingProxyType({}))

    def __repr__(self) -> str:  # the source and the tables are long; this names the spec
        return (f"<Spec {self.file!r}: {len(self.signals)} signals, {len(self.consts)} consts, "
                f"{len(self.props)} propositions, {len(self.properties)} properties, "
                f"sha256 {self.sha256[:12]}>")

    @property
    def enum_members(self) -> frozenset[str]:
        return frozenset(m for s in self.signals.values() for m in s.type.members)

    @property
    def observations(self) -> Mapping[str, Signal]:
        """The observed signals (`signal`): what the environment decides each step."""
        return MappingProxyType({n: s for n, s in self.signals.items() if not s.is_control})

    @property
    def controls(self) -> Mapping[str, Signal]:
        """The actuated signals (`control`): what the controller (or a shield) decides."""
        return MappingProxyType({n: s for n, s in self.signals.items() if s.is_control})

    @property
    def safety_properties(self) -> list[str]:
        """The names of the safety properties: those a shield can enforce (the others
        only monitors can watch)."""
        from .transform import FormulaClass, classify

        return [n for n, p in self.properties.items()
                if classify(p.formula) is FormulaClass.SAFETY]

    def only(self, names: Collection[str]) -> Spec:
        """This spec with just the properties `names` (and their `safe` controls), in
        declaration order: to monitor or shield some of them. `KeyError` for a name that
        is not a property."""
        for name in names:
            if name not in self.properties:
                raise KeyError(name)
        keep = {n: p for n, p in self.properties.items() if n in names}
        return dataclasses.replace(
            self, properties=MappingProxyType(keep),
            safe=MappingProxyType({n: s for n, s in self.safe.items() if n in keep}))
