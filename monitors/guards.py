"""Guards: boolean functions over a monitor's atoms (bit i of a letter = atom i).

Construction computes with BDDs from `dd` (its pure-Python `dd.bdd`, on integer node
references) — canonical, so two guards are equal exactly when their nodes are, which makes
partition refinement and minimisation cheap and keeps the cost with the automaton, not
with the 2^n letters. What leaves this module is a `Guard`, a tuple of pairwise disjoint
cubes (the BDD's paths to true): plain ints, independent of any BDD manager, printable
as code.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import dd.bdd

Cube = tuple[int, int]
"""(pos, neg): the letters whose atoms in `pos` are true and whose atoms in `neg` false."""

Guard = tuple[Cube, ...]
"""A disjoint cover: the letters of any one of its cubes (no letter is in two)."""

def cube_holds(cube: Cube, letter: int) -> bool:
    pos, neg = cube
    return letter & (pos | neg) == pos


def guard_holds(guard: Guard, letter: int) -> bool:
    return any(cube_holds(c, letter) for c in guard)


def min_letter(guard: Guard) -> int:
    """The smallest letter (as an integer) the guard admits: orders edges canonically."""
    return min(pos for pos, _ in guard)


def cube_literals(atoms: tuple[str, ...], cube: Cube) -> list[tuple[str, bool]]:
    """A cube over `atoms` as (atom, polarity) pairs, in atom order."""
    pos, neg = cube
    return [(a, bool(pos >> i & 1)) for i, a in enumerate(atoms) if (pos | neg) >> i & 1]


def guard_text(guard: Guard, atoms: tuple[str, ...]) -> str:
    """`a & !b | c`: each cube a conjunction of literals."""
    if not guard:
        return "false"
    terms = []
    for pos, neg in guard:
        lits = [a if pos >> i & 1 else f"!{a}" for i, a in enumerate(atoms)
                if (pos | neg) >> i & 1]
        terms.append(" & ".join(lits) if lits else "true")
    return " | ".join(terms)


class Guards:
    """A BDD manager over `n` atoms, atom i at level i; guards are `int` node references
    (negative = complemented). Also the boolean algebra the past tracker runs on."""

    def __init__(self, n: int) -> None:
        self.bdd = dd.bdd.BDD()  # type: ignore[abstract]  # dd's own stubs mark it abstract
        self.bdd.configure(reordering=False)  # level i stays atom i
        self._names = [f"a{i}" for i in range(n)]
        if self._names:
            self.bdd.declare(*self._names)
        self.vars: list[int] = [self.bdd.var(name) for name in self._names]
        self.true: int = self.bdd.true
        self.false: int = self.bdd.false
        self._ite = self.bdd._ite

    # the `Algebra` protocol of `tableau.PastTracker.evaluate`
    def const(self, value: bool) -> int:
        return self.true if value else self.false

    # straight to the memoised if-then-else of dd 0.6 (pinned): `apply` re-checks its
    # arguments and enters a reordering context on every call, most of the cost of a
    # small operation; reordering is off, so the result is the same node
    def neg(self, a: int) -> int:
        return -a  # complemented edges

    def conj(self, a: int, b: int) -> int:
        return int(self._ite(a, b, self.false))

    def disj(self, a: int, b: int) -> int:
        return int(self._ite(a, self.true, b))

    def disj_all(self, items: Iterable[int]) -> int:
        u = self.false
        for v in items:
            u = self.disj(u, v)
        return u

    def exist(self, names: list[str], u: int) -> int:
        """∃ names . u (names as the manager's: `a<i>` for atom i)."""
        return int(self.bdd.exist(names, u)) if names else u

    def cube(self, pos: int, neg: int) -> int:
        u = self.true
        i = 0
        while pos >> i or neg >> i:
            if pos >> i & 1:
                u = self.conj(u, self.vars[i])
            elif neg >> i & 1:
                u = self.conj(u, self.neg(self.vars[i]))
            i += 1
        return u

    def cover(self, u: int) -> Guard:
        """The disjoint cubes of `u`: its paths to true, sorted."""
        return tuple(sorted(self._paths(u, 0, 0)))

    def _paths(self, u: int, pos: int, neg: int) -> Iterator[Cube]:
        if u == self.false:
            return
        if u == self.true:
            yield pos, neg
            return
        i = self.bdd.succ(abs(u))[0]
        name = self._names[i]
        yield from self._paths(self.bdd.let({name: False}, u), pos, neg | 1 << i)
        yield from self._paths(self.bdd.let({name: True}, u), pos | 1 << i, neg)
