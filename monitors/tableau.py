"""LTL with past to a Büchi automaton: the tableau half of Bauer–Leucker–Schallhart.

The formula is put in negation normal form and rewritten to the core `U R X Y Z S T`.
Past is handled in two ways, both exact:

- A past-operator node with no future operator below it (`Y a`, `red S (red & Y !red)`) is
  a *past atom*: its value at each step is computed from the real letters by the
  deterministic `PastTracker`, and the tableau treats it as a literal. Taking the product
  with the tracker (in `automaton.py`) is what makes continuations respect the past
  dynamics: `G(a -> X Y a)` is valid, not merely pending.
- A past operator over a future formula (`Y F a`) cannot be computed from the letters
  read so far, so the tableau guesses: at each step it may *commit* to the truth of such
  an argument (asserting it as an obligation), and `Y θ` one step later is only allowed
  if `θ` was committed. Guessing is complete because NNF is monotone.

States are (obligations now, committed set, first step?); edges carry a cube over real
atoms and past atoms, and a transition-based generalised Büchi mark: one bit per `U`
formula, set when the edge does not postpone it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations
from typing import Protocol, TypeVar

from hprl.ltl.errors import HprlError
from hprl.ltl.formula import FALSE, TRUE, And, Formula, Op, Or, R, S, T, U, make
from hprl.ltl.transform import nnf

_PAST_CORE = frozenset({Op.Y, Op.Z, Op.S, Op.T})
B = TypeVar("B")


class StateLimitError(HprlError, ValueError):
    """The whole automaton would exceed the state limit (the message says which part)."""


EDGES_PER_STATE = 10
"""With a state limit N, the construction also stops past N * EDGES_PER_STATE edges (of
the tableau, of the product, of the monitor), so that it gives up within seconds even
where a single state has thousands of successors."""


def edge_limit_error(what: str, max_edges: int) -> StateLimitError:
    """The one message for every stage that runs past its edge budget."""
    return StateLimitError(f"the {what} needs more than {max_edges} edges "
                           f"({EDGES_PER_STATE} per state of the state limit)")


@lru_cache(maxsize=1 << 14)
def core(f: Formula) -> Formula:
    """NNF over `true false ap ! & | X U R Y Z S T` (the other operators are sugar)."""
    return _core(nnf(f))


@lru_cache(maxsize=1 << 14)
def _core(f: Formula) -> Formula:
    if not f.children or f.op is Op.NOT:  # NNF: `!` only on atoms
        return f
    kids = [_core(c) for c in f.children]
    op = f.op
    if op is Op.F:
        return U(TRUE, kids[0])
    if op is Op.G:
        return R(FALSE, kids[0])
    if op is Op.W:  # a W b == b R (a | b)
        return R(kids[1], Or(kids[0], kids[1]))
    if op is Op.M:  # a M b == b U (a & b)
        return U(kids[1], And(kids[0], kids[1]))
    if op is Op.RBAR:  # a Rbar b == b W a == a R (b | a)
        return R(kids[0], Or(kids[1], kids[0]))
    if op is Op.O:
        return S(TRUE, kids[0])
    if op is Op.H:
        return T(FALSE, kids[0])
    return make(op, *kids)


def is_past_atom(f: Formula) -> bool:
    """A past-operator node with nothing future below it: computed, not guessed."""
    return f.op in _PAST_CORE and not f.has_future()


class PastTracker:
    """The deterministic transducer computing past atoms from real letters.

    One carry bit per past node: for `Y a`/`Z a` the previous value of `a`, for `S`/`T`
    the previous value of the node itself. `step(bits, letter)` returns the past atoms'
    values at this step (bit i = `outputs[i]`) and the next carries.
    """

    def __init__(self, outputs: Iterable[Formula], atom_index: dict[str, int]) -> None:
        self.outputs: tuple[Formula, ...] = tuple(outputs)
        nodes: list[Formula] = []
        for out in self.outputs:
            nodes.extend(g for g in out.subformulas() if g.op in _PAST_CORE and g not in nodes)
        self.nodes = tuple(nodes)
        self._carry = {g: i for i, g in enumerate(self.nodes)}
        self.initial = sum(1 << i for i, g in enumerate(self.nodes) if g.op in (Op.Z, Op.T))
        self.atom_mask = 0
        for out in self.outputs:
            for a in out.atoms():
                self.atom_mask |= 1 << atom_index[a.atom_key]
        self._atom_index = atom_index
        self._memo: dict[tuple[int, int], tuple[int, int]] = {}

    def step(self, bits: int, letter: int) -> tuple[int, int]:
        """The past atoms' values (bit i = `outputs[i]`) and the next carries on `letter`."""
        key = (bits, letter & self.atom_mask)
        hit = self._memo.get(key)
        if hit is None:
            outs, nexts = self.evaluate(bits, lambda i: bool(letter >> i & 1), _BOOLS)
            hit = self._memo[key] = (sum(1 << i for i, v in enumerate(outs) if v),
                                     sum(1 << i for i, v in enumerate(nexts) if v))
        return hit

    def evaluate(
        self, bits: int, atom: Callable[[int], B], alg: Algebra[B]
    ) -> tuple[list[B], list[B]]:
        """The past atoms' values and the next carries as elements of a boolean algebra:
        plain bools for one letter, or guards (BDDs over the atoms) for all letters at once."""
        now: dict[Formula, B] = {}

        def val(g: Formula) -> B:
            if g.op is Op.TRUE or g.op is Op.FALSE:
                return alg.const(g.op is Op.TRUE)
            if g.op is Op.AP:
                return atom(self._atom_index[g.atom_key])
            if g.op is Op.NOT:
                return alg.neg(val(g.left))
            if g.op is Op.AND:
                return alg.conj(val(g.left), val(g.right))
            if g.op is Op.OR:
                return alg.disj(val(g.left), val(g.right))
            return now[g]

        nexts: list[B] = []
        for g in self.nodes:  # post-order: children first
            carry = bool(bits >> self._carry[g] & 1)
            if g.op in (Op.Y, Op.Z):
                now[g] = alg.const(carry)
                nexts.append(val(g.left))
                continue
            if g.op is Op.S:  # b | (a & carry)
                now[g] = alg.disj(val(g.right), val(g.left)) if carry else val(g.right)
            else:  # T: b & (a | carry)
                now[g] = val(g.right) if carry else alg.conj(val(g.right), val(g.left))
            nexts.append(now[g])
        return [now[g] for g in self.outputs], nexts


class Algebra(Protocol[B]):
    """The boolean operations the past tracker needs."""

    def const(self, value: bool) -> B: ...
    def neg(self, a: B) -> B: ...
    def conj(self, a: B, b: B) -> B: ...
    def disj(self, a: B, b: B) -> B: ...


class _Bools:
    def const(self, value: bool) -> bool:
        return value

    def neg(self, a: bool) -> bool:
        return not a

    def conj(self, a: bool, b: bool) -> bool:
        return a and b

    def disj(self, a: bool, b: bool) -> bool:
        return a or b


_BOOLS = _Bools()


@dataclass(frozen=True, slots=True)
class Edge:
    """A tableau transition: literal masks over real atoms (`pos`, `neg`) and past atoms
    (`ppos`, `pneg`), the target state, and the Büchi marks it carries."""

    pos: int
    neg: int
    ppos: int
    pneg: int
    target: int
    marks: int


@dataclass(frozen=True, slots=True)
class _Cover:
    pos: int
    neg: int
    ppos: int
    pneg: int
    nxt: frozenset[Formula]
    yreq: frozenset[Formula]
    zreq: frozenset[Formula]
    postponed: int


StateKey = tuple[frozenset[Formula], frozenset[Formula], bool]
Pending = tuple[Formula, "Pending"] | None
"""Formulas still to expand, as a linked list: (first, rest)."""


class Tableau:
    """A Büchi automaton with one initial state per root formula (φ and ¬φ share it),
    built lazily: a state's edges are expanded the first time they are asked for, so an
    on-the-fly monitor only pays for the states a trace reaches.

    A state is (obligations, committed set, first step?). `subsumes(p, q)` is a sound
    language inclusion L(q) ⊆ L(p): more obligations and fewer commitments only restrict.
    """

    def __init__(self, roots: Iterable[Formula], atoms: tuple[str, ...],
                 max_edges: int | None = None) -> None:
        self.roots = tuple(roots)
        # a budget on all covers expanded (None: unbounded, the on-the-fly monitor): one
        # state of a wide conjunction can have 2^k covers, so it is checked per cover
        self.max_edges = max_edges
        self.expanded = 0
        self.atoms = atoms
        self.atom_index = {a: i for i, a in enumerate(atoms)}
        closure: list[Formula] = []
        seen: set[Formula] = set()
        for r in self.roots:
            for g in r.subformulas():
                if g not in seen:
                    seen.add(g)
                    closure.append(g)
        self._rank = {g: i for i, g in enumerate(closure)}  # a cheap deterministic order
        self._closure = closure
        past_atoms = [g for g in closure if is_past_atom(g)]
        self.tracker = PastTracker(past_atoms, self.atom_index)
        self.past_index = {g: i for i, g in enumerate(past_atoms)}
        self.until_bit = {g: 1 << i for i, g in enumerate(g for g in closure if g.op is Op.U)}
        self.all_marks = sum(self.until_bit.values())
        commit: list[Formula] = []
        for g in closure:
            if g.op in _PAST_CORE and g.has_future():
                theta = g.left if g.op in (Op.Y, Op.Z) else g
                if theta not in commit:
                    commit.append(theta)
        self.commit_sets = [
            frozenset(c) for k in range(len(commit) + 1) for c in combinations(commit, k)
        ]
        self.has_z_commit = any(g.op in (Op.Z, Op.T) and g.has_future() for g in closure)
        self.cover_memo: dict[frozenset[Formula], list[_Cover]] = {}
        self.keys: list[StateKey] = []
        self._index: dict[StateKey, int] = {}
        self._edges: dict[int, tuple[Edge, ...]] = {}
        self.initials = tuple(
            self.state_of((frozenset([r]), frozenset(), self.has_z_commit)) for r in self.roots)

    @property
    def num_states(self) -> int:
        """States discovered so far (all of them once every state's edges were asked)."""
        return len(self.keys)

    def state_of(self, key: StateKey) -> int:
        """The state with this key (added if new)."""
        if key not in self._index:
            self._index[key] = len(self.keys)
            self.keys.append(key)
        return self._index[key]

    def edges(self, q: int) -> tuple[Edge, ...]:
        """The edges out of state `q` (expanded on first use)."""
        hit = self._edges.get(q)
        if hit is not None:
            return hit
        obligations, committed, first = self.keys[q]
        out: dict[Edge, None] = {}  # ordered, and duplicates found by hash
        for k in self.commit_sets:
            for c in self._covers(obligations | k):
                if not c.yreq <= committed or not (first or c.zreq <= committed):
                    continue
                target = self.state_of((c.nxt, k, False))
                out[Edge(c.pos, c.neg, c.ppos, c.pneg, target,
                         self.all_marks & ~c.postponed)] = None
        self._edges[q] = edges = tuple(out)
        return edges

    def subsumes(self, p: int, q: int) -> bool:
        """True when L(q) ⊆ L(p) by construction, so q adds nothing beside p in a subset."""
        (op, cp, fp), (oq, cq, fq) = self.keys[p], self.keys[q]
        return fp == fq and op <= oq and cq <= cp


    def _covers(self, obligations: frozenset[Formula]) -> list[_Cover]:
        """Every way to satisfy all obligations at this step (the GPVW node expansion).
        Sets of formulas are bitmasks over the closure's ranks while expanding, and the
        formulas still to expand a linked list of (formula, rest) pairs: a copy per step
        would cost the size of the set."""
        memo = self.cover_memo.get(obligations)
        if memo is not None:
            return memo
        result: list[_Cover] = []
        # each state asks once per commit set; only with commit sets can states share
        remember = len(self.commit_sets) > 1
        rank = self._rank
        pend: Pending = None
        for g in sorted(obligations, key=rank.__getitem__, reverse=True):
            pend = (g, pend)
        # (pending, done, pos, neg, ppos, pneg, next, yreq, zreq, postponed)
        stack: list[tuple[Pending, int, int, int, int, int, int, int, int, int]] = [
            (pend, 0, 0, 0, 0, 0, 0, 0, 0, 0)]
        while stack:
            pending, done, pos, neg, ppos, pneg, nxt, yreq, zreq, post = stack.pop()
            self._count_expansion()
            dead = False
            while pending is not None and not dead:
                g, pending = pending
                bit = 1 << rank[g]
                if done & bit:
                    continue
                done |= bit
                op = g.op
                if op is Op.TRUE:
                    continue
                if op is Op.FALSE:
                    dead = True
                elif g in self.past_index:
                    ppos |= 1 << self.past_index[g]
                    dead = bool(ppos & pneg)
                elif op is Op.AP:
                    pos |= 1 << self.atom_index[g.atom_key]
                    dead = bool(pos & neg)
                elif op is Op.NOT:
                    neg |= 1 << self.atom_index[g.left.atom_key]
                    dead = bool(pos & neg)
                elif op is Op.AND:
                    pending = (g.left, (g.right, pending))
                elif op is Op.X:
                    nxt |= 1 << rank[g.left]
                elif op is Op.Y:
                    yreq |= 1 << rank[g.left]
                elif op is Op.Z:
                    zreq |= 1 << rank[g.left]
                else:
                    # binary choices: first alternative continues here, second is stacked
                    if op is Op.OR:
                        alt = ((g.right, pending), nxt, yreq, zreq, post)
                        pending = (g.left, pending)
                    elif op is Op.U:  # b | (a & X(a U b))
                        alt = ((g.left, pending), nxt | bit, yreq, zreq,
                               post | self.until_bit[g])
                        pending = (g.right, pending)
                    elif op is Op.R:  # (a & b) | (b & X(a R b))
                        alt = ((g.right, pending), nxt | bit, yreq, zreq, post)
                        pending = (g.left, (g.right, pending))
                    elif op is Op.S:  # b | (a & Y(a S b))
                        alt = ((g.left, pending), nxt, yreq | bit, zreq, post)
                        pending = (g.right, pending)
                    else:  # T: b & (a | Z(a T b))
                        alt = ((g.right, pending), nxt, yreq, zreq | bit, post)
                        pending = (g.right, (g.left, pending))
                    a_pend, a_nxt, a_y, a_z, a_post = alt
                    stack.append((a_pend, done, pos, neg, ppos, pneg, a_nxt, a_y, a_z, a_post))
            if not dead:
                result.append(_Cover(pos, neg, ppos, pneg, self._formulas(nxt),
                                     self._formulas(yreq), self._formulas(zreq), post))
        if remember:
            self.cover_memo[obligations] = result
        return result

    def _formulas(self, bits: int) -> frozenset[Formula]:
        """The closure formulas whose ranks are the set bits."""
        closure = self._closure
        out = []
        while bits:
            low = bits & -bits
            out.append(closure[low.bit_length() - 1])
            bits ^= low
        return frozenset(out)

    def _count_expansion(self) -> None:
        """One branch of a node expansion, against the edge budget: dead branches cost
        as much as live ones, so they count too."""
        self.expanded += 1
        if self.max_edges is not None and self.expanded > self.max_edges:
            raise edge_limit_error("tableau", self.max_edges)


def build_tableau(roots: Iterable[Formula], atoms: tuple[str, ...],
                  max_edges: int | None = None) -> Tableau:
    """The (lazy) tableau of each root (already in `core` form) over the given real atoms;
    `StateLimitError` once it has expanded more than `max_edges` edges."""
    return Tableau(roots, atoms, max_edges)
