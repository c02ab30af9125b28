"""Reference semantics: the exact truth value of any formula on an ultimately periodic word.

This module is the oracle the rest of hprl is tested against, so it is written to be
obviously correct, not fast: each operator is its textbook definition with the quantifiers
bounded by the size of the lasso.

Words are infinite: position 0, 1, 2, ... of `u v v v ...` (`Lasso(prefix=u, loop=v)`).
Past operators look back to position 0: `Y a` is false at 0, `Z a` is true at 0.

Why bounded quantifiers are exact. Future: from any position the path of the lasso visits at
most N distinct positions (N = the length of the unrolled lasso), so the first witness or
the first counterexample of `U`, `R`, `W`, `M`, `Rbar`, `F`, `G` lies within N + 1 steps.
Past: the truth of a formula whose past operators nest d deep is periodic (period |v|)
from position |u| + d|v| on, so the loop is unrolled d + 2 times and every subformula is
evaluated on the real history; `_check_periodic` asserts the last two copies agree.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass

from .formula import Formula, Op

Letter = Mapping[str, bool]


@dataclass(frozen=True)
class Lasso:
    """The infinite word `prefix loop loop loop ...`; `loop` must not be empty."""

    prefix: tuple[Letter, ...]
    loop: tuple[Letter, ...]

    def __init__(self, prefix: Sequence[Letter], loop: Sequence[Letter]) -> None:
        if not loop:
            raise ValueError("the loop of a lasso must not be empty")
        object.__setattr__(self, "prefix", tuple(prefix))
        object.__setattr__(self, "loop", tuple(loop))

    def letter(self, i: int) -> Letter:
        """The letter at position `i` of the infinite word."""
        if i < len(self.prefix):
            return self.prefix[i]
        return self.loop[(i - len(self.prefix)) % len(self.loop)]

    def word(self, n: int) -> list[Letter]:
        """The first `n` letters."""
        return [self.letter(i) for i in range(n)]


def _scan(
    positions: Iterable[int],
    accept: Callable[[int], bool],
    reject: Callable[[int], bool],
    *,
    default: bool,
) -> bool:
    """The first position that accepts (True) or rejects (False) decides; `accept` is
    tested first. With no decision on the whole path, `default`."""
    for q in positions:
        if accept(q):
            return True
        if reject(q):
            return False
    return default


def holds(f: Formula, lasso: Lasso) -> bool:
    """Whether `f` holds at position 0 of the lasso."""
    return truth_values(f, lasso)[0]


def truth_values(f: Formula, lasso: Lasso) -> list[bool]:
    """The truth of `f` at positions 0 .. |u| + |v| - 1 (`holds_at` for any other)."""
    return _Evaluation(f, lasso).values(f)[: len(lasso.prefix) + len(lasso.loop)]


def holds_at(f: Formula, lasso: Lasso, position: int) -> bool:
    """Whether `f` holds at an arbitrary position of the infinite word."""
    ev = _Evaluation(f, lasso)
    return ev.values(f)[ev.graph_position(position)]


class _Evaluation:
    def __init__(self, f: Formula, lasso: Lasso) -> None:
        self.lasso = lasso
        self.copies = f.past_depth() + 2
        self.u, self.v = len(lasso.prefix), len(lasso.loop)
        self.n = self.u + self.copies * self.v
        self.letters = lasso.word(self.n)
        self.table: dict[Formula, list[bool]] = {}
        for g in f.subformulas():
            self.table[g] = [self._at(g, i) for i in range(self.n)]
            self._check_periodic(g)

    def values(self, g: Formula) -> list[bool]:
        return self.table[g]

    def graph_position(self, position: int) -> int:
        if position < self.n:
            return position
        return self.n - self.v + (position - self.n) % self.v

    def succ(self, i: int) -> int:
        return i + 1 if i + 1 < self.n else self.n - self.v

    def path(self, i: int) -> Iterator[int]:
        """Positions i, succ(i), ... : N + 1 of them, enough to see every reachable one."""
        for _ in range(self.n + 1):
            yield i
            i = self.succ(i)

    def _check_periodic(self, g: Formula) -> None:
        vals, v = self.table[g], self.v
        last, before = vals[self.n - v :], vals[self.n - 2 * v : self.n - v]
        assert last == before, f"oracle: {g} not periodic after {self.copies} unrollings"

    def _at(self, g: Formula, i: int) -> bool:
        t = self.table
        op = g.op
        if op is Op.TRUE:
            return True
        if op is Op.FALSE:
            return False
        if op is Op.AP:
            letter = self.letters[i]
            key = g.atom_key
            if key not in letter:
                raise ValueError(f"letter at position {i} has no value for atom {key!r}")
            return bool(letter[key])
        a = t[g.children[0]]
        b = t[g.children[1]] if len(g.children) > 1 else a
        if op is Op.NOT:
            return not a[i]
        if op is Op.AND:
            return a[i] and b[i]
        if op is Op.OR:
            return a[i] or b[i]
        if op is Op.IMPLIES:
            return (not a[i]) or b[i]
        if op is Op.EQUIV:
            return a[i] == b[i]
        # ---- future: the definitions scan the path from i for the first position that
        # decides them (p_0 = i, p_1 = succ(i), ...). Each is its textbook quantifier form:
        if op is Op.X:
            return a[self.succ(i)]
        if op is Op.F:  # exists j: a@j
            return any(a[q] for q in self.path(i))
        if op is Op.G:  # for all j: a@j
            return all(a[q] for q in self.path(i))
        if op is Op.U:  # exists j: b@j and a@k for all k < j
            return _scan(self.path(i), lambda q: b[q], lambda q: not a[q], default=False)
        if op is Op.W:  # (a U b) or G a
            return _scan(self.path(i), lambda q: b[q], lambda q: not a[q], default=True)
        if op is Op.R:  # for all j: b@j or a@k for some k < j
            return _scan(self.path(i), lambda q: a[q] and b[q], lambda q: not b[q], default=True)
        if op is Op.M:  # exists j: (a & b)@j and b@k for all k < j
            return _scan(self.path(i), lambda q: a[q] and b[q], lambda q: not b[q], default=False)
        if op is Op.RBAR:  # for all j: b@j or a@k for some i <= k <= j
            return _scan(self.path(i), lambda q: a[q], lambda q: not b[q], default=True)
        # ---- past: the history i, i-1, ..., 0, scanned backwards the same way
        history = range(i, -1, -1)
        if op is Op.Y:
            return i > 0 and a[i - 1]
        if op is Op.Z:
            return i == 0 or a[i - 1]
        if op is Op.O:  # exists j <= i: a@j
            return any(a[j] for j in history)
        if op is Op.H:  # for all j <= i: a@j
            return all(a[j] for j in history)
        if op is Op.S:  # exists j <= i: b@j and a@k for all j < k <= i
            return _scan(history, lambda j: b[j], lambda j: not a[j], default=False)
        if op is Op.T:  # for all j <= i: b@j or a@k for some j < k <= i
            return _scan(history, lambda j: a[j] and b[j], lambda j: not b[j], default=True)
        raise AssertionError(f"unknown operator {op}")  # pragma: no cover
