"""Monitors of conjunctions as the product of their conjuncts' monitors, where that is exact.

The LTL3 verdict of φ1 ∧ … ∧ φk is not in general a function of the conjuncts' verdicts:
`G(a -> X b) & G(a -> X !b)` is violated after `a` while each conjunct is pending. Two
cases make it one — violated if a part is, satisfied if all are, pending otherwise
(`combine`):

- **Disjoint atoms** (`components`). Continuations can be chosen for each part
  independently, so the conjunction has a good continuation exactly when each part has.
  `G(p0 -> X p1) & G(p2 -> X p3) & ...` over 2k atoms has a minimal monitor of 2^k + 1
  states with 2^k successors each; its parts have 3 states.
- **A common constant witness** (`shared_split`, conjuncts that share atoms). Suppose a
  letter c (over all the atoms) is such that, for each conjunct φi and every prefix u that
  φi does not violate, u c^ω satisfies φi. Then at a prefix no conjunct violates, u c^ω
  satisfies all of them: the conjunction is not violated either. And the conjunction is
  satisfied exactly when all conjuncts are (the continuations satisfying it are the
  intersection of theirs). So `combine` is exact. The condition is checked per conjunct
  on its own monitor construction: the monitor state after u holds the live tableau
  states whose languages make up the continuations of u, so it is "every reachable
  monitor state that is not violated has a tableau state accepting c^ω" — a lasso search
  in the finite product of the tableau and the past tracker restricted to the letter c
  (`Explorer.constant_targets`).
  Each conjunct's witnesses are found over its own atoms (`witness_letters`) and joined
  on a BDD, since conjuncts must agree on the atoms they share: `G(p0 -> X p1) & G(p1 ->
  X p2) & ...` and `G((p0 S p1) & (p1 S p2) & ...)` have all-true, `G(p0 -> X !p1) & ...`
  all-false, `G(p0 -> X p1) & G(p1 -> X !p2)` the letter !p0 p1 !p2.

`Product` steps the parts' machines side by side.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import lru_cache

import numpy as np

from hprl.ltl.formula import And, Formula, Op, make

from .automaton import DENSE_ATOMS, Automaton, Verdict
from .construction import Explorer, OnTheFly, StateLimitError, decide
from .guards import Guards, min_letter


def conjuncts(f: Formula) -> list[Formula]:
    """The top-level conjuncts of `f`, in order, with `G` distributed over `&`."""
    todo = [f]
    out: list[Formula] = []
    while todo:  # iterative: a long chain of `&` must not exhaust the stack
        g = todo.pop()
        if g.op is Op.AND:
            todo += [g.right, g.left]
        elif g.op is Op.G and g.left.op is Op.AND:  # G(a & b) == G a & G b
            todo += [make(Op.G, g.left.right), make(Op.G, g.left.left)]
        else:
            out.append(g)
    return out


def components(f: Formula) -> list[Formula]:
    """`f` as a conjunction of parts with pairwise disjoint atoms, as many as possible
    (`[f]` when nothing splits); each part keeps its conjuncts in their order."""
    parts_of = conjuncts(f)
    groups: list[tuple[set[str], list[int]]] = []
    for i, c in enumerate(parts_of):
        keys = {a.atom_key for a in c.atoms()}
        touching = [grp for grp in groups if grp[0] & keys]
        merged = (keys.union(*(k for k, _ in touching)),
                  sorted([j for _, js in touching for j in js] + [i]))
        groups = [grp for grp in groups if not grp[0] & keys] + [merged]
    if len(groups) == 1:
        return [f]
    parts = []
    for _, js in sorted(groups, key=lambda grp: grp[1][0]):
        part = parts_of[js[0]]
        for j in js[1:]:
            part = And(part, parts_of[j])
        parts.append(part)
    return parts


WITNESS_ATOMS = 8
"""Every letter of a conjunct's atoms is tried as a witness up to this many atoms; above
it only the all-false and the all-true letter."""


def shared_split(f: Formula, max_states: int) -> list[Formula] | None:
    """The conjuncts of `f` when they have a common constant witness (`witness`), so
    that the product of their monitors is exact; else None."""
    parts = conjuncts(f)
    return parts if len(parts) > 1 and witness(f, max_states) is not None else None


def witness(f: Formula, max_states: int) -> int | None:
    """The smallest letter over the atoms of `f` that is a constant witness for each of
    its conjuncts, or None (also when a conjunct's own monitor exceeds `max_states`).
    The conjuncts' witness sets are joined on a BDD over all the atoms: witnesses of
    different conjuncts must agree on the atoms they share."""
    atoms = sorted({a.atom_key for a in f.atoms()})
    index = {a: i for i, a in enumerate(atoms)}
    g = Guards(len(atoms))
    common = g.true
    for p in conjuncts(f):
        local, letters = witness_letters(p, max_states)
        bits = [1 << index[a] for a in local]

        def spread(c: int, bits: list[int] = bits) -> int:
            return sum(b for i, b in enumerate(bits) if c >> i & 1)

        mask = spread((1 << len(bits)) - 1)
        common = g.conj(common, g.disj_all(g.cube(spread(c), mask & ~spread(c))
                                           for c in letters))
        if common == g.false:
            return None
    return min_letter(g.cover(common))


@lru_cache(maxsize=1024)
def witness_letters(f: Formula, max_states: int) -> tuple[tuple[str, ...], frozenset[int]]:
    """The atoms of `f`, and the letters c over them (all of them up to `WITNESS_ATOMS`
    atoms, else all-false and all-true) such that u c^ω satisfies `f` for every prefix u
    that `f` does not violate."""
    ex = Explorer(f, max_states)
    try:
        keys, _ = ex.explore(max_states)
    except StateLimitError:
        return ex.atoms, frozenset()
    n = len(ex.atoms)
    roots = [(q, bits) for bits, phi, _ in keys for q in phi]
    good = []
    for letter in range(1 << n) if n <= WITNESS_ATOMS else (0, (1 << n) - 1):
        alive: set[tuple[int, int]] = set()
        decide(roots, ex.constant_targets(letter), ex.tab.all_marks, alive, set())
        if all(any((q, bits) in alive for q in phi) for bits, phi, _ in keys if phi):
            good.append(letter)
    return ex.atoms, frozenset(good)


Step = Callable[[int, int], int]


class Product:
    """The product of machines whose verdicts `combine` exactly (see the module text);
    their atoms may overlap. States are numbered as reached and each (state, letter)
    successor is cached; the numbering is dropped (but for the initial and the current
    state) past `cache_states` states, or when a part renumbers its own (an `OnTheFly`
    flush)."""

    def __init__(self, formula: Formula, parts: Sequence[Machine],
                 cache_states: int = 1 << 16) -> None:
        self.formula = formula
        self.parts = tuple(parts)
        self.atoms: tuple[str, ...] = tuple(sorted({a for p in self.parts for a in p.atoms}))
        index = {a: i for i, a in enumerate(self.atoms)}
        self._bits = tuple(tuple(index[a] for a in p.atoms) for p in self.parts)
        self._bytes = tuple(_byte_tables(bits) for bits in self._bits)
        self._steps = tuple(_stepper(p) for p in self.parts)
        # only these can renumber their states (a flush) while stepping
        self._volatile = tuple(j for j, p in enumerate(self.parts) if not isinstance(p, Automaton))
        self.cache_states = cache_states
        self.initial = 0
        self.verdicts: list[Verdict] = []
        self._index: dict[tuple[int, ...], int] = {}
        self._keys: list[tuple[int, ...]] = []
        self._next: list[dict[int, int]] = []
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
            self._next.append({})
            self.verdicts.append(combine([p.verdicts[s] for p, s in zip(self.parts, key,
                                                                         strict=True)]))
        return hit

    def project(self, j: int, letter: int) -> int:
        """Part j's letter: its atoms' bits out of the product's letter."""
        out = 0
        for shift, table in self._bytes[j]:
            out |= table[letter >> shift & 255]
        return out

    def project_word(self, j: int, word: np.ndarray) -> np.ndarray:
        out = np.zeros(len(word), dtype=np.int64)
        for i, bit in enumerate(self._bits[j]):
            out |= ((word >> bit) & 1) << i
        return out

    def successor(self, state: int, letter: int) -> int:
        hit = self._next[state].get(letter)
        if hit is not None:
            return hit
        sizes = [self.parts[j].num_states for j in self._volatile]
        key = []
        for step, tables, s in zip(self._steps, self._bytes, self._keys[state], strict=True):
            x = 0
            for shift, table in tables:
                x |= table[letter >> shift & 255]
            key.append(step(s, x))
        renumbered = any(self.parts[j].num_states < n
                         for j, n in zip(self._volatile, sizes, strict=True))
        if renumbered or len(self._keys) >= self.cache_states:
            self._index.clear()
            self._keys.clear()
            self._next.clear()
            self.verdicts.clear()  # shared with `Monitor`: cleared in place
            self._id(tuple(p.initial for p in self.parts))
            return self._id(tuple(key))
        hit = self._next[state][letter] = self._id(tuple(key))
        return hit


def _byte_tables(bits: tuple[int, ...]) -> tuple[tuple[int, tuple[int, ...]], ...]:
    """Projection by bytes: (shift, table) per byte of the product's letter that holds
    one of `bits`; table[v] is that byte's contribution to the part's letter."""
    out = []
    for shift in sorted({b & ~7 for b in bits}):
        inside = [(i, b - shift) for i, b in enumerate(bits) if b & ~7 == shift]
        out.append((shift, tuple(sum(1 << i for i, off in inside if v >> off & 1)
                                 for v in range(256))))
    return tuple(out)


def _stepper(p: Machine) -> Step:
    """The part's successor function: one flat-table lookup for a small automaton."""
    if isinstance(p, Automaton) and len(p.atoms) <= DENSE_ATOMS:
        flat = tuple(t for row in p.transitions for t in row)
        k = len(p.atoms)
        return lambda s, x: flat[(s << k) | x]
    return p.successor


def combine(verdicts: Sequence[Verdict]) -> Verdict:
    """The LTL3 verdict of a conjunction whose parts combine exactly (module text)."""
    if Verdict.VIOLATED in verdicts:
        return Verdict.VIOLATED
    if all(v is Verdict.SATISFIED for v in verdicts):
        return Verdict.SATISFIED
    return Verdict.PENDING


Machine = Automaton | OnTheFly | Product
"""What a monitor steps: each has `atoms`, `initial`, `verdicts`, `num_states`, `successor`."""
