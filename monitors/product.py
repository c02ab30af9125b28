"""Monitors of conjunctions whose conjuncts share no atom: the product of their monitors.

`G(p0 -> X p1) & G(p2 -> X p3) & ...` over 2k atoms has a minimal monitor of 2^k + 1
states with 2^k successors each — no explicit construction scales. Its conjuncts read
disjoint atoms, so continuations can be chosen for each independently, and the LTL3
verdict of the conjunction is exactly: violated if a part is, satisfied if all are,
pending otherwise. `components` splits a formula that way (top-level `&`, with `G`
distributed over `&`); `Product` steps the parts' machines side by side.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hprl.ltl.formula import And, Formula, Op, make

from .automaton import Automaton, Verdict
from .construction import OnTheFly


def components(f: Formula) -> list[Formula]:
    """`f` as a conjunction of parts with pairwise disjoint atoms, as many as possible
    (`[f]` when nothing splits); each part keeps its conjuncts in their order."""
    todo = [f]
    conjuncts: list[Formula] = []
    while todo:  # iterative: a long chain of `&` must not exhaust the stack
        g = todo.pop()
        if g.op is Op.AND:
            todo += [g.right, g.left]
        elif g.op is Op.G and g.left.op is Op.AND:  # G(a & b) == G a & G b
            todo += [make(Op.G, g.left.right), make(Op.G, g.left.left)]
        else:
            conjuncts.append(g)
    groups: list[tuple[set[str], list[int]]] = []
    for i, c in enumerate(conjuncts):
        keys = {a.atom_key for a in c.atoms()}
        touching = [grp for grp in groups if grp[0] & keys]
        merged = (keys.union(*(k for k, _ in touching)),
                  sorted([j for _, js in touching for j in js] + [i]))
        groups = [grp for grp in groups if not grp[0] & keys] + [merged]
    if len(groups) == 1:
        return [f]
    parts = []
    for _, js in sorted(groups, key=lambda grp: grp[1][0]):
        part = conjuncts[js[0]]
        for j in js[1:]:
            part = And(part, conjuncts[j])
        parts.append(part)
    return parts


class Product:
    """The product of machines over disjoint atoms; states are numbered as reached, and
    the numbering is dropped (but for the initial and the current state) past
    `cache_states` states, or when a part renumbers its own (an `OnTheFly` flush)."""

    def __init__(self, formula: Formula, parts: Sequence[Machine],
                 cache_states: int = 1 << 16) -> None:
        self.formula = formula
        self.parts = tuple(parts)
        self.atoms: tuple[str, ...] = tuple(sorted({a for p in self.parts for a in p.atoms}))
        index = {a: i for i, a in enumerate(self.atoms)}
        self._bits = tuple(tuple(index[a] for a in p.atoms) for p in self.parts)
        self.cache_states = cache_states
        self.initial = 0
        self.verdicts: list[Verdict] = []
        self._index: dict[tuple[int, ...], int] = {}
        self._keys: list[tuple[int, ...]] = []
        self._id(tuple(p.initial for p in self.parts))

    @property
    def num_states(self) -> int:
        return len(self._keys)

    def state_of(self, key: tuple[int, ...]) -> int:
        """The id of the product state whose parts are in states `key`."""
        return self._id(key)

    def _id(self, key: tuple[int, ...]) -> int:
        hit = self._index.get(key)
        if hit is None:
            hit = self._index[key] = len(self._keys)
            self._keys.append(key)
            self.verdicts.append(combine([p.verdicts[s] for p, s in zip(self.parts, key,
                                                                         strict=True)]))
        return hit

    def project(self, j: int, letter: int) -> int:
        """Part j's letter: its atoms' bits out of the product's letter."""
        out = 0
        for i, bit in enumerate(self._bits[j]):
            out |= (letter >> bit & 1) << i
        return out

    def project_word(self, j: int, word: np.ndarray) -> np.ndarray:
        out = np.zeros(len(word), dtype=np.int64)
        for i, bit in enumerate(self._bits[j]):
            out |= ((word >> bit) & 1) << i
        return out

    def successor(self, state: int, letter: int) -> int:
        sizes = [p.num_states for p in self.parts]
        key = tuple(p.successor(s, self.project(j, letter))
                    for j, (p, s) in enumerate(zip(self.parts, self._keys[state], strict=True)))
        renumbered = any(p.num_states < n for p, n in zip(self.parts, sizes, strict=True))
        if renumbered or len(self._keys) >= self.cache_states:
            self._index.clear()
            self._keys.clear()
            self.verdicts.clear()  # shared with `Monitor`: cleared in place
            self._id(tuple(p.initial for p in self.parts))
        return self._id(key)


def combine(verdicts: Sequence[Verdict]) -> Verdict:
    """The LTL3 verdict of a conjunction of parts over disjoint atoms."""
    if Verdict.VIOLATED in verdicts:
        return Verdict.VIOLATED
    if all(v is Verdict.SATISFIED for v in verdicts):
        return Verdict.SATISFIED
    return Verdict.PENDING


Machine = Automaton | OnTheFly | Product
"""What a monitor steps: each has `atoms`, `initial`, `verdicts`, `num_states`, `successor`."""
