"""The monitor automaton: a minimal deterministic Moore machine with guard-labelled edges.

This is the one face every user of a monitor sees — online stepping, offline checking,
code generation, the shield's safety game and the Nagini emitter. Per state it holds its
outgoing `(guard, successor)` pairs; a state's guards partition the letter space (every
letter satisfies exactly one), so the cost follows the automaton, not the 2^n letters. A
letter is a bitmask over `atoms` (bit i = the truth of `atoms[i]`); `encode`/`decode`
are the only places that convert.

Two derived lookups make stepping fast: a decision diagram per state (test one atom, go
low or high, reach the successor: only the atoms that matter are read), and, for at
most `DENSE_ATOMS` atoms, the dense table `(state << n) | letter -> successor`.
Construction lives in `hprl.monitors.construction`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from functools import cached_property
from typing import Any

import numpy as np

from hprl.ltl.errors import HprlError
from hprl.ltl.parser import MAX_ATOMS as MAX_ATOMS

from .guards import Guard, guard_text, min_letter
from .signals import SignalError

DENSE_ATOMS = 8  # up to here a step is one lookup in a flat table of states × 2^n letters
TABLE_ATOMS = 16  # `transitions` (the full letter table) is offered up to here


class Verdict(StrEnum):
    """The LTL3 verdict of a finite prefix."""

    VIOLATED = "violated"
    SATISFIED = "satisfied"
    PENDING = "pending"


class AutomatonError(HprlError, ValueError):
    """Edges that do not form a deterministic, complete automaton."""


@dataclass(frozen=True)
class DecisionDiagram:
    """Shared decision nodes: node k tests atom `var[k]` and continues at `lo[k]` (atom
    false) or `hi[k]` (true). A reference r >= 0 is a node, r < 0 the successor ~r."""

    var: tuple[int, ...]
    lo: tuple[int, ...]
    hi: tuple[int, ...]
    roots: tuple[int, ...]

    def successor(self, state: int, letter: int) -> int:
        r = self.roots[state]
        var, lo, hi = self.var, self.lo, self.hi
        while r >= 0:
            r = hi[r] if letter >> var[r] & 1 else lo[r]
        return ~r

    def successors(self, states: np.ndarray, letters: np.ndarray) -> np.ndarray:
        """Vectorised `successor` over arrays of states and letters (same shape)."""
        r: np.ndarray = np.asarray(self.roots, dtype=np.int64)[states]
        if not self.var:
            return np.asarray(np.invert(r))
        var, lo, hi = (np.asarray(x, dtype=np.int64) for x in (self.var, self.lo, self.hi))
        live = r >= 0
        while live.any():
            node = r[live]
            bit = (letters[live] >> var[node]) & 1
            r[live] = np.where(bit == 1, hi[node], lo[node])
            live = r >= 0
        return np.asarray(np.invert(r))


@dataclass(frozen=True)
class Automaton:
    """A minimal deterministic LTL3 monitor over letters = bitmasks of `atoms`.

    `edges[s]` lists `(guard, successor)` for state `s`, one pair per distinct
    successor, ordered by the smallest letter of the guard. States are numbered
    breadth-first from `initial` (= 0) in that order, so the object is canonical for the
    formula's language. Plain tuples and ints: picklable, hashable, reusable anywhere.
    """

    formula: str
    atoms: tuple[str, ...]
    initial: int
    edges: tuple[tuple[tuple[Guard, int], ...], ...]
    verdicts: tuple[Verdict, ...]
    decisions: DecisionDiagram = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.atoms) > MAX_ATOMS:
            raise AutomatonError(f"{len(self.atoms)} atoms: a letter holds at most {MAX_ATOMS}")
        if len(self.edges) != len(self.verdicts) or not 0 <= self.initial < len(self.edges):
            raise AutomatonError("edges, verdicts and initial state do not agree")
        for s, out in enumerate(self.edges):
            _check_partition(s, [c for guard, _ in out for c in guard], len(self.atoms))
        object.__setattr__(self, "decisions", _decision_diagram(self.edges))

    @property
    def num_states(self) -> int:
        return len(self.edges)

    def successor(self, state: int, letter: int) -> int:
        """The state after reading `letter` in `state`."""
        return self.decisions.successor(state, letter)

    def run(self, letters: Iterable[int], state: int | None = None) -> int:
        """The state reached after reading `letters` from `state` (default: initial)."""
        s = self.initial if state is None else state
        for letter in letters:
            s = self.decisions.successor(s, letter)
        return s

    def encode(self, valuation: Mapping[str, object]) -> int:
        """The letter of a valuation `{atom: bool}` (see `encode`)."""
        return encode(self.atoms, valuation)

    def decode(self, letter: int) -> dict[str, bool]:
        return {a: bool(letter >> i & 1) for i, a in enumerate(self.atoms)}

    @cached_property
    def transitions(self) -> tuple[tuple[int, ...], ...]:
        """The full table `transitions[s][letter]`, for small alphabets (≤ TABLE_ATOMS)."""
        n = len(self.atoms)
        if n > TABLE_ATOMS:
            raise AutomatonError(f"{n} atoms: the letter table is offered up to {TABLE_ATOMS} "
                                 "atoms; use `edges` or `successor`")
        letters = np.arange(1 << n, dtype=np.int64)
        return tuple(
            tuple(self.decisions.successors(np.full(1 << n, s, dtype=np.int64), letters).tolist())
            for s in range(self.num_states))

    def to_dot(self, name: str = "monitor") -> str:
        """Graphviz text; edge labels are the guards."""
        lines = [f"digraph {_dot_id(name)} {{", "  rankdir=LR;",
                 f"  label={_dot_str(self.formula)};"]
        colour = {Verdict.VIOLATED: "red", Verdict.SATISFIED: "green", Verdict.PENDING: "black"}
        lines.append('  init [shape=point]; init -> s0;')
        for s, v in enumerate(self.verdicts):
            lines.append(f'  s{s} [shape=box, color={colour[v]}, label="{s}: {v.value}"];')
        for s, out in enumerate(self.edges):
            for guard, t in out:
                lines.append(f"  s{s} -> s{t} [label={_dot_str(guard_text(guard, self.atoms))}];")
        lines.append("}")
        return "\n".join(lines) + "\n"


def encode(atoms: tuple[str, ...], valuation: Mapping[str, object]) -> int:
    """The letter of a valuation `{atom: bool}`: bit i is `valuation[atoms[i]]`.
    `SignalError` for a missing atom or a value that is not a bool (the string "false"
    is not false)."""
    values = []
    for key in atoms:
        try:
            value = valuation[key]
        except KeyError:
            missing = [k for k in atoms if k not in valuation]
            raise SignalError(f"no value for atom(s) {missing}") from None
        except TypeError:
            raise SignalError(f"a valuation maps atom names to bools, got "
                              f"{type(valuation).__name__}") from None
        if not isinstance(value, bool | np.bool_):
            raise SignalError(f"atom {key!r}: expected bool, got {type(value).__name__} "
                              f"{value!r}")
        values.append(value)
    return int(pack(values))


def pack(values: Sequence[Any]) -> Any:
    """Atom truths (bit i = `values[i]`) as one letter: an int for one step's bools, an
    int64 array for numpy columns (offline)."""
    if values and isinstance(values[0], np.ndarray):
        out = np.zeros(len(values[0]), dtype=np.int64)
        for i, v in enumerate(values):
            out |= np.asarray(v, dtype=np.int64) << i
        return out
    return sum(1 << i for i, v in enumerate(values) if v)


def check_letter(atoms: tuple[str, ...], letter: object) -> int:
    """`letter` as an int if it is a bitmask over `atoms`; else `SignalError`."""
    if not isinstance(letter, int | np.integer) or isinstance(letter, bool):
        raise SignalError(f"a letter is an int bitmask, got {type(letter).__name__}")
    if not 0 <= letter < 1 << len(atoms):
        raise SignalError(f"letter {letter} is not a bitmask over {len(atoms)} atom(s)")
    return int(letter)


def _dot_id(name: str) -> str:
    return name if name.isidentifier() else _dot_str(name)


def _dot_str(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _check_partition(state: int, cubes: list[tuple[int, int]], n: int) -> None:
    """Pairwise disjoint cubes whose sizes add up to 2^n: every letter in exactly one."""
    size = sum(1 << (n - (p | q).bit_count()) for p, q in cubes)
    pos = np.asarray([p for p, _ in cubes], dtype=np.uint64)
    neg = np.asarray([q for _, q in cubes], dtype=np.uint64)
    for lo in range(0, len(cubes), 512):  # a row block at a time: bounded memory
        p, q = pos[lo:lo + 512, None], neg[lo:lo + 512, None]
        clash = ((p & neg[None, :]) | (q & pos[None, :])) == 0
        clash[np.arange(len(p)), np.arange(lo, lo + len(p))] = False
        if clash.any():
            raise AutomatonError(f"state {state}: two guards' cubes overlap")
    if size != 1 << n:
        raise AutomatonError(f"state {state}: the guards do not cover every letter")


def _decision_diagram(edges: tuple[tuple[tuple[Guard, int], ...], ...]) -> DecisionDiagram:
    """Shared, reduced decision nodes for every state's partition (checked before),
    splitting on the lowest atom any remaining cube tests."""
    var: list[int] = []
    lo: list[int] = []
    hi: list[int] = []
    nodes: dict[tuple[int, int, int], int] = {}
    memo: dict[frozenset[tuple[int, int, int]], int] = {}

    def build(items: frozenset[tuple[int, int, int]]) -> int:
        hit = memo.get(items)
        if hit is not None:
            return hit
        targets = {t for _, _, t in items}
        if len(targets) == 1:
            ref = ~targets.pop()
        else:
            care = 0
            for pos, neg, _ in items:
                care |= pos | neg
            i = (care & -care).bit_length() - 1
            bit = 1 << i
            low = build(frozenset((p, n & ~bit, t) for p, n, t in items if not p & bit))
            high = build(frozenset((p & ~bit, n, t) for p, n, t in items if not n & bit))
            if low == high:
                ref = low
            else:
                key = (i, low, high)
                ref = nodes.get(key, -1)
                if ref < 0:
                    ref = nodes[key] = len(var)
                    var.append(i)
                    lo.append(low)
                    hi.append(high)
        memo[items] = ref
        return ref

    roots = tuple(build(frozenset((p, n, t) for guard, t in out for p, n in guard))
                  for out in edges)
    return DecisionDiagram(tuple(var), tuple(lo), tuple(hi), roots)


def order_edges(out: Iterable[tuple[Guard, int]]) -> tuple[tuple[Guard, int], ...]:
    """Edges in canonical order: by the smallest letter each guard admits."""
    return tuple(sorted(out, key=lambda e: min_letter(e[0])))
