"""From a formula to its LTL3 monitor (Bauer, Leucker, Schallhart 2011), symbolically.

The tableau of φ and of ¬φ is taken in product with the past tracker; a product node
(tableau state, past carries) is *alive* when some infinite continuation is accepted from
it. A monitor state is (carries, alive states of φ, alive states of ¬φ): φ's set empty
means every continuation violates φ, ¬φ's empty that every one satisfies it.

Every step is on guards (BDDs over the atoms, `guards.Guards`), never on the 2^n
letters: a product edge's guard is its tableau cube ∧ the past atoms it asserts (as
functions of the letter, from the tracker) ∧ the region of letters giving its next
carries; a monitor state's successors are the blocks of the partition its edges' guards
induce; minimisation is Moore refinement on (block, merged guard) signatures. Subsets
keep only ⊆-minimal tableau states (`Tableau.subsumes`): the union of their languages,
hence every verdict and the minimal automaton, is unchanged.

`Explorer` is the shared engine: `build_automaton` explores every reachable state (up to
`max_states`, else `StateLimitError`); `OnTheFly` builds monitor states only as a trace
reaches them, with the same exact verdicts, so online and offline monitoring never need
the whole automaton.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Hashable, Iterable, Iterator
from typing import TypeVar

from hprl.ltl.errors import HprlError
from hprl.ltl.formula import Formula, Not

from .automaton import MAX_ATOMS, Automaton, Verdict, order_edges
from .graph import sccs
from .guards import Guard, Guards
from .tableau import (
    EDGES_PER_STATE,
    Edge,
    Tableau,
    build_tableau,
    core,
    edge_limit_error,
)
from .tableau import StateLimitError as StateLimitError

DEFAULT_MAX_STATES = 10_000

Node = tuple[int, int]  # (tableau state, past carries)
Key = tuple[int, frozenset[int], frozenset[int]]  # (carries, φ states, ¬φ states)
N = TypeVar("N", bound=Hashable)



class AtomLimitError(HprlError, ValueError):
    """More atoms than a letter holds."""


def formula_atoms(f: Formula) -> tuple[str, ...]:
    """The atom keys of `f`, sorted: bit i of a letter is `formula_atoms(f)[i]`."""
    atoms = tuple(sorted({a.atom_key for a in f.atoms()}))
    if len(atoms) > MAX_ATOMS:
        raise AtomLimitError(f"{len(atoms)} atoms: a monitor takes at most {MAX_ATOMS}")
    return atoms


class Explorer:
    """The product, its emptiness and the subset construction, each computed on demand
    and memoised; `build_automaton` and `OnTheFly` drive it."""

    def __init__(self, f: Formula, max_states: int | None = None) -> None:
        self.formula = f
        self.atoms = formula_atoms(f)
        self.max_edges = None if max_states is None else max_states * EDGES_PER_STATE
        self.edges_used = 0
        self.tab: Tableau = build_tableau((core(f), core(Not(f))), self.atoms, self.max_edges)
        self.g = Guards(len(self.atoms))
        self._past: dict[int, tuple[list[int], list[tuple[int, int]]]] = {}
        self._product: dict[Node, list[tuple[int, Node, int]]] = {}
        self._targets: dict[Node, list[tuple[Node, int]]] = {}
        self._minimal_memo: dict[frozenset[int], frozenset[int]] = {}
        self.alive: set[Node] = set()
        self.dead: set[Node] = set()

    def _spend(self, edges: int, what: str) -> None:
        """Count `edges` more against the edge budget (none for the on-the-fly monitor)."""
        self.edges_used += edges
        if self.max_edges is not None and self.edges_used > self.max_edges:
            raise edge_limit_error(what, self.max_edges)

    # -- the product with the past tracker -------------------------------------------

    def _past_guards(self, bits: int) -> tuple[list[int], list[tuple[int, int]]]:
        """For carries `bits`: each past atom's value as a guard, and the partition of
        the letters by the next carries they lead to."""
        hit = self._past.get(bits)
        if hit is None:
            g = self.g
            outs, nexts = self.tab.tracker.evaluate(bits, g.vars.__getitem__, g)
            regions = [(0, g.true)]
            for i, nxt in enumerate(nexts):
                split = []
                for nb, r in regions:
                    for value, part in ((1, g.conj(r, nxt)), (0, g.conj(r, g.neg(nxt)))):
                        if part != g.false:
                            split.append((nb | value << i, part))
                regions = split
            hit = self._past[bits] = (outs, regions)
        return hit

    def product_edges(self, node: Node) -> list[tuple[int, Node, int]]:
        """(guard, successor node, Büchi marks) for every non-empty product edge."""
        hit = self._product.get(node)
        if hit is not None:
            return hit
        q, bits = node
        g = self.g
        outs, regions = self._past_guards(bits)
        out = []
        for e in self.tab.edges(q):
            guard = g.cube(e.pos, e.neg)
            for i, value in enumerate(outs):
                if e.ppos >> i & 1:
                    guard = g.conj(guard, value)
                elif e.pneg >> i & 1:
                    guard = g.conj(guard, g.neg(value))
            if guard == g.false:
                continue
            for nb, region in regions:
                part = g.conj(guard, region)
                if part != g.false:
                    out.append((part, (e.target, nb), e.marks))
        self._spend(len(out), "tableau product")
        self._product[node] = out
        return out

    def product_targets(self, node: Node) -> list[tuple[Node, int]]:
        """(successor node, marks) of the product edges: all emptiness needs. Without
        past atoms no guard can be empty (the tableau drops contradictory cubes), so no
        BDD is built — the on-the-fly monitor's hot path."""
        hit = self._targets.get(node)
        if hit is None:
            if self.tab.tracker.nodes:
                hit = [(t, m) for _, t, m in self.product_edges(node)]
            else:
                hit = [((e.target, 0), e.marks) for e in self.tab.edges(node[0])]
            self._targets[node] = hit
        return hit

    # -- emptiness ---------------------------------------------------------------------

    def compute_alive(self, max_nodes: int) -> None:
        """Decide every product node reachable from the roots (Tarjan, sinks first)."""
        roots = [(q, self.tab.tracker.initial) for q in self.tab.initials]
        seen: set[Node] = set()

        def targets(node: Node) -> list[tuple[Node, int]]:
            seen.add(node)
            if len(seen) > max_nodes:
                raise StateLimitError(f"the tableau product needs more than {max_nodes} "
                                      "nodes")
            return self.product_targets(node)

        decide(roots, targets, self.tab.all_marks, self.alive, self.dead)

    def constant_targets(self, letter: int) -> Callable[[Node], list[tuple[Node, int]]]:
        """The product's edges on `letter` alone: for deciding which nodes accept letter^ω."""
        def targets(node: Node) -> list[tuple[Node, int]]:
            q, bits = node
            values, nb = self.tab.tracker.step(bits, letter)
            return [((e.target, nb), e.marks) for e in self._enabled(q, letter, values)]

        return targets

    def _enabled(self, q: int, letter: int, values: int) -> Iterator[Edge]:
        """The tableau edges out of `q` on one letter whose past atoms have `values`."""
        for e in self.tab.edges(q):
            if letter & (e.pos | e.neg) == e.pos and values & (e.ppos | e.pneg) == e.ppos:
                yield e

    def is_alive(self, node: Node) -> bool:
        """On-the-fly emptiness (Couvreur's SCC algorithm for generalised Büchi): stops as
        soon as an accepting cycle is found; every node on the search path is then alive,
        every completed non-accepting component dead."""
        if node in self.alive:
            return True
        if node in self.dead:
            return False
        all_marks = self.tab.all_marks
        number: dict[Node, int] = {node: 0}
        roots: list[list[int]] = [[0, 0]]  # [dfs number, marks merged into this root]
        arcs: list[int] = [0]  # marks on the edge that entered each root
        active: list[Node] = [node]
        todo = [(node, iter(self.product_targets(node)))]
        while todo:
            v, it = todo[-1]
            for w, m in it:
                if w in self.dead:
                    continue
                if w in self.alive:
                    self.alive.update(u for u, _ in todo)
                    return True
                if w not in number:
                    number[w] = len(number)
                    roots.append([number[w], 0])
                    arcs.append(m)
                    active.append(w)
                    todo.append((w, iter(self.product_targets(w))))
                    break
                if number[w] >= 0:  # w is in a component still open: merge up to it
                    acc = m
                    while number[w] < roots[-1][0]:
                        acc |= roots.pop()[1] | arcs.pop()
                    roots[-1][1] |= acc
                    if roots[-1][1] == all_marks:
                        self.alive.update(u for u, _ in todo)
                        return True
            else:
                todo.pop()
                if roots[-1][0] == number[v]:
                    roots.pop()
                    arcs.pop()
                    while True:
                        u = active.pop()
                        number[u] = -1
                        self.dead.add(u)
                        if u == v:
                            break
        return False

    # -- subsets -----------------------------------------------------------------------

    def initial_key(self) -> Key:
        bits = self.tab.tracker.initial
        phi, neg = self.tab.initials
        return (bits, frozenset({phi} if self.is_alive((phi, bits)) else ()),
                frozenset({neg} if self.is_alive((neg, bits)) else ()))

    def _minimal(self, states: set[int]) -> frozenset[int]:
        """Drop the states another state of the set subsumes (memoised: the same sets
        recur in many blocks)."""
        key = frozenset(states)
        hit = self._minimal_memo.get(key)
        if hit is None:
            tab = self.tab
            hit = self._minimal_memo[key] = frozenset(
                q for q in key if not any(p != q and tab.subsumes(p, q) for p in key))
        return hit

    def successors(self, key: Key) -> list[tuple[int, Key]]:
        """The partition of the letters by successor: (guard, successor key) pairs."""
        bits, phi, neg = key
        g = self.g
        items: dict[tuple[int, int, int], int] = {}
        for half, group in ((0, phi), (1, neg)):
            for q in group:
                for guard, (t, nb), _ in self.product_edges((q, bits)):
                    if self.is_alive((t, nb)):
                        k = (nb, half, t)
                        items[k] = g.disj(items[k], guard) if k in items else guard
        by_guard: dict[int, list[tuple[int, int]]] = {}
        for (_nb, half, t), guard in items.items():
            by_guard.setdefault(guard, []).append((half, t))
        out = []
        for nb, region in self._past_guards(bits)[1]:
            blocks: list[tuple[int, tuple[tuple[int, int], ...]]] = [(region, ())]
            for guard, targets in by_guard.items():
                inside = g.conj(guard, region)
                if inside == g.false:
                    continue
                split = []
                for b, members in blocks:
                    yes, no = g.conj(b, inside), g.conj(b, g.neg(inside))
                    if yes != g.false:
                        split.append((yes, (*members, *targets)))
                    if no != g.false:
                        split.append((no, members))
                self._spend(len(blocks), "monitor")  # each block was intersected
                blocks = split
            for b, members in blocks:
                out.append((b, (nb, self._minimal({t for h, t in members if h == 0}),
                                self._minimal({t for h, t in members if h == 1}))))
        return out

    def step(self, key: Key, letter: int) -> Key:
        """The successor of `key` on one concrete letter (no guards needed)."""
        bits, phi, neg = key
        values, nb = self.tab.tracker.step(bits, letter)
        halves: tuple[set[int], set[int]] = (set(), set())
        for half, group in ((0, phi), (1, neg)):
            for q in group:
                for e in self._enabled(q, letter, values):
                    if e.target not in halves[half] and self.is_alive((e.target, nb)):
                        halves[half].add(e.target)
        return nb, self._minimal(halves[0]), self._minimal(halves[1])

    def explore(self, max_states: int) -> tuple[list[Key], list[list[tuple[int, int]]]]:
        """Every reachable monitor state (the initial first) and its (guard, successor
        index) edges; `StateLimitError` past `max_states` states."""
        self.compute_alive(max_states)
        start = self.initial_key()
        index = {start: 0}
        keys = [start]
        edges: list[list[tuple[int, int]]] = []
        while len(edges) < len(keys):
            out = []
            for guard, nxt in self.successors(keys[len(edges)]):
                if nxt not in index:
                    if len(keys) >= max_states:
                        raise StateLimitError(f"the monitor needs more than {max_states} "
                                              "states")
                    index[nxt] = len(keys)
                    keys.append(nxt)
                out.append((guard, index[nxt]))
            edges.append(out)
        return keys, edges


def decide(roots: Iterable[N], targets: Callable[[N], list[tuple[N, int]]], all_marks: int,
           alive: set[N], dead: set[N]) -> None:
    """Put every node reachable from `roots` in `alive` (an accepting cycle — one whose
    edges carry every mark of `all_marks` — is reachable from it) or in `dead`; nodes
    already in either are taken as decided. Tarjan, sinks first."""
    def successors(v: N) -> list[N]:
        return [] if v in alive or v in dead else [t for t, _ in targets(v)]

    for scc in sccs(roots, successors):
        members = set(scc)
        if members <= alive or members <= dead:
            continue
        marks, internal, exits = 0, False, False
        for v in scc:
            for t, m in targets(v):
                if t in members:
                    internal = True
                    marks |= m
                elif t in alive:
                    exits = True
        if exits or (internal and marks == all_marks):
            alive |= members
        else:
            dead |= members


def verdict_of(key: Key) -> Verdict:
    _, phi, neg = key
    return Verdict.VIOLATED if not phi else Verdict.SATISFIED if not neg else Verdict.PENDING


def build_automaton(f: Formula, max_states: int = DEFAULT_MAX_STATES) -> Automaton:
    """The minimal LTL3 monitor of `f`; atoms are read by their `atom_key`.

    Raises `StateLimitError` when the construction needs more than `max_states` monitor
    states (or product nodes, or `EDGES_PER_STATE` times as many edges): such a formula is
    still monitored exactly by `OnTheFly`."""
    ex = Explorer(f, max_states)
    keys, edges = ex.explore(max_states)
    table, verdicts = _minimise(ex.g, edges, [verdict_of(k) for k in keys])
    return Automaton(str(f), ex.atoms, 0, table, verdicts)


def _minimise(
    g: Guards, edges: list[list[tuple[int, int]]], verdicts: list[Verdict]
) -> tuple[tuple[tuple[tuple[Guard, int], ...], ...], tuple[Verdict, ...]]:
    """Moore refinement on guard signatures, then canonical breadth-first numbering."""
    order = {v: i for i, v in enumerate(Verdict)}
    block = [order[v] for v in verdicts]
    n_blocks = len(set(block))

    def merged(s: int) -> dict[int, int]:
        out: dict[int, int] = {}
        for guard, t in edges[s]:
            b = block[t]
            out[b] = g.disj(out[b], guard) if b in out else guard
        return out

    while True:
        sigs: dict[tuple[int, frozenset[tuple[int, int]]], int] = {}
        block = [sigs.setdefault((block[s], frozenset(merged(s).items())), len(sigs))
                 for s in range(len(edges))]
        if len(sigs) == n_blocks:
            break
        n_blocks = len(sigs)
    rep: dict[int, int] = {}
    for s, b in enumerate(block):
        rep.setdefault(b, s)
    covers = {b: order_edges((g.cover(u), t) for t, u in merged(s).items())
              for b, s in rep.items()}
    number = {block[0]: 0}
    queue = deque([block[0]])
    while queue:
        b = queue.popleft()
        for _, t in covers[b]:
            if t not in number:
                number[t] = len(number)
                queue.append(t)
    by_number = sorted(number, key=number.__getitem__)
    table = tuple(tuple((guard, number[t]) for guard, t in covers[b]) for b in by_number)
    return table, tuple(verdicts[rep[b]] for b in by_number)


class OnTheFly:
    """An exact monitor whose states are built as the trace reaches them.

    State ids are handed out in order of discovery; each (state, letter) successor is
    computed once and cached. A formula like `G(a -> X^30 b)` (about 2^30 states in all)
    is monitored over a million steps by visiting only the states those steps reach. The
    cache is bounded: past `cache_states` states everything is dropped but the initial
    and the current state (their tableau states carried over by their obligations), so
    memory stays bounded whatever the trace; verdicts are unchanged."""

    def __init__(self, f: Formula, cache_states: int = 1 << 14) -> None:
        self.formula = f
        self.cache_states = cache_states
        self.explorer = Explorer(f)
        self.atoms = self.explorer.atoms
        self.initial = 0
        self.verdicts: list[Verdict] = []
        self._index: dict[Key, int] = {}
        self._keys: list[Key] = []
        self._next: list[dict[int, int]] = []
        self._id(self.explorer.initial_key())

    @property
    def num_states(self) -> int:
        """Monitor states in the cache now."""
        return len(self._keys)

    def _id(self, key: Key) -> int:
        hit = self._index.get(key)
        if hit is None:
            hit = self._index[key] = len(self._keys)
            self._keys.append(key)
            self.verdicts.append(verdict_of(key))
            self._next.append({})
        return hit

    def successor(self, state: int, letter: int) -> int:
        hit = self._next[state].get(letter)
        if hit is None:
            if self.verdicts[state] is not Verdict.PENDING:
                return state  # LTL3 verdicts, once decided, are final: nothing to build
            key = self.explorer.step(self._keys[state], letter)
            if len(self._keys) >= self.cache_states:
                return self._flush(key)
            hit = self._next[state][letter] = self._id(key)
        return hit

    def _flush(self, current: Key) -> int:
        """Start a fresh explorer; re-enter the initial and the current state."""
        old = self.explorer.tab
        start = self._keys[self.initial]
        self.explorer = ex = Explorer(self.formula)

        def carry(key: Key) -> Key:
            bits, phi, neg = key
            return (bits, frozenset(ex.tab.state_of(old.keys[q]) for q in phi),
                    frozenset(ex.tab.state_of(old.keys[q]) for q in neg))

        self._index.clear()
        self._keys.clear()
        self._next.clear()
        self.verdicts.clear()  # the list object is shared with `Monitor`: clear in place
        self._id(carry(start))
        return self._id(carry(current))
